//! `radhar.PathSet`: the candidate circular paths (v [m/s], ω [rad/s], Δt [s]).

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use radhar::paths::{PathSet, MAX_PATHS};

use crate::arrays::float_rows;
use crate::errors::{self, PathError};

fn path_err(msg: String) -> PyErr {
    errors::err::<PathError>(msg)
}

/// A validated, non-empty set of circular paths: each drives constant linear velocity
/// v [m/s] and angular velocity omega [rad/s] for its horizon [s] from the robot's
/// current pose.
#[pyclass(frozen, module = "radhar", name = "PathSet")]
#[derive(Clone)]
pub struct PyPathSet {
    pub inner: PathSet,
}

#[pymethods]
impl PyPathSet {
    /// PathSet(array): paths from an array-like of shape (n, 3) of rows
    /// [v m/s, omega rad/s, horizon s]; v and omega finite, 0 < horizon < inf.
    #[new]
    fn new(array: &Bound<'_, PyAny>) -> PyResult<Self> {
        let rows = float_rows::<3>(
            array,
            "array",
            "paths [v m/s, omega rad/s, horizon s]",
            path_err,
        )?;
        PathSet::from_triples(&rows)
            .map(|inner| Self { inner })
            .map_err(errors::path)
    }

    /// The grid of nv × nw pairs: v evenly over [-v_max, v_max] [m/s], omega over
    /// [-w_max, w_max] [rad/s], each driven for `horizon` [s]; v-major order, the pair
    /// (0, 0) left out.
    #[staticmethod]
    fn grid(nv: i64, nw: i64, v_max: f64, w_max: f64, horizon: f64) -> PyResult<Self> {
        let count = |name: &str, n: i64| {
            usize::try_from(n)
                .map_err(|_| path_err(format!("path generator: {name} = {n} must be ≥ 1")))
        };
        let (nv, nw) = (count("nv", nv)?, count("nw", nw)?);
        // Checked here: the core would first allocate nv·nw paths.
        if nv.saturating_mul(nw) > MAX_PATHS + 1 {
            return Err(path_err(format!(
                "{nv} × {nw} paths exceed the limit of {MAX_PATHS}"
            )));
        }
        PathSet::grid(nv, nw, v_max, w_max, horizon)
            .map(|inner| Self { inner })
            .map_err(errors::path)
    }

    /// The paper's 1000 paths: 25 speeds over |v| ≤ 1 m/s × 40 turn rates over
    /// |omega| ≤ 1 rad/s, horizon 4 s.
    #[staticmethod]
    fn paper_1000() -> Self {
        Self {
            inner: PathSet::paper_1000(),
        }
    }

    /// The paper's 200 paths (its Fig. 3): 5 speeds × 40 turn rates, horizon 4 s.
    #[staticmethod]
    fn paper_200() -> Self {
        Self {
            inner: PathSet::paper_200(),
        }
    }

    /// The paths as a new (n, 3) float64 array of rows [v m/s, omega rad/s, horizon s].
    #[getter]
    fn array<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let flat: Vec<f64> = self
            .inner
            .paths()
            .iter()
            .flat_map(|p| [p.v, p.omega, p.horizon])
            .collect();
        PyArray1::from_vec(py, flat).reshape([self.inner.len(), 3])
    }

    /// Longest horizon [s].
    #[getter]
    fn max_horizon(&self) -> f64 {
        self.inner.max_horizon()
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyPathSet>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let a = slf.get().array(slf.py())?;
        Ok((slf.get_type().into_any(), PyTuple::new(slf.py(), [a])?))
    }

    fn __repr__(&self) -> String {
        let p = self.inner.paths();
        let vmax = p.iter().map(|q| q.v.abs()).fold(0.0, f64::max);
        let wmax = p.iter().map(|q| q.omega.abs()).fold(0.0, f64::max);
        format!(
            "PathSet({} paths, |v| ≤ {vmax} m/s, |omega| ≤ {wmax} rad/s, horizon ≤ {} s)",
            p.len(),
            self.inner.max_horizon()
        )
    }
}
