//! `radhar.Footprint`: the robot's outline, a union of simple polygons [m].

use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};

use radhar::geometry::{Footprint, Polygon};

use crate::arrays::float_rows;
use crate::errors::{self, GeometryError};

fn geometry_err(msg: String) -> PyErr {
    errors::err::<GeometryError>(msg)
}

/// A robot footprint: the union of one or more simple polygons, vertices in metres in
/// the robot frame (x forward, y left, origin at the point that follows the path).
#[pyclass(frozen, module = "radhar", name = "Footprint")]
#[derive(Clone)]
pub struct PyFootprint {
    pub inner: Footprint,
}

/// Reads one polygon's `(k, 2)` vertices [m]; `label` prefixes messages.
fn polygon(obj: &Bound<'_, PyAny>, label: &str) -> PyResult<Polygon> {
    let name = if label.is_empty() {
        "vertices".to_string()
    } else {
        format!("{label} vertices")
    };
    let v = float_rows::<2>(obj, &name, "vertices [x m, y m]", geometry_err)?;
    Polygon::new(v).map_err(|e| {
        if label.is_empty() {
            errors::geometry(e)
        } else {
            geometry_err(format!("{label}: {e}"))
        }
    })
}

#[pymethods]
impl PyFootprint {
    /// Footprint(polygons): the union of `polygons`, each an array-like of shape
    /// (k, 2) of vertices [m] (either orientation; stored counter-clockwise).
    #[new]
    fn new(polygons: &Bound<'_, PyAny>) -> PyResult<Self> {
        if polygons.cast::<numpy::PyUntypedArray>().is_ok() {
            return Err(geometry_err(
                "polygons: give a list of (k, 2) vertex arrays; for one polygon use Footprint.from_vertices".into(),
            ));
        }
        let mut polys = Vec::new();
        for (p, item) in polygons.try_iter()?.enumerate() {
            polys.push(polygon(&item?, &format!("polygon {p}"))?);
        }
        Footprint::new(polys)
            .map(|inner| Self { inner })
            .map_err(errors::geometry)
    }

    /// A footprint of one polygon from its (k, 2) vertices [m].
    #[staticmethod]
    fn from_vertices(vertices: &Bound<'_, PyAny>) -> PyResult<Self> {
        let p = polygon(vertices, "")?;
        Footprint::new(vec![p])
            .map(|inner| Self { inner })
            .map_err(errors::geometry)
    }

    /// The default front-wheel-drive powered wheelchair: 1.05 m long (0.30 m ahead of
    /// the drive axle, 0.75 m behind it), 0.66 m wide, corners chamfered.
    #[staticmethod]
    fn wheelchair() -> Self {
        Self {
            inner: Footprint::wheelchair(),
        }
    }

    /// The default wheelchair with the driver's left arm outside the chair: a
    /// 0.40 m × 0.15 m region beside the left armrest.
    #[staticmethod]
    fn wheelchair_arm_out_left() -> Self {
        Self {
            inner: Footprint::wheelchair_arm_out_left(),
        }
    }

    /// The polygons, each a new (k, 2) float64 array of vertices [m], counter-clockwise.
    #[getter]
    fn polygons<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let arrays = self
            .inner
            .polygons()
            .iter()
            .map(|p| {
                PyArray2::from_vec2(
                    py,
                    &p.vertices().iter().map(|v| v.to_vec()).collect::<Vec<_>>(),
                )
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| geometry_err(e.to_string()))?;
        PyList::new(py, arrays)
    }

    /// Axis-aligned bounds (xmin, ymin, xmax, ymax) [m].
    #[getter]
    fn bounds(&self) -> (f64, f64, f64, f64) {
        let b = self.inner.bounds();
        (b[0], b[1], b[2], b[3])
    }

    /// Largest distance of the footprint from the robot origin [m].
    #[getter]
    fn radius(&self) -> f64 {
        self.inner.radius()
    }

    /// Whether the robot-frame point (x, y) [m] lies inside or on the footprint.
    fn contains(&self, x: f64, y: f64) -> bool {
        self.inner.contains([x, y])
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyFootprint>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let polys = slf.get().polygons(slf.py())?;
        Ok((slf.get_type().into_any(), PyTuple::new(slf.py(), [polys])?))
    }

    fn __repr__(&self) -> String {
        let n = self.inner.polygons().len();
        let v: usize = self
            .inner
            .polygons()
            .iter()
            .map(|p| p.vertices().len())
            .sum();
        let b = self.inner.bounds();
        format!(
            "Footprint({n} polygon{}, {v} vertices, bounds=({:.3}, {:.3}, {:.3}, {:.3}) m)",
            if n == 1 { "" } else { "s" },
            b[0],
            b[1],
            b[2],
            b[3]
        )
    }
}

/// Reads `Footprint | Sequence[Footprint]` into a list.
pub fn footprints_arg(obj: &Bound<'_, PyAny>) -> PyResult<Vec<Footprint>> {
    if let Ok(f) = obj.cast::<PyFootprint>() {
        return Ok(vec![f.get().inner.clone()]);
    }
    let mut out = Vec::new();
    let it = obj.try_iter().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(format!(
            "footprints: expected a Footprint or a list of Footprint, got {}",
            obj.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        ))
    })?;
    for (k, item) in it.enumerate() {
        let item = item?;
        let f = item.cast::<PyFootprint>().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "footprints[{k}]: expected a Footprint, got {}",
                item.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ))
        })?;
        out.push(f.get().inner.clone());
    }
    Ok(out)
}
