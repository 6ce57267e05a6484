//! `radhar.PlanFilter`: Bayesian plan recognition over a path set.
//!
//! Models cross as a mapping or as JSON text, read by serde as an episode's
//! configuration is (`crate::sim::read_config`); a misspelt field raises
//! `RecognitionConfigError`, both a `RecognitionError` and a `ConfigError` with its
//! `path`.

use std::sync::Mutex;
use std::time::Instant;

use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

use radhar::recognition::{
    PlanFilter, RecognitionError as CoreRecognitionError, TransitionPrior, UserModel,
};

use crate::errors::{self, err};
use crate::paths::PyPathSet;

pyo3::create_exception!(
    radhar,
    RecognitionError,
    PyValueError,
    "Bad recognition input or model: the message names the field or parameter."
);

fn rec_err(e: CoreRecognitionError) -> PyErr {
    err::<RecognitionError>(e.to_string())
}

static MODEL_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// `radhar.RecognitionConfigError`: the error of a misspelt model.
fn model_error_type(py: Python<'_>) -> PyResult<Bound<'_, PyType>> {
    crate::sim::config_subclass(
        py,
        &MODEL_ERROR,
        "RecognitionConfigError",
        py.get_type::<RecognitionError>(),
        "A user model or transition prior misspelt: a RecognitionError and a ConfigError, \
         whose `path` names the field within the model.",
    )
}

/// The model `what` from `obj`, a mapping or JSON text.
fn read_model<T: serde::de::DeserializeOwned>(what: &str, obj: &Bound<'_, PyAny>) -> PyResult<T> {
    let ty = model_error_type(obj.py())?;
    crate::sim::read_config(what, obj).map_err(|e| crate::sim::retype(e, &ty))
}

/// Adds the recognition classes.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("RecognitionError", m.py().get_type::<RecognitionError>())?;
    m.add("RecognitionConfigError", model_error_type(m.py())?)?;
    m.add_class::<PyPlanFilter>()?;
    m.add_function(wrap_pyfunction!(default_user_model, m)?)?;
    m.add_function(wrap_pyfunction!(default_transition_prior, m)?)?;
    m.add_function(wrap_pyfunction!(score_recognition, m)?)?;
    m.add_function(wrap_pyfunction!(plan_commands, m)?)?;
    m.add("LOG_LOSS_FLOOR", radhar::recognition::score::LOG_LOSS_FLOOR)?;
    m.add("DEFAULT_DELTA", radhar::recognition::score::DEFAULT_DELTA)?;
    Ok(())
}

/// The joystick signal each of `paths`' plans predicts for a chair of `limits`
/// (v_max [m/s], v_reverse_max [m/s], omega_max [rad/s]): (N, 2) deflections
/// [forward, turn], each clamped to [-1, 1] (`radhar::recognition::plan_commands`,
/// the parametric user model's mean).
#[pyfunction]
fn plan_commands<'py>(
    py: Python<'py>,
    paths: PyRef<'py, PyPathSet>,
    limits: (f64, f64, f64),
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (v, vr, w) = limits;
    if ![v, vr, w].iter().all(|x| x.is_finite() && *x > 0.0) {
        return Err(PyValueError::new_err(format!(
            "limits ({v}, {vr}, {w}) must be positive and finite (v_max, v_reverse_max, omega_max)"
        )));
    }
    let cmds = radhar::recognition::plan_commands(&paths.inner, [v, vr, w]);
    let rows: Vec<Vec<f64>> = cmds.iter().map(|c| c.to_vec()).collect();
    PyArray2::from_vec2(py, &rows).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// The core's recognition scorer (`radhar::recognition::score`: ties count against
/// the true plan, blocked ticks apart) of `posteriors` (T, N) against `true_plans`
/// (T,; negative: left out), with `blocked` (T,) flags and the plans' `commands`
/// (N, 2) deflections for the scores within `delta`: a dict of the score's fields
/// (the command-space ones None without `commands`), `mass` and `rank` per scored
/// tick as arrays. `delta` None: `DEFAULT_DELTA`.
#[pyfunction]
#[pyo3(signature = (posteriors, true_plans, blocked = None, commands = None, delta = None))]
fn score_recognition<'py>(
    py: Python<'py>,
    posteriors: PyReadonlyArray2<'py, f64>,
    true_plans: PyReadonlyArray1<'py, i64>,
    blocked: Option<PyReadonlyArray1<'py, bool>>,
    commands: Option<PyReadonlyArray2<'py, f64>>,
    delta: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let delta = delta.unwrap_or(radhar::recognition::score::DEFAULT_DELTA);
    let plans = posteriors.shape()[1];
    let post = posteriors.as_slice()?;
    let truth = true_plans.as_slice()?;
    let blocked = blocked.as_ref().map(|b| b.as_slice()).transpose()?;
    let commands: Option<Vec<[f64; 2]>> = match &commands {
        Some(c) if c.shape()[1] != 2 => {
            return Err(rec_err(CoreRecognitionError::BadScore(format!(
                "commands must be (N, 2) (forward, turn) deflections, got {:?}",
                c.shape()
            ))))
        }
        Some(c) => Some(
            c.as_slice()?
                .chunks_exact(2)
                .map(|r| [r[0], r[1]])
                .collect(),
        ),
        None => None,
    };
    let s =
        radhar::recognition::score::score(post, plans, truth, blocked, commands.as_deref(), delta)
            .map_err(rec_err)?;
    let d = PyDict::new(py);
    d.set_item("ticks", s.ticks)?;
    d.set_item("blocked_ticks", s.blocked_ticks)?;
    d.set_item("true_plan_mass", s.true_plan_mass)?;
    d.set_item("top1", s.top1)?;
    d.set_item("top5", s.top5)?;
    d.set_item("log_loss", s.log_loss)?;
    d.set_item("top1_within", s.top1_within)?;
    d.set_item("top5_within", s.top5_within)?;
    d.set_item("mass_within", s.mass_within)?;
    d.set_item("command_error", s.command_error)?;
    d.set_item("delta", s.delta)?;
    let rank: Vec<i64> = s.rank.iter().map(|&r| r as i64).collect();
    d.set_item("mass", PyArray1::from_vec(py, s.mass))?;
    d.set_item("rank", PyArray1::from_vec(py, rank))?;
    Ok(d)
}

/// The default (parametric) user model as JSON text.
#[pyfunction]
fn default_user_model() -> String {
    serde_json::to_string(&UserModel::default()).expect("serialisable")
}

/// The default transition prior as JSON text.
#[pyfunction]
fn default_transition_prior() -> String {
    serde_json::to_string(&TransitionPrior::default()).expect("serialisable")
}

/// The posterior over a path set's plans given the joystick signals so far.
#[pyclass(frozen, module = "radhar", name = "PlanFilter")]
pub struct PyPlanFilter {
    inner: Mutex<PlanFilter>,
}

impl PyPlanFilter {
    fn with<R>(&self, f: impl FnOnce(&mut PlanFilter) -> PyResult<R>) -> PyResult<R> {
        let mut g = self
            .inner
            .try_lock()
            .map_err(|_| PyRuntimeError::new_err("the filter is busy in another thread"))?;
        errors::guard::<RecognitionError, _>("PlanFilter", || f(&mut g))
    }
}

#[pymethods]
impl PyPlanFilter {
    /// A filter over the plans of `paths`; `user_model` and `prior` each a mapping or
    /// JSON text (default: the parametric model and the default prior).
    #[new]
    #[pyo3(signature = (paths, user_model = None, prior = None))]
    fn new(
        paths: PyRef<'_, PyPathSet>,
        user_model: Option<&Bound<'_, PyAny>>,
        prior: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let model = match user_model {
            Some(t) => read_model("user model", t)?,
            None => UserModel::default(),
        };
        let prior = match prior {
            Some(t) => read_model("transition prior", t)?,
            None => TransitionPrior::default(),
        };
        let f = PlanFilter::new(&paths.inner, model, prior).map_err(rec_err)?;
        Ok(Self {
            inner: Mutex::new(f),
        })
    }

    /// One tick: joystick (forward, turn) in [-1, 1], every plan's collision-free
    /// time [s] (float32, path order), `dt` [s]. Returns "updated", "all_blocked" or
    /// "underflow" (then the posterior was reset; it is never NaN).
    fn update(
        &self,
        joystick: (f64, f64),
        free_time: PyReadonlyArray1<'_, f32>,
        dt: f64,
    ) -> PyResult<&'static str> {
        let ft = free_time.as_slice()?;
        self.with(|f| {
            f.update([joystick.0, joystick.1], ft, dt)
                .map(|s| s.as_str())
                .map_err(rec_err)
        })
    }

    /// Probability of each plan (float64, sums to 1).
    #[getter]
    fn posterior<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.with(|f| Ok(PyArray1::from_slice(py, f.posterior())))
    }

    /// Index of the most probable plan.
    fn most_likely(&self) -> PyResult<usize> {
        self.with(|f| Ok(f.most_likely()))
    }

    /// Back to the uniform posterior.
    fn reset(&self) -> PyResult<()> {
        self.with(|f| {
            f.reset();
            Ok(())
        })
    }

    /// The user model as JSON text.
    fn user_model(&self) -> PyResult<String> {
        self.with(|f| Ok(serde_json::to_string(f.user_model()).expect("serialisable")))
    }

    /// ln p(u_k | u_1..k−1) of the last update: NaN before the first one and after
    /// one that found every plan blocked, −inf after an underflow.
    #[getter]
    fn log_evidence(&self) -> PyResult<f64> {
        self.with(|f| Ok(f.log_evidence()))
    }

    /// Probability that the driver is in a spasm after the last update [1]: 0
    /// without the user model's `spasm`, before the first update and after a reset;
    /// after an update that found every plan blocked or underflowed, the prediction
    /// alone.
    #[getter]
    fn spasm_probability(&self) -> PyResult<f64> {
        self.with(|f| Ok(f.spasm_probability()))
    }

    /// Filters a whole drive at once, GIL released: joystick (T, 2), collision-free
    /// times (T, N) float32, `dt` [s]. Returns the pair (log evidence (T,), posteriors
    /// (T, N) with `posteriors=True`, else None); with `spasm=True` the triple (log
    /// evidence, posteriors or None, spasm probability (T,) float64 [1]), each tick's
    /// value as `log_evidence`, `posterior` and `spasm_probability` after it. The
    /// filter is left after the last tick; a bad tick raises, naming it.
    #[pyo3(signature = (joystick, free_time, dt, posteriors = false, spasm = false))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        joystick: PyReadonlyArray2<'_, f64>,
        free_time: PyReadonlyArray2<'_, f32>,
        dt: f64,
        posteriors: bool,
        spasm: bool,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let (js, fs) = (joystick.shape().to_vec(), free_time.shape().to_vec());
        if js.len() != 2 || js[1] != 2 || fs[0] != js[0] {
            return Err(err::<RecognitionError>(format!(
                "joystick must be (T, 2) and free_time (T, N) with the same T; got {js:?} and {fs:?}"
            )));
        }
        let (t, n) = (fs[0], fs[1]);
        // Copied in row order, whatever the arrays' strides.
        let u: Vec<f64> = joystick.as_array().iter().copied().collect();
        let ft: Vec<f32> = free_time.as_array().iter().copied().collect();
        let mut f = self.with(|f| Ok(f.clone()))?;
        let res = py.detach(|| {
            let mut ev = Vec::with_capacity(t);
            let mut post = Vec::with_capacity(if posteriors { t * n } else { 0 });
            let mut q = Vec::with_capacity(if spasm { t } else { 0 });
            for k in 0..t {
                f.update([u[2 * k], u[2 * k + 1]], &ft[k * n..(k + 1) * n], dt)
                    .map_err(|e| format!("tick {k}: {e}"))?;
                ev.push(f.log_evidence());
                if posteriors {
                    post.extend_from_slice(f.posterior());
                }
                if spasm {
                    q.push(f.spasm_probability());
                }
            }
            Ok::<_, String>((ev, post, q))
        });
        let (ev, post, q) = res.map_err(err::<RecognitionError>)?;
        self.with(|g| {
            *g = f;
            Ok(())
        })?;
        let ev = PyArray1::from_vec(py, ev).into_any();
        let post = if posteriors {
            PyArray1::from_vec(py, post).reshape([t, n])?.into_any()
        } else {
            py.None().into_bound(py)
        };
        if spasm {
            PyTuple::new(py, [ev, post, PyArray1::from_vec(py, q).into_any()])
        } else {
            PyTuple::new(py, [ev, post])
        }
    }

    /// Times `repeats` updates with the same input on a copy of the filter: the
    /// duration of each [µs] (for `radhar bench recognition`).
    fn time_updates<'py>(
        &self,
        py: Python<'py>,
        joystick: (f64, f64),
        free_time: PyReadonlyArray1<'_, f32>,
        dt: f64,
        repeats: usize,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let ft = free_time.as_slice()?.to_vec();
        let mut f = self.with(|f| Ok(f.clone()))?;
        let us = py.detach(|| {
            (0..repeats)
                .map(|_| {
                    let t0 = Instant::now();
                    let r = f.update([joystick.0, joystick.1], &ft, dt);
                    let took = t0.elapsed().as_secs_f64() * 1e6;
                    r.map(|_| took)
                })
                .collect::<Result<Vec<f64>, _>>()
        });
        Ok(PyArray1::from_vec(py, us.map_err(rec_err)?))
    }
}
