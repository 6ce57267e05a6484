//! `radhar.Scenario`, `radhar.World` and `radhar.Episode`: the simulator.
//!
//! Settings cross as Python mappings (or JSON text), read by serde with the field
//! path in every error (`read_config`, which every class's parameters go through). An episode keeps its state behind a mutex taken with
//! `try_lock`: a second thread that calls into a busy episode gets an error, never a
//! deadlock with the GIL.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyList, PyTuple, PyType};

use radhar::geometry::Pose2;
use radhar::params::ParamError;
use radhar::sim::{
    DriverParams, Episode, EpisodeConfig, Scenario, ScenarioError as CoreScenarioError, SimError,
    StepInput, StepOutput, World, DRIVER_GROUPS,
};

use crate::collision::PyCollisionTable;
use crate::errors::{self, err};
use crate::geometry::PyFootprint;

pyo3::create_exception!(
    radhar,
    ScenarioError,
    PyValueError,
    "A scenario file is malformed: the message names the file, the line and the field."
);
pyo3::create_exception!(
    radhar,
    ConfigError,
    PyValueError,
    "An episode setting is out of range or misspelt: the message names the field; `path` \
     is its path in the configuration (`chair.v_max`), `value` its value and `allowed` \
     what it must be, each None where the error is not one parameter's."
);

/// A `ConfigError` with `message` and the attributes `path`, `value`, `allowed`.
pub fn config_error(
    message: String,
    path: Option<&str>,
    value: Option<&str>,
    allowed: Option<&str>,
) -> PyErr {
    let e = err::<ConfigError>(message);
    Python::attach(|py| {
        let v = e.value(py);
        // Setting attributes of a fresh exception cannot fail in practice; if it
        // did, the exception with its message is still the right one to raise.
        let _ = v.setattr("path", path);
        let _ = v.setattr("value", value);
        let _ = v.setattr("allowed", allowed);
    });
    e
}

/// `e`, a `ConfigError`, raised as the same error of the class `ty` (a subclass of
/// `ConfigError` and of a component's own error, see [`config_subclass`]): message,
/// `path`, `value` and `allowed` kept. Any other error is returned as it is.
pub fn retype(e: PyErr, ty: &Bound<'_, PyType>) -> PyErr {
    let py = ty.py();
    if !e.is_instance_of::<ConfigError>(py) {
        return e;
    }
    let old = e.value(py);
    let new = PyErr::from_type(
        ty.clone(),
        old.str().map(|s| s.to_string()).unwrap_or_default(),
    );
    for attr in ["path", "value", "allowed"] {
        // As in `config_error`: a fresh exception takes its attributes.
        let v = old
            .getattr(attr)
            .unwrap_or_else(|_| py.None().into_bound(py));
        let _ = new.value(py).setattr(attr, v);
    }
    new
}

/// A class `radhar.<name>` that subclasses both `base` (a component's error, which
/// its callers catch) and `ConfigError` (with the parameter's `path`): the error of
/// that component's parameters, made once per process.
pub fn config_subclass<'py>(
    py: Python<'py>,
    cell: &'static PyOnceLock<Py<PyType>>,
    name: &str,
    base: Bound<'py, PyType>,
    doc: &str,
) -> PyResult<Bound<'py, PyType>> {
    cell.get_or_try_init(py, || {
        let body = PyDict::new(py);
        body.set_item("__module__", "radhar")?;
        body.set_item("__doc__", doc)?;
        let bases = PyTuple::new(py, [base, py.get_type::<ConfigError>()])?;
        let ty = py
            .import("builtins")?
            .getattr("type")?
            .call1((name, bases, body))?
            .cast_into::<PyType>()?;
        Ok::<_, PyErr>(ty.unbind())
    })
    .map(|t| t.bind(py).clone())
}

/// `ConfigError` of a parameter out of range, its message prefixed by `what`.
pub fn param_err(what: &str, p: &ParamError) -> PyErr {
    config_error(
        format!("{what}: {p}"),
        Some(&p.path),
        Some(&p.value),
        Some(&p.allowed),
    )
}

/// Reads a configuration `obj` into `V`: a dict (lists, numbers, strings; NaN and
/// infinities arrive as such and are refused by the parameter's check) or JSON text.
/// A misspelt field or a wrong type raises `ConfigError` with its `path`.
pub fn read_config<V: serde::de::DeserializeOwned>(
    what: &str,
    obj: &Bound<'_, PyAny>,
) -> PyResult<V> {
    let result = if obj.is_instance_of::<pyo3::types::PyString>() {
        let text: String = obj.extract()?;
        let de = &mut serde_json::Deserializer::from_str(&text);
        serde_path_to_error::deserialize(de)
            .map_err(|e| (e.path().to_string(), e.inner().to_string()))
    } else {
        let value = py_value(obj, "")?;
        // Enums as JSON writes them: a map of one key (`kind: {parametric: ...}`).
        let mut track = serde_path_to_error::Track::new();
        let de = serde_path_to_error::Deserializer::new(value, &mut track);
        serde_yaml_ng::with::singleton_map_recursive::deserialize(de)
            .map_err(|e| (track.path().to_string(), e.to_string()))
    };
    result.map_err(|(path, why)| {
        let path = (path != ".").then_some(path);
        let at = path
            .as_deref()
            .map(|p| format!(", field {p}"))
            .unwrap_or_default();
        config_error(format!("{what}{at}: {why}"), path.as_deref(), None, None)
    })
}

/// A Python configuration value as a YAML value (which, unlike JSON, holds NaN and
/// the infinities); `at` names it in errors.
fn py_value(o: &Bound<'_, PyAny>, at: &str) -> PyResult<serde_yaml_ng::Value> {
    use pyo3::types::{PyBool, PyFloat, PyInt, PyMapping, PySequence, PyString};
    use serde_yaml_ng::Value;
    let field = |k: &str| {
        if at.is_empty() {
            k.to_string()
        } else {
            format!("{at}.{k}")
        }
    };
    Ok(if o.is_none() {
        Value::Null
    } else if let Ok(b) = o.cast::<PyBool>() {
        Value::Bool(b.is_true())
    } else if o.is_instance_of::<PyInt>() {
        match (o.extract::<i64>(), o.extract::<u64>()) {
            (Ok(i), _) => Value::from(i),
            (_, Ok(u)) => Value::from(u),
            _ => {
                return Err(config_error(
                    format!("configuration, field {at}: integer {o} out of range"),
                    Some(at),
                    Some(&o.to_string()),
                    None,
                ))
            }
        }
    } else if o.is_instance_of::<PyFloat>() {
        Value::from(o.extract::<f64>()?)
    } else if let Ok(t) = o.cast::<PyString>() {
        Value::String(t.extract::<String>()?)
    } else if let Ok(m) = o.cast::<PyMapping>() {
        let mut out = serde_yaml_ng::Mapping::new();
        for item in m.items()?.iter() {
            let (k, v): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item.extract()?;
            let k: String = k.str()?.extract()?;
            let v = py_value(&v, &field(&k))?;
            out.insert(Value::String(k), v);
        }
        Value::Mapping(out)
    } else if let Ok(seq) = o.cast::<PySequence>() {
        let mut out = Vec::new();
        for (k, item) in seq.try_iter()?.enumerate() {
            out.push(py_value(&item?, &format!("{at}[{k}]"))?);
        }
        Value::Sequence(out)
    } else if let Ok(x) = o.extract::<f64>() {
        // numpy scalars and other numbers.
        Value::from(x)
    } else {
        return Err(config_error(
            format!(
                "configuration, field {at}: a {} is not a configuration value",
                o.get_type().name()?
            ),
            Some(at),
            None,
            None,
        ));
    })
}

/// Python exception of a simulator error.
pub fn sim_err(e: SimError) -> PyErr {
    match e {
        SimError::Scenario(CoreScenarioError::Unreadable { file, reason }) => {
            PyOSError::new_err(format!("{}: cannot read: {reason}", file.display()))
        }
        SimError::Scenario(s) => err::<ScenarioError>(s.to_string()),
        SimError::Map(m) => errors::map(m),
        SimError::Grid(g) => errors::grid("world", g),
        SimError::Build(b) => errors::build(b),
        SimError::Config(c) => {
            config_error(format!("episode configuration: {c}"), None, None, None)
        }
        SimError::Param(p) => param_err("episode configuration", &p),
    }
}

/// Adds the simulator's exceptions and classes.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add_class::<PyScenario>()?;
    m.add_class::<PyWorld>()?;
    m.add_class::<PyEpisode>()?;
    m.add("DRIVER_GROUPS", DRIVER_GROUPS.to_vec())?;
    m.add_function(wrap_pyfunction!(driver_params, m)?)?;
    m.add_function(wrap_pyfunction!(default_config, m)?)?;
    m.add_function(wrap_pyfunction!(default_table, m)?)?;
    m.add_function(wrap_pyfunction!(chair_responses, m)?)?;
    m.add_function(wrap_pyfunction!(route_scores, m)?)?;
    m.add_function(wrap_pyfunction!(chair_preset, m)?)?;
    m.add_function(wrap_pyfunction!(chair_table, m)?)?;
    m.add(
        "CHAIR_PRESETS",
        PyTuple::new(m.py(), radhar::sim::CHAIR_PRESETS)?,
    )?;
    // The tick record's fields (`radhar::sim::TICK_FIELDS`): (name, kind, length,
    // entry names, required, lowest, highest, description), lowest and highest
    // None where unbounded.
    let fields = radhar::sim::TICK_FIELDS
        .iter()
        .map(|f| {
            let (n, hint) = match f.kind {
                radhar::sim::TickKind::Vector(n, hint) => (n, hint),
                _ => (0, ""),
            };
            let bound = |x: f64| x.is_finite().then_some(x);
            let (lo, hi) = f
                .range
                .map_or((None, None), |(lo, hi)| (bound(lo), bound(hi)));
            (f.name, f.kind.name(), n, hint, f.required, lo, hi, f.doc)
        })
        .collect::<Vec<_>>();
    m.add("TICK_FIELDS", PyTuple::new(m.py(), fields)?)?;
    Ok(())
}

/// The table episodes use by default (`radhar::sim::Episode::default_table`): the
/// paper's 1000 paths, the default chair upright and with the left arm out, on the
/// paper's 2 cm local grid. Builds a new one (about 0.3 s); share it.
#[pyfunction]
fn default_table(py: Python<'_>) -> PyResult<PyCollisionTable> {
    let t = py.detach(Episode::default_table).map_err(sim_err)?;
    Ok(PyCollisionTable::wrap(t))
}

fn preset(name: &str) -> PyResult<radhar::sim::ChairPreset> {
    radhar::sim::ChairPreset::named(name).map_err(|e| {
        let e = e.within("chair");
        config_error(
            e.to_string(),
            Some(&e.path),
            Some(&e.value),
            Some(&e.allowed),
        )
    })
}

/// The built-in chair `name` (`radhar::sim::ChairPreset`) as JSON text: `name`,
/// `source`, `config` (what it sets in an episode configuration: `chair`, `scanners`
/// and the recognition's limits under `assist`) and `footprints` (upright, arm out:
/// lists of polygons of [x, y] [m]). `ConfigError` at `chair.preset` for another name.
#[pyfunction]
fn chair_preset(name: &str) -> PyResult<String> {
    let p = preset(name)?;
    let mut config = radhar::sim::EpisodeConfig::default();
    p.apply(&mut config);
    let full = serde_json::to_value(&config).expect("serialisable");
    let overlay = serde_json::json!({
        "chair": full["chair"],
        "scanners": full["scanners"],
        "assist": {
            "user_model": full["assist"]["user_model"],
            "prior": full["assist"]["prior"],
        },
    });
    let footprints: Vec<Vec<Vec<[f64; 2]>>> = p
        .footprints
        .iter()
        .map(|f| f.polygons().iter().map(|g| g.vertices().to_vec()).collect())
        .collect();
    Ok(serde_json::json!({
        "name": p.name,
        "source": p.source,
        "config": overlay,
        "footprints": footprints,
    })
    .to_string())
}

/// The collision table of the built-in chair `name` (`Episode::table_for`): the
/// paper's 1000 paths, the chair upright and with the left arm out, on the 2 cm grid.
/// Builds a new one (about 0.3 s); share it.
#[pyfunction]
fn chair_table(py: Python<'_>, name: &str) -> PyResult<PyCollisionTable> {
    let p = preset(name)?;
    let t = py.detach(|| Episode::table_for(&p)).map_err(sim_err)?;
    Ok(PyCollisionTable::wrap(t))
}

/// Where the chair `chair` (a dict of `radhar::sim::ChairParams`, defaults for what
/// it leaves out; checked, `ConfigError` naming `chair.<field>`) goes holding each
/// of `commands` (P, 2) (v [m/s], ω [rad/s]) from speed `v0` [m/s] and turn rate
/// `w0` [rad/s], stepped in ticks of `dt` [s] as the simulator steps it: poses
/// (P, S, 3) [m, m, rad] in the start's robot frame after each of `ticks` (S,).
#[pyfunction]
fn chair_responses<'py>(
    py: Python<'py>,
    chair: &Bound<'py, PyAny>,
    commands: numpy::PyReadonlyArray2<'py, f64>,
    v0: f64,
    w0: f64,
    dt: f64,
    ticks: Vec<usize>,
) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
    let params: radhar::sim::ChairParams = read_config("chair", chair)?;
    params
        .validate()
        .map_err(|e| param_err("chair", &e.within("chair")))?;
    if !(dt.is_finite() && dt > 0.0 && v0.is_finite() && w0.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "dt {dt} s must be positive, v0 {v0} m/s and w0 {w0} rad/s finite"
        )));
    }
    if !ticks.windows(2).all(|w| w[0] <= w[1]) {
        return Err(PyValueError::new_err("ticks must be ascending"));
    }
    let cmds = commands.as_array().to_owned();
    let shape = cmds.shape().to_vec();
    if shape[1] != 2 {
        return Err(PyValueError::new_err(format!(
            "commands must be (P, 2), got {shape:?}"
        )));
    }
    let s = ticks.len();
    let flat = py.detach(|| {
        let mut flat = Vec::with_capacity(shape[0] * s * 3);
        let mut poses = Vec::with_capacity(s);
        for row in cmds.rows() {
            params.response([row[0], row[1]], v0, w0, dt, &ticks, &mut poses);
            flat.extend(poses.iter().flat_map(|p| [p.x, p.y, p.theta]));
        }
        flat
    });
    let a = numpy::ndarray::Array3::from_shape_vec((shape[0], s, 3), flat)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(numpy::PyArray3::from_owned_array(py, a))
}

fn json_to_py<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// A scenario: world, start, goals, time limit, success condition and people, read
/// from a versioned YAML file.
#[pyclass(frozen, module = "radhar", name = "Scenario")]
pub struct PyScenario {
    pub inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// Reads and validates a scenario file; errors name the file, line and field.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Scenario::load(&path)
            .map(|inner| Self { inner })
            .map_err(|e| sim_err(e.into()))
    }

    /// Parses scenario text; `file` names it in messages, and relative map paths
    /// resolve against `folder`.
    #[staticmethod]
    #[pyo3(signature = (text, file = "<string>".into(), folder = None))]
    fn parse(text: &str, file: PathBuf, folder: Option<PathBuf>) -> PyResult<Self> {
        let mut inner = Scenario::parse(text, &file).map_err(|e| sim_err(e.into()))?;
        inner.folder = folder.unwrap_or_default();
        Ok(Self { inner })
    }

    /// Name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// Description.
    #[getter]
    fn description(&self) -> &str {
        &self.inner.description
    }

    /// Start pose (x [m], y [m], theta [rad]).
    #[getter]
    fn start(&self) -> (f64, f64, f64) {
        let p = self.inner.start;
        (p.x, p.y, p.theta)
    }

    /// Time limit [s].
    #[getter]
    fn time_limit(&self) -> f64 {
        self.inner.time_limit
    }

    /// The chair preset the scenario is meant for (`chair:` in the file), or None.
    #[getter]
    fn chair(&self) -> Option<String> {
        self.inner.chair.clone()
    }

    /// The map file the world stands on, if any (resolved).
    #[getter]
    fn map_path(&self) -> Option<PathBuf> {
        self.inner.map_path()
    }

    /// The whole scenario as plain data (goals, people, world shapes).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.inner)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        json_to_py(py, &text)
    }

    /// Every drawn obstacle as convex polygons, arrays (k, 2) [m, world].
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let pieces: Vec<Bound<'py, PyArray2<f64>>> = self
            .inner
            .convex_obstacles()
            .into_iter()
            .map(|p| {
                let rows: Vec<Vec<f64>> = p.iter().map(|q| q.to_vec()).collect();
                PyArray2::from_vec2(py, &rows).expect("rows of two")
            })
            .collect();
        PyList::new(py, pieces)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, goals={}, people={}, time_limit={} s)",
            self.inner.name,
            self.inner.goals.len(),
            self.inner.people.len(),
            self.inner.time_limit
        )
    }
}

/// How well each plan follows the calibration protocol's route
/// (`radhar::sim::RouteLabeller::scores`) at each of T ticks: (T, N) [m of route],
/// −inf for plans it rules out (blocked at once, the wrong direction) and for every
/// plan where the goal is negative or past the last. The route to destination
/// `goal[k]` goes through `scenario`'s world, from pose `pose[k]` (T, 3) [m, m, rad]
/// with the plans' free times `free[k]` (T, N) [s] (NaN or +inf: free beyond the
/// horizon): the episode's way, a navigation grid of `resolution` [m] keeping
/// `clearance` [m] off the walls, over the world rasterised at `world_resolution` [m].
#[pyfunction]
#[pyo3(signature = (scenario, paths, goal, pose, free, *, resolution = 0.05, clearance = 0.3, world_resolution = 0.02))]
#[allow(clippy::too_many_arguments)] // the protocol's parts, each named
fn route_scores<'py>(
    py: Python<'py>,
    scenario: PyRef<'py, PyScenario>,
    paths: PyRef<'py, crate::paths::PyPathSet>,
    goal: numpy::PyReadonlyArray1<'py, i64>,
    pose: numpy::PyReadonlyArray2<'py, f64>,
    free: numpy::PyReadonlyArray2<'py, f32>,
    resolution: f64,
    clearance: f64,
    world_resolution: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (goal, pose, free) = (goal.as_array(), pose.as_array(), free.as_array());
    let t = goal.len();
    let n = paths.inner.len();
    if pose.shape() != [t, 3] || free.shape() != [t, n] {
        return Err(PyValueError::new_err(format!(
            "route_scores: goal ({t},) needs pose ({t}, 3) and free ({t}, {n}), got pose {:?} and free {:?}",
            pose.shape(),
            free.shape()
        )));
    }
    if pose.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err("route_scores: pose must be finite"));
    }
    let scen = scenario.inner.clone();
    let set = paths.inner.clone();
    let (goal, pose) = (goal.to_owned(), pose.to_owned());
    // NaN and +inf both mean free beyond the horizon; a score needs only "how long".
    let free: Vec<f32> = free
        .iter()
        .map(|&v| if v.is_nan() { f32::INFINITY } else { v })
        .collect();
    let out = py.detach(move || -> Result<Vec<f64>, String> {
        let world = World::from_scenario(&scen, world_resolution).map_err(|e| e.to_string())?;
        let r = radhar::sim::RouteLabeller::new(&world, &scen.goals, &set, resolution, clearance)
            .map_err(|e| format!("route_scores: navigation grid: {e}"))?;
        let mut out = vec![f64::NEG_INFINITY; t * n];
        for k in 0..t {
            if goal[k] >= 0 {
                let p = Pose2::new(pose[[k, 0]], pose[[k, 1]], pose[[k, 2]]);
                let row = &mut out[k * n..(k + 1) * n];
                r.scores(goal[k] as usize, p, &set, &free[k * n..(k + 1) * n], row);
            }
        }
        Ok(out)
    });
    let a = numpy::ndarray::Array2::from_shape_vec((t, n), out.map_err(PyValueError::new_err)?)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, a))
}

/// The rasterised static world of a scenario (cell (i, j) covers
/// [i·r, (i+1)·r) × [j·r, (j+1)·r) of the world frame).
#[pyclass(frozen, module = "radhar", name = "World")]
pub struct PyWorld {
    pub inner: Arc<World>,
}

#[pymethods]
impl PyWorld {
    /// Rasterises `scenario` at `resolution` [m] (and loads its map, if any).
    #[new]
    #[pyo3(signature = (scenario, resolution = 0.02))]
    fn new(py: Python<'_>, scenario: PyRef<'_, PyScenario>, resolution: f64) -> PyResult<Self> {
        let s = scenario.inner.clone();
        let w = py.detach(move || {
            errors::guard::<ConfigError, _>("World", || {
                World::from_scenario(&s, resolution).map_err(sim_err)
            })
        })?;
        Ok(Self { inner: Arc::new(w) })
    }

    /// Occupancy, uint8 array (ny, nx), 1 = occupied; row 0 is the lowest y.
    #[getter]
    fn occupancy<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u8>> {
        let s = self.inner.spec();
        let a = PyArray1::from_slice(py, self.inner.occupancy());
        a.reshape([s.ny as usize, s.nx as usize])
            .expect("the size matches")
    }

    /// Cell side [m].
    #[getter]
    fn resolution(&self) -> f64 {
        self.inner.spec().resolution
    }

    /// The box covered: (xmin, ymin, xmax, ymax) [m].
    #[getter]
    fn extent(&self) -> (f64, f64, f64, f64) {
        let e = self.inner.spec().extent();
        (e[0], e[1], e[2], e[3])
    }

    /// Range [m] from (x, y) [m] along heading `angle` [rad] to the first occupied
    /// cell, `inf` beyond `max_range` [m].
    fn raycast(&self, x: f64, y: f64, angle: f64, max_range: f64) -> PyResult<f64> {
        if ![x, y, angle, max_range].iter().all(|v| v.is_finite()) {
            return Err(PyValueError::new_err(
                "raycast: x, y, angle and max_range must be finite",
            ));
        }
        Ok(self.inner.raycast([x, y], angle, max_range))
    }

    /// Distance [m] from (x, y) [m] to the nearest occupied cell (within a cell).
    fn distance(&self, x: f64, y: f64) -> f64 {
        self.inner.distance_at([x, y])
    }
}

/// The default episode configuration as JSON text (the Python layer loads it).
#[pyfunction]
fn default_config() -> String {
    serde_json::to_string(&EpisodeConfig::default()).expect("serialisable")
}

/// The parameter set of a named driver group as JSON text.
#[pyfunction]
fn driver_params(group: &str) -> PyResult<String> {
    let p = DriverParams::group(group).ok_or_else(|| {
        err::<ConfigError>(format!(
            "unknown driver group {group:?}; choose one of {}",
            DRIVER_GROUPS.join(", ")
        ))
    })?;
    Ok(serde_json::to_string(&p).expect("serialisable"))
}

struct State {
    ep: Episode,
    out: StepOutput,
}

/// A scenario stepped with a driver at a fixed tick; deterministic given the seed.
#[pyclass(frozen, module = "radhar", name = "Episode")]
pub struct PyEpisode {
    state: Mutex<State>,
}

impl PyEpisode {
    fn with<R>(&self, f: impl FnOnce(&mut State) -> PyResult<R>) -> PyResult<R> {
        let mut g = self
            .state
            .try_lock()
            .map_err(|_| PyRuntimeError::new_err("the episode is busy in another thread"))?;
        errors::guard::<ConfigError, _>("Episode", || f(&mut g))
    }
}

fn pose3(p: Pose2) -> [f64; 3] {
    [p.x, p.y, p.theta]
}

fn tick_dict<'py>(
    py: Python<'py>,
    st: &State,
    status: &str,
    plans: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let o = &st.out;
    // Only fields of the one tick record (`radhar::sim::TICK_FIELDS`, checked at the
    // end in debug builds), and the events (which the log keeps on a topic of its own).
    let d = PyDict::new(py);
    d.set_item("t", o.t)?;
    d.set_item("pose", pose3(o.pose).to_vec())?;
    d.set_item("odom", pose3(o.odom).to_vec())?;
    d.set_item("velocity", o.velocity.to_vec())?;
    d.set_item("joystick", o.joystick.to_vec())?;
    d.set_item("user_command", o.user_command.to_vec())?;
    d.set_item("aim", o.aim.to_vec())?;
    d.set_item("hand_force", o.hand_force)?;
    d.set_item("force", o.guidance_force.to_vec())?;
    d.set_item("command", o.command.to_vec())?;
    d.set_item("intended_plan", o.intended_plan)?;
    d.set_item("status", status)?;
    d.set_item("posture", o.posture.map_or("upright", |p| p.as_str()))?;
    let people: Vec<Vec<f64>> = st
        .ep
        .people()
        .iter()
        .map(|p| vec![p.pos[0], p.pos[1], p.vel[0], p.vel[1]])
        .collect();
    d.set_item("people", people)?;
    d.set_item("perception_stale", o.perception_stale)?;
    d.set_item(
        "clearance",
        if o.clearance.is_finite() {
            o.clearance
        } else {
            1e9
        },
    )?;
    d.set_item("goal", o.goal)?;
    d.set_item("occupied_cells", o.occupied_cells)?;
    if plans {
        d.set_item("plans", o.free_time.clone())?;
    }
    if o.scans != 0 {
        let scans = PyList::empty(py);
        for (k, s) in st.ep.scanners().iter().enumerate() {
            if o.scans & (1 << k) == 0 {
                continue;
            }
            let p = &s.params;
            let sd = PyDict::new(py);
            sd.set_item("name", &p.name)?;
            sd.set_item("t", s.scan.t)?;
            sd.set_item("mount", pose3(p.mount).to_vec())?;
            sd.set_item("angle_min", -p.fov / 2.0)?;
            sd.set_item("angle_increment", p.increment())?;
            sd.set_item("range_max", p.range_max)?;
            sd.set_item("ranges", s.scan.ranges.clone())?;
            scans.append(sd)?;
        }
        d.set_item("scans", scans)?;
    }
    let events = PyList::empty(py);
    for e in &o.events {
        let ed = PyDict::new(py);
        ed.set_item("t", e.t)?;
        ed.set_item("kind", e.kind)?;
        ed.set_item("x", e.at[0])?;
        ed.set_item("y", e.at[1])?;
        ed.set_item("speed", e.speed)?;
        ed.set_item("detail", &e.detail)?;
        events.append(ed)?;
    }
    debug_assert!(d.keys().iter().all(|k| {
        let k: String = k.extract().unwrap_or_default();
        k == "events" || radhar::sim::tick_field(&k).is_some()
    }));
    d.set_item("events", events)?;
    Ok(d)
}

fn pair(name: &str, v: Option<(f64, f64)>) -> PyResult<Option<[f64; 2]>> {
    match v {
        Some((a, b)) if !(a.is_finite() && b.is_finite()) => Err(PyValueError::new_err(format!(
            "{name} ({a}, {b}) is not finite; it is refused and nothing was integrated"
        ))),
        Some((a, b)) => Ok(Some([a, b])),
        None => Ok(None),
    }
}

#[pymethods]
impl PyEpisode {
    /// An episode of `scenario` checking plans with `table` (footprint 0 upright,
    /// footprint 1 with the arm out). `config` is the episode configuration, a dict
    /// or JSON text (see `radhar.sim.default_config()`); `world`, when given, is
    /// shared. A field out of range raises `ConfigError` with its `path`.
    #[new]
    #[pyo3(signature = (scenario, table, config = None, world = None))]
    fn new(
        py: Python<'_>,
        scenario: PyRef<'_, PyScenario>,
        table: PyRef<'_, PyCollisionTable>,
        config: Option<&Bound<'_, PyAny>>,
        world: Option<PyRef<'_, PyWorld>>,
    ) -> PyResult<Self> {
        let config: EpisodeConfig = match config {
            None => EpisodeConfig::default(),
            Some(c) => read_config("episode configuration", c)?,
        };
        let s = scenario.inner.clone();
        let t = table.table.clone();
        let w = world.map(|w| w.inner.clone());
        let ep = py.detach(move || {
            errors::guard::<ConfigError, _>("Episode", || {
                match w {
                    Some(w) => Episode::with_world(&s, config, t, w),
                    None => Episode::new(&s, config, t),
                }
                .map_err(sim_err)
            })
        })?;
        Ok(Self {
            state: Mutex::new(State {
                ep,
                out: StepOutput::default(),
            }),
        })
    }

    /// One tick. `joystick` (forward, turn) in [-1, 1] replaces the driver model's
    /// hand; `command` (v [m/s], omega [rad/s]) replaces the joystick's command (a
    /// control policy). Returns the tick record (the episode log's format, plus
    /// `events`); with `plans`, every path's collision-free time [s]. A non-finite or
    /// out-of-range command, or joystick under policy `none`, raises ValueError and
    /// integrates nothing; under another policy a broken joystick signal brakes the
    /// chair (an `assistance_stop` event says why).
    ///
    /// With `joystick`, the driver may say what it means, so that the recognition is
    /// scored against it (the record's `intended_plan`): `meant_plan`, an index
    /// into the path set, or `meant_command` (v [m/s], ω [rad/s]), read as the plan
    /// nearest to it in the recognition's command space. Without either, the update
    /// is counted in the metrics' `recognition_unscored`.
    #[pyo3(signature = (joystick = None, command = None, plans = false, meant_plan = None, meant_command = None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        joystick: Option<(f64, f64)>,
        command: Option<(f64, f64)>,
        plans: bool,
        meant_plan: Option<i64>,
        meant_command: Option<(f64, f64)>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let command_in = pair("command", command)?;
        let meant_cmd = pair("meant_command", meant_command)?;
        if joystick.is_none() && (meant_plan.is_some() || meant_cmd.is_some()) {
            return Err(PyValueError::new_err(
                "meant_plan and meant_command say what an outside driver means: give them \
                 with joystick (the driver model says its own); nothing was integrated",
            ));
        }
        if meant_plan.is_some() && meant_cmd.is_some() {
            return Err(PyValueError::new_err(
                "give meant_plan or meant_command, not both; nothing was integrated",
            ));
        }
        self.with(|st| {
            let plans_n = st.ep.table().len();
            let meant = match (meant_plan, meant_cmd) {
                (Some(k), _) => Some(
                    usize::try_from(k)
                        .ok()
                        .filter(|&k| k < plans_n)
                        .ok_or_else(|| {
                            PyValueError::new_err(format!(
                                "meant_plan {k} is not a plan of the path set (0..{plans_n}); \
                                 nothing was integrated"
                            ))
                        })?,
                ),
                (None, Some(c)) => st.ep.nearest_plan(c),
                (None, None) => None,
            };
            let input = StepInput {
                // The core judges the joystick: under a policy a broken signal brakes.
                joystick: joystick.map(|(a, b)| [a, b]),
                command: command_in,
                meant_plan: meant,
            };
            let status = st.ep.step(&input, &mut st.out);
            if status == radhar::sim::Status::InvalidInput {
                return Err(PyValueError::new_err(format!(
                    "input out of range (joystick in [-1, 1], command within the chair's \
                     limits): joystick={joystick:?}, command={command:?}; nothing was integrated"
                )));
            }
            tick_dict(py, st, status.as_str(), plans)
        })
    }

    /// Runs the driver model until the episode ends or `max_time` [s] of simulated
    /// time, without Python per tick; returns the final status.
    #[pyo3(signature = (max_time = None))]
    fn run(&self, py: Python<'_>, max_time: Option<f64>) -> PyResult<String> {
        self.with(|st| {
            let until = max_time.unwrap_or(f64::INFINITY);
            let status = py.detach(|| {
                let mut status = st.ep.status();
                while !status.is_terminal() && st.ep.time() < until - 1e-9 {
                    status = st.ep.step(&StepInput::default(), &mut st.out);
                }
                status
            });
            Ok(status.as_str().to_string())
        })
    }

    /// Times `seconds` of simulated time stepped by the driver model (restarting the
    /// scenario from a copy whenever it ends): returns (simulated s, wall s).
    fn time_run(&self, py: Python<'_>, seconds: f64) -> PyResult<(f64, f64)> {
        self.with(|st| {
            let (sim, wall) = py.detach(|| {
                let t0 = Instant::now();
                let mut sim = 0.0;
                let mut out = StepOutput::default();
                while sim < seconds {
                    let status = st.ep.step(&StepInput::default(), &mut out);
                    if status.is_terminal() {
                        sim += st.ep.time();
                        st.ep = st.ep.restarted();
                    }
                }
                (sim, t0.elapsed().as_secs_f64())
            });
            Ok((sim, wall))
        })
    }

    /// Times `ticks` cycles of the assistance pipeline (`radhar::assist::Assistance`
    /// ::update: the local grid from the scans and its memory, the people's timed
    /// cells, every path's collision check, the plan filter, plan assistance's
    /// blend, the limiter with its deflection, the haptic force, the screen), one
    /// after each simulator tick, on the driver model's joystick; the simulator's own
    /// work is not timed. It runs with the episode's own settings, every component
    /// on (policy `plan_assist+haptic+visual+safety_limiter`) unless `policy` names
    /// others; `user_model` and `prior` (each a mapping or JSON text) replace the
    /// recognition's models.
    /// Restarts the scenario from a copy whenever it ends. Returns each cycle [µs].
    #[pyo3(signature = (ticks, user_model = None, prior = None, policy = None))]
    fn time_decision_ticks<'py>(
        &self,
        py: Python<'py>,
        ticks: usize,
        user_model: Option<&Bound<'py, PyAny>>,
        prior: Option<&Bound<'py, PyAny>>,
        policy: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        use radhar::assist::{AssistInput, AssistOutput, Assistance, Perception, Policy};
        let policy = Policy::parse(policy.unwrap_or("plan_assist+haptic+visual+safety_limiter"))
            .map_err(err::<ConfigError>)?;
        self.with(|st| {
            let mut config = st.ep.assist_config().clone();
            config.policy = policy;
            if let Some(t) = user_model {
                config.assist.user_model = read_config("user model", t)?;
            }
            if let Some(t) = prior {
                config.assist.prior = read_config("prior", t)?;
            }
            let mut assist = Assistance::new(st.ep.table().clone(), config)
                .map_err(|e| err::<ConfigError>(e.to_string()))?;
            let us = py.detach(|| {
                let mut out = StepOutput::default();
                let mut aout = AssistOutput::default();
                let mut us = Vec::new();
                while us.len() < ticks {
                    let status = st.ep.step(&StepInput::default(), &mut out);
                    if status.is_terminal() {
                        st.ep = st.ep.restarted();
                        assist.reset();
                        continue;
                    }
                    let mut views = [None; 32];
                    let n = st.ep.scan_views(&mut views);
                    let people = st.ep.tracked_people();
                    let input = AssistInput {
                        perception: Perception {
                            t: out.t,
                            odom: out.odom,
                            velocity: out.velocity,
                            scans: &views[..n],
                            people: &people,
                            footprint: 0,
                        },
                        joystick: out.joystick,
                    };
                    let t0 = Instant::now();
                    let status = assist.update(&input, &mut aout);
                    let took = t0.elapsed().as_secs_f64() * 1e6;
                    if status == radhar::assist::Status::InvalidInput {
                        return Err(aout.error.clone());
                    }
                    std::hint::black_box(&aout);
                    us.push(took);
                }
                Ok::<_, String>(us)
            });
            Ok(PyArray1::from_vec(py, us.map_err(err::<ConfigError>)?))
        })
    }

    /// Simulated time [s].
    #[getter]
    fn time(&self) -> PyResult<f64> {
        self.with(|st| Ok(st.ep.time()))
    }

    /// Status after the last tick.
    #[getter]
    fn status(&self) -> PyResult<String> {
        self.with(|st| Ok(st.ep.status().as_str().to_string()))
    }

    /// Metrics so far: success, completion_time, duration, collisions,
    /// first_collision, min_clearance, path_length, jerk_rms, goals_reached, effort,
    /// guidance_force, disagreement, interventions, intervention_time,
    /// intervention_strength, recognition_top1, recognition_mass.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.with(|st| {
            let mut m = st.ep.metrics();
            if !m.min_clearance.is_finite() {
                m.min_clearance = f64::MAX;
            }
            json_to_py(py, &serde_json::to_string(&m).expect("serialisable"))
        })
    }

    /// Switches the shared-control policy from the next tick on (e.g.
    /// "haptic+safety_limiter"); an unknown name raises ConfigError.
    fn set_policy(&self, policy: &str) -> PyResult<()> {
        let p = radhar::sim::Policy::parse(policy)
            .map_err(|e| err::<ConfigError>(format!("policy: {e}")))?;
        self.with(|st| st.ep.set_policy(p).map_err(sim_err))
    }

    /// Switches the timing of each phase of a tick on (from zero) or off; a restart
    /// (as in `time_run`) carries the sums on.
    fn set_profiling(&self, on: bool) -> PyResult<()> {
        self.with(|st| {
            st.ep.set_profiling(on);
            Ok(())
        })
    }

    /// Wall-clock seconds spent in each phase of the ticks stepped since profiling
    /// was switched on: ticks, scanners, local_grid, query, driver_and_control,
    /// motion; None when profiling is off.
    fn phase_times<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.with(|st| {
            st.ep
                .phase_times()
                .map(|p| json_to_py(py, &serde_json::to_string(&p).expect("serialisable")))
                .transpose()
        })
    }

    /// The configuration as JSON text.
    fn config(&self) -> PyResult<String> {
        self.with(|st| Ok(serde_json::to_string(st.ep.config()).expect("serialisable")))
    }

    /// The posterior over the paths of the plan filter that acts on the chair (plan
    /// assistance's, updated every tick), or None when no `plan_assist` policy runs.
    fn acting_posterior<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        self.with(|st| {
            Ok(st
                .ep
                .acting_posterior()
                .map(|p| PyArray1::from_slice(py, p)))
        })
    }

    /// The occupied cells of the scan-built local grid of the last tick (uint32).
    fn local_cells<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u32>>> {
        self.with(|st| Ok(PyArray1::from_slice(py, st.ep.local_grid().cells())))
    }

    /// The true pose every 0.1 s from the start and at the end: (n, 4) of t [s],
    /// x [m], y [m], θ [rad].
    fn trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.with(|st| {
            let rows: Vec<Vec<f64>> = st.ep.trajectory().iter().map(|r| r.to_vec()).collect();
            PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))
        })
    }

    /// Each path's collision-free time as the driver model last saw the scene [s].
    fn driver_free_time<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        self.with(|st| Ok(PyArray1::from_slice(py, st.ep.driver_free_time())))
    }

    /// The footprints the episode checks plans with (its table's: upright, then, if
    /// any, with the driver's arm out) [m], robot frame: the origin at the drive-axle
    /// midpoint, the point the pose follows.
    #[getter]
    fn footprints(&self) -> PyResult<Vec<PyFootprint>> {
        self.with(|st| {
            Ok(st
                .ep
                .table()
                .footprints()
                .iter()
                .map(|f| PyFootprint { inner: f.clone() })
                .collect())
        })
    }

    /// The rasterised world.
    #[getter]
    fn world(&self) -> PyResult<PyWorld> {
        self.with(|st| {
            Ok(PyWorld {
                inner: st.ep.world().clone(),
            })
        })
    }
}
