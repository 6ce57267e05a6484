//! `radhar.Assistance`: the core's assistance pipeline on a user's own data, without
//! the simulator.

use std::sync::Mutex;

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use radhar::assist::{
    AssistConfig, AssistInput, AssistOutput, Assistance, Perception, ScanBeams, ScanView, Status,
    TrackedPerson,
};
use radhar::geometry::Pose2;
use radhar::grid::Cloud;

use crate::collision::PyCollisionTable;
use crate::errors::{self, err};
use crate::sim::ConfigError;

pyo3::create_exception!(
    radhar,
    AssistError,
    PyValueError,
    "Malformed input to the assistance (a missing or unknown scan field, a wrong shape): \
     the message names the field."
);

/// Registers the class and its exception.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyAssistance>()?;
    m.add("AssistError", m.py().get_type::<AssistError>())?;
    m.add(
        "POLICY_COMPONENTS",
        pyo3::types::PyTuple::new(m.py(), radhar::assist::POLICY_COMPONENTS)?,
    )?;
    m.add_function(wrap_pyfunction!(parse_policy, m)?)?;
    Ok(())
}

/// The policy `text` names, in its canonical form (`radhar::assist::Policy::parse`,
/// then `Policy::name`: `none`, or the components of `POLICY_COMPONENTS` that it
/// names, in that order, joined by `+`). `ValueError` with the core's reason
/// (an unknown component, one given twice) otherwise.
#[pyfunction]
fn parse_policy(text: &str) -> PyResult<String> {
    radhar::assist::Policy::parse(text)
        .map(|p| p.name())
        .map_err(PyValueError::new_err)
}

/// One scan as the binding owns it: points in the robot frame at the scan [m].
struct OwnedScan {
    t: f64,
    pose: Pose2,
    xs: Vec<f32>,
    ys: Vec<f32>,
    mount: Pose2,
    angle_min: f64,
    increment: f64,
    range_max: f64,
    ranges: Vec<f32>,
}

const SCAN_KEYS: [&str; 7] = [
    "t",
    "ranges",
    "angle_min",
    "increment",
    "range_max",
    "mount",
    "pose",
];

fn pose_arg(what: &str, v: &Bound<'_, PyAny>) -> PyResult<Pose2> {
    let (x, y, th): (f64, f64, f64) = v
        .extract()
        .map_err(|_| err::<AssistError>(format!("{what} must be (x, y, theta) [m, m, rad]")))?;
    Ok(Pose2::new(x, y, th))
}

/// Reads scan `k` (a dict of `SCAN_KEYS`); `odom` is the default of its `pose`.
fn scan_arg(k: usize, d: &Bound<'_, PyAny>, odom: Pose2) -> PyResult<OwnedScan> {
    let d = d
        .cast::<PyDict>()
        .map_err(|_| err::<AssistError>(format!("scans[{k}] must be a dict or None")))?;
    for key in d.keys() {
        let name: String = key.extract().unwrap_or_default();
        if !SCAN_KEYS.contains(&name.as_str()) {
            return Err(err::<AssistError>(format!(
                "scans[{k}]: unknown field {name:?} (fields: {})",
                SCAN_KEYS.join(", ")
            )));
        }
    }
    let need = |name: &str| {
        d.get_item(name)?
            .ok_or_else(|| err::<AssistError>(format!("scans[{k}]: field {name:?} missing")))
    };
    let num = |name: &str| -> PyResult<f64> {
        need(name)?
            .extract::<f64>()
            .map_err(|_| err::<AssistError>(format!("scans[{k}].{name} must be a number")))
    };
    let t = num("t")?;
    let angle_min = num("angle_min")?;
    let increment = num("increment")?;
    let range_max = num("range_max")?;
    let ranges_obj = need("ranges")?;
    let ranges: Vec<f32> = match ranges_obj.extract::<PyReadonlyArray1<'_, f64>>() {
        Ok(a) => a.as_array().iter().map(|&r| r as f32).collect(),
        Err(_) => match ranges_obj.extract::<PyReadonlyArray1<'_, f32>>() {
            Ok(a) => a.as_array().to_vec(),
            Err(_) => ranges_obj
                .extract::<Vec<f64>>()
                .map(|v| v.iter().map(|&r| r as f32).collect())
                .map_err(|_| {
                    err::<AssistError>(format!(
                        "scans[{k}].ranges must be a 1-D array of ranges [m] (float32 or float64)"
                    ))
                })?,
        },
    };
    let mount = match d.get_item("mount")? {
        Some(v) => pose_arg(&format!("scans[{k}].mount"), &v)?,
        None => Pose2::new(0.0, 0.0, 0.0),
    };
    let pose = match d.get_item("pose")? {
        Some(v) => pose_arg(&format!("scans[{k}].pose"), &v)?,
        None => odom,
    };
    // The returns, in the robot frame of the scan; NaN ranges are left to the
    // assistance's check, which refuses them by index.
    let (mut xs, mut ys) = (
        Vec::with_capacity(ranges.len()),
        Vec::with_capacity(ranges.len()),
    );
    for (i, &r) in ranges.iter().enumerate() {
        let r = r as f64;
        if r.is_finite() && r > 0.0 && r <= range_max {
            let a = angle_min + increment * i as f64;
            let p = mount.transform([r * a.cos(), r * a.sin()]);
            xs.push(p[0] as f32);
            ys.push(p[1] as f32);
        }
    }
    Ok(OwnedScan {
        t,
        pose,
        xs,
        ys,
        mount,
        angle_min,
        increment,
        range_max,
        ranges,
    })
}

/// The assistance pipeline (the core's `radhar::assist::Assistance`): local grid from
/// the scans and the memory of older ones, the walking people as timed obstacles,
/// every path's collision check, recognition and plan assistance, the limiter with its
/// deflection, the haptic force and the visual-guidance screen.
#[pyclass(name = "Assistance", module = "radhar")]
pub struct PyAssistance {
    state: Mutex<(Assistance, AssistOutput)>,
    paths: usize,
}

#[pymethods]
impl PyAssistance {
    /// The assistance checking plans with `table`; `config` is a dict or JSON text of
    /// its settings (`policy`, `limits`, `stale_after`, `limiter`, `deflection`,
    /// `assist`, `autonomy`, `haptic`, `screen`, `prediction`, `memory`), each
    /// defaulted. Raises `ConfigError` naming a misspelt or out-of-range field.
    #[new]
    #[pyo3(signature = (table, config = None))]
    fn new(
        table: PyRef<'_, PyCollisionTable>,
        config: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let config: AssistConfig = match config {
            None => AssistConfig::default(),
            Some(c) => crate::sim::read_config("assistance configuration", c)?,
        };
        let a = Assistance::new(table.table.clone(), config).map_err(|e| match e {
            radhar::assist::AssistError::Param(p) => {
                crate::sim::param_err("assistance configuration", &p)
            }
            other => err::<ConfigError>(other.to_string()),
        })?;
        Ok(Self {
            paths: table.table.len(),
            state: Mutex::new((a, AssistOutput::default())),
        })
    }

    /// One cycle at time `t` [s]: `odom` the odometry pose now (x [m], y [m], θ
    /// [rad]), `joystick` the deflection (forward, turn) in [−1, 1], `scans` one entry
    /// per scanner (None before its first scan) as a dict with `t` [s], `ranges`
    /// [m] (inf: no return), `angle_min` and `increment` [rad], `range_max` [m], and
    /// optionally `mount` (the scanner's pose in the robot frame, default the origin)
    /// and `pose` (the odometry pose when it was taken, default `odom`); `people` as
    /// (x, y, vx, vy, radius) in the robot frame [m, m/s]; `footprint` the table's
    /// footprint for the driver's posture; `velocity` the chair's measured (v [m/s],
    /// ω [rad/s]). Returns a dict: `status` (`assisting`,
    /// `braking`, `invalid_input`), `command` (v [m/s], ω [rad/s]), `force` [N],
    /// `free_time` (float32 per path [s]), `plan`, `screen` [m per sector], `limit`,
    /// `why` and `error`. Input the core refuses (NaN, out of range, time going
    /// backwards) gives `invalid_input`, a zero command and the error's text;
    /// malformed arguments raise `AssistError` naming the field.
    #[pyo3(signature = (t, odom, joystick, scans, people = Vec::new(), footprint = 0, velocity = (0.0, 0.0)))]
    #[allow(clippy::too_many_arguments)]
    fn update<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        odom: &Bound<'py, PyAny>,
        joystick: (f64, f64),
        scans: Vec<Option<Bound<'py, PyAny>>>,
        people: Vec<(f64, f64, f64, f64, f64)>,
        footprint: i64,
        velocity: (f64, f64),
    ) -> PyResult<Bound<'py, PyDict>> {
        let odom = pose_arg("odom", odom)?;
        if scans.len() > 32 {
            return Err(err::<AssistError>(format!(
                "scans: {} scanners, at most 32",
                scans.len()
            )));
        }
        let footprint = usize::try_from(footprint)
            .map_err(|_| err::<AssistError>(format!("footprint {footprint} must be ≥ 0")))?;
        let owned: Vec<Option<OwnedScan>> = scans
            .iter()
            .enumerate()
            .map(|(k, s)| s.as_ref().map(|s| scan_arg(k, s, odom)).transpose())
            .collect::<PyResult<_>>()?;
        let tracked: Vec<TrackedPerson> = people
            .iter()
            .map(|&(x, y, vx, vy, r)| TrackedPerson {
                pos: [x, y],
                vel: [vx, vy],
                radius: r,
            })
            .collect();
        let mut guard = self.state.lock().map_err(|_| {
            err::<AssistError>("the assistance was poisoned by an earlier internal error")
        })?;
        let (assist, out) = &mut *guard;
        let status = errors::guard::<AssistError, _>("Assistance.update", || {
            let views: Vec<Option<ScanView<'_>>> = owned
                .iter()
                .map(|s| {
                    s.as_ref().map(|s| ScanView {
                        t: s.t,
                        cloud: Cloud {
                            pose: s.pose,
                            xs: &s.xs,
                            ys: &s.ys,
                        },
                        beams: Some(ScanBeams {
                            mount: s.mount,
                            angle_min: s.angle_min,
                            increment: s.increment,
                            range_max: s.range_max,
                            ranges: &s.ranges,
                        }),
                    })
                })
                .collect();
            let input = AssistInput {
                perception: Perception {
                    t,
                    odom,
                    velocity: [velocity.0, velocity.1],
                    scans: &views,
                    people: &tracked,
                    footprint,
                },
                joystick: [joystick.0, joystick.1],
            };
            Ok(assist.update(&input, out))
        })?;
        let d = PyDict::new(py);
        let name = match status {
            Status::Assisting => "assisting",
            Status::Braking => "braking",
            Status::InvalidInput => "invalid_input",
        };
        d.set_item("status", name)?;
        d.set_item("command", (out.command[0], out.command[1]))?;
        d.set_item("force", (out.force[0], out.force[1]))?;
        let ft = if out.free_time.len() == self.paths {
            PyArray1::from_slice(py, &out.free_time)
        } else {
            PyArray1::zeros(py, self.paths, false)
        };
        d.set_item("free_time", ft)?;
        d.set_item("plan", out.plan)?;
        d.set_item("screen", out.screen.clone())?;
        d.set_item(
            "limit",
            out.limit.map(|l| {
                serde_json::to_value(l)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_string))
                    .unwrap_or_default()
            }),
        )?;
        d.set_item("why", out.why.as_str())?;
        d.set_item("error", out.error.as_str())?;
        Ok(d)
    }

    /// Starts afresh (a new drive): forgets the memory, the posterior, the
    /// deflection's side and the last cycle's time.
    fn reset(&self) -> PyResult<()> {
        let mut g = self.state.lock().map_err(|_| {
            err::<AssistError>("the assistance was poisoned by an earlier internal error")
        })?;
        g.0.reset();
        Ok(())
    }

    /// The settings as JSON text.
    fn config(&self) -> PyResult<String> {
        let g = self.state.lock().map_err(|_| {
            err::<AssistError>("the assistance was poisoned by an earlier internal error")
        })?;
        Ok(serde_json::to_string(g.0.config()).expect("serialisable"))
    }

    /// Points the memory holds now.
    fn remembered(&self) -> PyResult<usize> {
        let g = self.state.lock().map_err(|_| {
            err::<AssistError>("the assistance was poisoned by an earlier internal error")
        })?;
        Ok(g.0.memory().len())
    }
}
