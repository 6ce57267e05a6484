//! `radhar.Joystick`, `radhar.JoystickMap`, `radhar.SafetyLimiter`,
//! `radhar.HapticGuidance`: shared control.
//!
//! Parameters cross as a mapping or as JSON text, read by serde as an episode's
//! configuration is (`crate::sim::read_config`); a misspelt or out-of-range one raises
//! `ControlConfigError`, both a `ControlError` and a `ConfigError` with its `path`.

use std::sync::Mutex;

use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyType};

use radhar::control::{
    ControlError as CoreControlError, HapticGuidance, Joystick, JoystickMap, JoystickParams,
    LimitReason, SafetyLimiter,
};

use crate::errors::{self, err};
use crate::paths::PyPathSet;
use crate::sim::{config_subclass, param_err, read_config, retype};

pyo3::create_exception!(
    radhar,
    ControlError,
    PyValueError,
    "Bad shared-control input or parameter: the message names it."
);

fn ctl_err(e: CoreControlError) -> PyErr {
    err::<ControlError>(e.to_string())
}

static PARAM_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// `radhar.ControlConfigError`: the error of a shared-control component's parameters.
fn param_error_type(py: Python<'_>) -> PyResult<Bound<'_, PyType>> {
    config_subclass(
        py,
        &PARAM_ERROR,
        "ControlConfigError",
        py.get_type::<ControlError>(),
        "A shared-control parameter misspelt or out of range: a ControlError and a \
         ConfigError, whose `path` names the field within the parameters.",
    )
}

/// The error of a component that refuses its parameters `what`: a parameter out of
/// range is a `ControlConfigError` with its path, anything else a `ControlError`.
fn refused(py: Python<'_>, what: &str, e: CoreControlError) -> PyErr {
    match (e, param_error_type(py)) {
        (CoreControlError::BadParameter(p), Ok(ty)) => retype(param_err(what, &p), &ty),
        (_, Err(e)) => e,
        (other, _) => ctl_err(other),
    }
}

/// A component's parameters `what` from `params` (a mapping or JSON text; None:
/// the defaults), checked by `check`.
fn read_params<T: serde::de::DeserializeOwned + Default>(
    py: Python<'_>,
    what: &str,
    params: Option<&Bound<'_, PyAny>>,
    check: impl FnOnce(&T) -> Result<(), CoreControlError>,
) -> PyResult<T> {
    let p: T = match params {
        None => T::default(),
        Some(o) => {
            let ty = param_error_type(py)?;
            read_config(what, o).map_err(|e| retype(e, &ty))?
        }
    };
    check(&p).map_err(|e| refused(py, what, e))?;
    Ok(p)
}

fn to_json<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string(v).expect("serialisable")
}

/// Adds the control classes.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ControlError", m.py().get_type::<ControlError>())?;
    m.add("ControlConfigError", param_error_type(m.py())?)?;
    m.add_class::<PyJoystick>()?;
    m.add_class::<PyJoystickMap>()?;
    m.add_class::<PySafetyLimiter>()?;
    m.add_class::<PyHapticGuidance>()?;
    m.add_function(wrap_pyfunction!(visual_guidance, m)?)?;
    Ok(())
}

/// Visual guidance: the free reach [m] in `sectors` equal directions around the
/// chair (entry s covers bearings [-pi + s*2pi/n, -pi + (s+1)*2pi/n), 0 = ahead),
/// from every path's collision-free time [s] (float32, path order).
#[pyfunction]
#[pyo3(signature = (paths, free_time, sectors = 36))]
fn visual_guidance<'py>(
    py: Python<'py>,
    paths: PyRef<'_, PyPathSet>,
    free_time: PyReadonlyArray1<'_, f32>,
    sectors: usize,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let v = radhar::control::visual::sector_lengths(&paths.inner, free_time.as_slice()?, sectors)
        .map_err(ctl_err)?;
    Ok(PyArray1::from_vec(py, v))
}

/// The 2-DOF haptic joystick (mass, centring spring, damper, gate, motor).
#[pyclass(frozen, module = "radhar", name = "Joystick")]
pub struct PyJoystick {
    inner: Mutex<Joystick>,
}

#[pymethods]
impl PyJoystick {
    /// A joystick at rest; `params` a mapping or JSON text (default: the compact
    /// 1 kHz stick).
    #[new]
    #[pyo3(signature = (params = None))]
    fn new(py: Python<'_>, params: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let p: JoystickParams = read_params(py, "joystick", params, JoystickParams::validate)?;
        Ok(Self {
            inner: Mutex::new(Joystick::new(p).map_err(|e| refused(py, "joystick", e))?),
        })
    }

    /// Advances `dt` [s] under the hand and motor forces [N]; returns the motor
    /// force applied (clipped) [N].
    fn step(&self, dt: f64, hand: (f64, f64), motor: (f64, f64)) -> PyResult<(f64, f64)> {
        let mut g = self
            .inner
            .try_lock()
            .map_err(|_| PyRuntimeError::new_err("the joystick is busy in another thread"))?;
        errors::guard::<ControlError, _>("Joystick.step", || {
            let m = g
                .step(dt, [hand.0, hand.1], [motor.0, motor.1])
                .map_err(ctl_err)?;
            Ok((m[0], m[1]))
        })
    }

    /// Deflection (forward, turn) [1], inside the unit disc.
    #[getter]
    fn deflection(&self) -> PyResult<(f64, f64)> {
        let g = self
            .inner
            .try_lock()
            .map_err(|_| PyRuntimeError::new_err("the joystick is busy in another thread"))?;
        let d = g.deflection();
        Ok((d[0], d[1]))
    }

    /// The parameters as JSON text.
    fn params(&self) -> PyResult<String> {
        let g = self
            .inner
            .try_lock()
            .map_err(|_| PyRuntimeError::new_err("the joystick is busy in another thread"))?;
        Ok(to_json(g.params()))
    }

    /// Hand force that holds the stick at `deflection` against the spring [N].
    fn holding_force(&self, deflection: (f64, f64)) -> PyResult<(f64, f64)> {
        let g = self
            .inner
            .try_lock()
            .map_err(|_| PyRuntimeError::new_err("the joystick is busy in another thread"))?;
        let f = g.params().holding_force([deflection.0, deflection.1]);
        Ok((f[0], f[1]))
    }
}

/// The map from deflection to the command (v [m/s], ω [rad/s]).
#[pyclass(frozen, module = "radhar", name = "JoystickMap")]
pub struct PyJoystickMap {
    inner: JoystickMap,
}

#[pymethods]
impl PyJoystickMap {
    /// `params` a mapping or JSON text (default: 5 % dead zone, linear, 1 m/s,
    /// 0.6 m/s, 1 rad/s).
    #[new]
    #[pyo3(signature = (params = None))]
    fn new(py: Python<'_>, params: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let inner = read_params(py, "joystick map", params, JoystickMap::validate)?;
        Ok(Self { inner })
    }

    /// The command (v, ω) of a deflection.
    fn command(&self, deflection: (f64, f64)) -> PyResult<(f64, f64)> {
        let c = self
            .inner
            .command([deflection.0, deflection.1])
            .map_err(ctl_err)?;
        Ok((c[0], c[1]))
    }

    /// The parameters as JSON text.
    fn params(&self) -> String {
        to_json(&self.inner)
    }
}

/// The safety limiter.
#[pyclass(frozen, module = "radhar", name = "SafetyLimiter")]
pub struct PySafetyLimiter {
    inner: SafetyLimiter,
}

#[pymethods]
impl PySafetyLimiter {
    /// `params` a mapping or JSON text (default: the default chair's braking, 0.2 s,
    /// 2 cm).
    #[new]
    #[pyo3(signature = (params = None))]
    fn new(py: Python<'_>, params: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let inner = read_params(py, "safety limiter", params, SafetyLimiter::validate)?;
        Ok(Self { inner })
    }

    /// Limits the command `asked` (v, ω) given every path's collision-free time [s]
    /// (float32, path order): a dict with `command` (v, ω), `path` (index or None),
    /// `free` [m, or rad on the spot] and `reason` ("free", "slowed", "blocked").
    fn limit<'py>(
        &self,
        py: Python<'py>,
        asked: (f64, f64),
        paths: PyRef<'_, PyPathSet>,
        free_time: PyReadonlyArray1<'_, f32>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let ft = free_time.as_slice()?;
        let out = self
            .inner
            .limit([asked.0, asked.1], &paths.inner, ft)
            .map_err(ctl_err)?;
        let d = PyDict::new(py);
        d.set_item("command", (out.command[0], out.command[1]))?;
        d.set_item("path", out.path)?;
        d.set_item("free", out.free)?;
        d.set_item(
            "reason",
            match out.reason {
                LimitReason::Free => "free",
                LimitReason::Slowed => "slowed",
                LimitReason::Blocked => "blocked",
                LimitReason::Deflected => "deflected",
                LimitReason::Escaped => "escaped",
            },
        )?;
        Ok(d)
    }

    /// Distance needed to stop from `speed` [m/s], margin included [m].
    fn stopping_distance(&self, speed: f64) -> f64 {
        self.inner.stopping_distance(speed)
    }

    /// The parameters as JSON text.
    fn params(&self) -> String {
        to_json(&self.inner)
    }
}

/// Haptic guidance from the collision-free paths.
#[pyclass(frozen, module = "radhar", name = "HapticGuidance")]
pub struct PyHapticGuidance {
    inner: HapticGuidance,
}

#[pymethods]
impl PyHapticGuidance {
    /// `params` a mapping or JSON text (default: 2 m free, spread 0.1, 2 N resist,
    /// 2.5 N at most).
    #[new]
    #[pyo3(signature = (params = None))]
    fn new(py: Python<'_>, params: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let inner = read_params(py, "haptic guidance", params, HapticGuidance::validate)?;
        Ok(Self { inner })
    }

    /// The guidance over the joystick's workspace: at each of `deflections` (M, 2)
    /// the motor force [N] (M, 2) and the freedom [1] (M,), for the paths' free
    /// times [s] (float32, path order); `map` (a joystick map's parameters, a mapping
    /// or JSON text) places the paths on the stick, `reach` [m] turns spot turns'
    /// angle into length.
    #[pyo3(signature = (paths, free_time, deflections, map = None, reach = 0.6))]
    #[allow(clippy::type_complexity)]
    fn field<'py>(
        &self,
        py: Python<'py>,
        paths: PyRef<'_, PyPathSet>,
        free_time: PyReadonlyArray1<'_, f32>,
        deflections: PyReadonlyArray2<'_, f64>,
        map: Option<&Bound<'py, PyAny>>,
        reach: f64,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>)> {
        let m: JoystickMap = read_params(py, "joystick map", map, JoystickMap::validate)?;
        let shape = deflections.shape().to_vec();
        if shape.len() != 2 || shape[1] != 2 {
            return Err(err::<ControlError>(format!(
                "deflections must be (M, 2), got {shape:?}"
            )));
        }
        let d: Vec<f64> = deflections.as_array().iter().copied().collect();
        if !d.iter().all(|x| x.is_finite()) {
            return Err(err::<ControlError>(
                "deflections must be finite".to_string(),
            ));
        }
        let enc = self
            .inner
            .encode(&paths.inner, free_time.as_slice()?, &m, reach)
            .map_err(ctl_err)?;
        let (mut forces, mut freedom) = (Vec::with_capacity(d.len()), Vec::with_capacity(shape[0]));
        for k in 0..shape[0] {
            let g = self.inner.force([d[2 * k], d[2 * k + 1]], &enc);
            forces.extend_from_slice(&g.force);
            freedom.push(g.freedom);
        }
        Ok((
            PyArray1::from_vec(py, forces).reshape([shape[0], 2])?,
            PyArray1::from_vec(py, freedom),
        ))
    }

    /// The parameters as JSON text.
    fn params(&self) -> String {
        to_json(&self.inner)
    }
}
