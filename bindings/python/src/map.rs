//! `radhar.OccupancyMap`: a world map in ROS map_server format (YAML + PGM/PPM).

use std::path::PathBuf;

use numpy::ndarray::ArrayView2;
use numpy::{
    PyArray1, PyArray2, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use radhar::geometry::Pose2;
use radhar::grid::map::OccupancyMap;

use crate::arrays::{numpy, shape_str};
use crate::errors::{self, GeometryError, GridError, MapError};
use crate::grid::{grid_err, PyGridSpec};

/// A world occupancy map as ROS map_server loads it: cell (col, row) covers
/// [col·r, (col+1)·r) × [row·r, (row+1)·r) [m] in the map frame, whose pose in the world
/// is `origin`; row 0 is the bottom row. Values: 0 free … 100 occupied, −1 unknown.
#[pyclass(frozen, module = "radhar", name = "OccupancyMap")]
pub struct PyOccupancyMap {
    inner: OccupancyMap,
}

#[pymethods]
impl PyOccupancyMap {
    /// Reads a map from its map_server YAML (`image`, `resolution` [m/pixel],
    /// `origin` [x m, y m, yaw rad], `negate`, `occupied_thresh`, `free_thresh`,
    /// optional `mode`) and the PGM/PPM image it names. Raises MapError (an OSError)
    /// naming the file and what to fix.
    #[staticmethod]
    fn load(py: Python<'_>, yaml_path: PathBuf) -> PyResult<Self> {
        let inner = py.detach(|| {
            errors::guard::<MapError, _>("OccupancyMap.load", || {
                OccupancyMap::load(&yaml_path).map_err(errors::map)
            })
        })?;
        Ok(Self { inner })
    }

    /// A map from cell values: an int8 array of shape (height, width), bottom row first
    /// (0 free … 100 occupied, −1 unknown), cells of `resolution` [m], the lower-left
    /// cell's corner at `origin` = (x m, y m, yaw rad) in the world.
    #[staticmethod]
    #[pyo3(
        signature = (data, resolution, origin = (0.0, 0.0, 0.0)),
        text_signature = "(data, resolution, origin=(0.0, 0.0, 0.0))"
    )]
    fn from_array(
        data: &Bound<'_, PyAny>,
        resolution: f64,
        origin: (f64, f64, f64),
    ) -> PyResult<Self> {
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(grid_err(format!(
                "resolution {resolution} m is not positive and finite; give e.g. 0.05"
            )));
        }
        if ![origin.0, origin.1, origin.2].iter().all(|v| v.is_finite()) {
            return Err(errors::err::<GeometryError>(format!(
                "origin ({}, {}, {}) is not finite; give (x m, y m, yaw rad)",
                origin.0, origin.1, origin.2
            )));
        }
        let py = data.py();
        let a = numpy(py)?
            .call_method1("asarray", (data,))
            .map_err(|e| grid_err(format!("data: cannot read as an array: {e}")))?
            .cast_into::<PyUntypedArray>()
            .map_err(|_| grid_err("data: numpy did not return an array".into()))?;
        if a.ndim() != 2 || a.is_empty() {
            return Err(grid_err(format!(
                "data: array of shape {}; give a non-empty (height, width) array",
                shape_str(a.shape())
            )));
        }
        let kind = a.dtype().kind();
        if !(kind == b'i' || kind == b'u') {
            return Err(grid_err(format!(
                "data: dtype {}; give int8 cell values (0 … 100, −1 unknown)",
                a.dtype()
            )));
        }
        let (h, w) = (a.shape()[0], a.shape()[1]);
        let wide = a
            .call_method1("astype", (numpy::dtype::<i64>(py),))?
            .call_method0("ravel")?
            .cast_into::<PyArray1<i64>>()?;
        let r = wide
            .try_readonly()
            .map_err(|e| grid_err(format!("data: {e}")))?;
        let mut values = Vec::with_capacity(h * w);
        for (k, &v) in r.as_array().iter().enumerate() {
            let v = i8::try_from(v).map_err(|_| {
                grid_err(format!(
                    "data[{}, {}] = {v} is outside int8 (−128 … 127)",
                    k / w,
                    k % w
                ))
            })?;
            values.push(v);
        }
        let (wu, hu) = (
            u32::try_from(w).map_err(|_| grid_err(format!("data: width {w} is too large")))?,
            u32::try_from(h).map_err(|_| grid_err(format!("data: height {h} is too large")))?,
        );
        let inner = OccupancyMap::from_values(
            resolution,
            Pose2::new(origin.0, origin.1, origin.2),
            wu,
            hu,
            values,
        )
        .map_err(|e| grid_err(e.to_string()))?;
        Ok(Self { inner })
    }

    /// Side of a cell [m].
    #[getter]
    fn resolution(&self) -> f64 {
        self.inner.resolution()
    }

    /// Pose of the map frame in the world (x m, y m, yaw rad): the lower-left corner
    /// of cell (0, 0).
    #[getter]
    fn origin(&self) -> (f64, f64, f64) {
        let o = self.inner.origin();
        (o.x, o.y, o.theta)
    }

    /// Number of columns (along the map's x).
    #[getter]
    fn width(&self) -> u32 {
        self.inner.width()
    }

    /// Number of rows (along the map's y).
    #[getter]
    fn height(&self) -> u32 {
        self.inner.height()
    }

    /// The YAML the map was read from (`<in-memory map>` for `from_array`).
    #[getter]
    fn source(&self) -> String {
        self.inner.source().display().to_string()
    }

    /// How pixels became values: "trinary", "scale" or "raw".
    #[getter]
    fn mode(&self) -> &'static str {
        self.inner.mode().as_str()
    }

    /// The cell values, a read-only int8 array of shape (height, width), bottom row
    /// first: a view of the map's memory (no copy), kept alive by the array.
    #[getter]
    fn data<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<i8>>> {
        let m = &slf.get().inner;
        let view = ArrayView2::from_shape((m.height() as usize, m.width() as usize), m.data())
            .map_err(|e| grid_err(e.to_string()))?;
        // SAFETY: the array borrows the map's cell values, which live as long as the
        // map object passed as the array's base, and never change: the class is frozen
        // and has no method that mutates the map. The array is made read-only below.
        let a = unsafe { PyArray2::borrow_from_array(&view, slf.clone().into_any()) };
        a.getattr("flags")?.setattr("writeable", false)?;
        Ok(a)
    }

    /// Fraction of cells that are occupied (value ≥ 100).
    #[getter]
    fn occupied_fraction(&self) -> f64 {
        self.inner.occupied_fraction()
    }

    /// Fraction of cells that are free (value 0).
    #[getter]
    fn free_fraction(&self) -> f64 {
        self.inner.free_fraction()
    }

    /// Fraction of cells that are unknown (value < 0).
    #[getter]
    fn unknown_fraction(&self) -> f64 {
        self.inner.unknown_fraction()
    }

    /// The occupied cells (uint32 indices, sorted, unique) of the local grid `spec`
    /// cut at the robot's world pose (x m, y m, theta rad). Conservative: every local
    /// cell that overlaps an occupied map cell is occupied; with
    /// `unknown_is_occupied`, unknown cells and everything off the map are too. Keeps
    /// the GIL (a per-tick call, about 0.1 ms on the paper's grid).
    #[pyo3(signature = (x, y, theta, spec, unknown_is_occupied = false))]
    fn local_cells<'py>(
        &self,
        py: Python<'py>,
        x: f64,
        y: f64,
        theta: f64,
        spec: PyRef<'py, PyGridSpec>,
        unknown_is_occupied: bool,
    ) -> PyResult<Bound<'py, PyArray1<u32>>> {
        for (name, v) in [("x", x), ("y", y), ("theta", theta)] {
            if !v.is_finite() {
                return Err(errors::err::<GeometryError>(format!(
                    "pose: {name} = {v} is not finite; give the robot's world pose (x m, y m, theta rad)"
                )));
            }
        }
        // Kept under the GIL: a per-tick call (about 0.1 ms on the paper's grid), and a
        // thread that gives the GIL away may wait long to get it back.
        let spec = spec.inner;
        let cells = errors::guard::<GridError, _>("OccupancyMap.local_cells", || {
            let mut out = Vec::new();
            self.inner.local_occupancy_into(
                Pose2::new(x, y, theta),
                &spec,
                unknown_is_occupied,
                &mut out,
            );
            Ok(out)
        })?;
        Ok(PyArray1::from_vec(py, cells))
    }

    fn __repr__(&self) -> String {
        let m = &self.inner;
        let o = m.origin();
        format!(
            "OccupancyMap({:?}, {}×{} cells of {} m, origin=({}, {}, {}))",
            m.source().display().to_string(),
            m.width(),
            m.height(),
            m.resolution(),
            o.x,
            o.y,
            o.theta
        )
    }
}
