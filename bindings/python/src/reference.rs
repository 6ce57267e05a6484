//! `radhar.first_contact`: the exact, table-free collision checker, for cross-checks.

use pyo3::prelude::*;

use radhar::collision::reference;
use radhar::paths::CircularPath;

use crate::arrays::{check_finite, float_rows};
use crate::errors::{self, GeometryError, PathError};
use crate::geometry::PyFootprint;

fn geometry_err(msg: String) -> PyErr {
    errors::err::<GeometryError>(msg)
}

/// First time t in [t_start, horizon] [s] at which `footprint`, grown by `grow` [m] on
/// every side, touches one of the closed `boxes` (an (m, 4) array of rows
/// [xmin, ymin, xmax, ymax] [m], robot frame at the path's start) while driving the
/// circular path (v [m/s], omega [rad/s]) for `horizon` [s]; None if it never does.
///
/// Exact (continuous geometry, no grid) and slow: every vertex against every box. The
/// table's query must never report a later time than this with grow = 0 for the
/// boxes of the occupied cells. Runs without the GIL from 1000 boxes on.
#[pyfunction]
#[pyo3(signature = (v, omega, horizon, footprint, boxes, grow = 0.0, t_start = 0.0))]
#[allow(clippy::too_many_arguments)]
pub fn first_contact(
    py: Python<'_>,
    v: f64,
    omega: f64,
    horizon: f64,
    footprint: PyRef<'_, PyFootprint>,
    boxes: &Bound<'_, PyAny>,
    grow: f64,
    t_start: f64,
) -> PyResult<Option<f64>> {
    for (field, value) in [("v", v), ("omega", omega), ("horizon", horizon)] {
        if !value.is_finite() {
            return Err(errors::err::<PathError>(format!(
                "{field} = {value} is not finite"
            )));
        }
    }
    if horizon <= 0.0 {
        return Err(errors::err::<PathError>(format!(
            "horizon = {horizon} s must be > 0"
        )));
    }
    if !(t_start.is_finite() && t_start >= 0.0) {
        return Err(errors::err::<PathError>(format!(
            "t_start = {t_start} s must be finite and ≥ 0"
        )));
    }
    if !(grow.is_finite() && grow >= 0.0) {
        return Err(geometry_err(format!(
            "grow = {grow} m must be finite and ≥ 0"
        )));
    }
    let b = float_rows::<4>(
        boxes,
        "boxes",
        "boxes [xmin, ymin, xmax, ymax] m",
        geometry_err,
    )?;
    check_finite(bytemuck::cast_slice(&b), 4, "boxes", geometry_err)?;
    if let Some(k) = b.iter().position(|r| r[0] > r[2] || r[1] > r[3]) {
        return Err(geometry_err(format!(
            "boxes[{k}] = {:?}: give xmin ≤ xmax and ymin ≤ ymax",
            b[k]
        )));
    }
    let path = CircularPath { v, omega, horizon };
    let fp = &footprint.inner;
    let run = || {
        errors::guard::<GeometryError, _>("first_contact", || {
            Ok(reference::first_contact(&path, fp, &b, grow, t_start))
        })
    };
    // Releasing the GIL pays only for long calls: a thread that gives it away may wait
    // long to get it back while another thread runs Python.
    if b.len() >= DETACH_BOXES {
        py.detach(run)
    } else {
        run()
    }
}

/// Boxes from which `first_contact` runs without the GIL (about a millisecond of work).
const DETACH_BOXES: usize = 1000;
