//! `radhar.GridSpec`: geometry of the robot-centred local grid.

use std::hash::{Hash, Hasher};

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use radhar::grid::{GridError as CoreGridError, GridSpec, Occupancy};

use crate::arrays::{with_cells, with_points};
use crate::errors::{self, GridError};

pub fn grid_err(msg: String) -> PyErr {
    errors::err::<GridError>(msg)
}

/// Cell indices stay within ±2³⁰ so that no index arithmetic of the core overflows.
const MAX_INDEX: i64 = 1 << 30;

/// Geometry of a robot-centred local grid: cell (i, j) covers
/// [i·r, (i+1)·r) × [j·r, (j+1)·r) in the robot frame [m], r the resolution; the grid
/// holds columns i_min..i_min+nx and rows j_min..j_min+ny. Cells are numbered row by
/// row like a numpy array of shape (ny, nx): index = (j − j_min)·nx + (i − i_min).
#[pyclass(frozen, module = "radhar", name = "GridSpec")]
#[derive(Clone)]
pub struct PyGridSpec {
    pub inner: GridSpec,
}

impl PyGridSpec {
    /// Refuses grids whose cell indices leave ±2³⁰ (the core's index arithmetic is i32).
    fn checked(inner: GridSpec) -> PyResult<Self> {
        let far = |lo: i32, n: u32| {
            let (lo, n) = (lo as i64, n as i64);
            lo.abs() > MAX_INDEX || (lo + n).abs() > MAX_INDEX
        };
        if far(inner.i_min, inner.nx) || far(inner.j_min, inner.ny) {
            return Err(grid_err(format!(
                "grid columns {}..{} and rows {}..{} leave the index range ±{MAX_INDEX}; give a grid nearer the origin",
                inner.i_min as i64,
                inner.i_min as i64 + inner.nx as i64,
                inner.j_min as i64,
                inner.j_min as i64 + inner.ny as i64
            )));
        }
        Ok(Self { inner })
    }
}

#[pymethods]
impl PyGridSpec {
    /// GridSpec(resolution, i_min, j_min, nx, ny): cell side `resolution` [m] > 0, first
    /// column `i_min` and row `j_min` (cell indices), `nx` columns and `ny` rows (≥ 1).
    #[new]
    fn new(resolution: f64, i_min: i64, j_min: i64, nx: i64, ny: i64) -> PyResult<Self> {
        for (name, v) in [("nx", nx), ("ny", ny)] {
            if !(1..=MAX_INDEX).contains(&v) {
                return Err(grid_err(format!(
                    "{name} = {v} cells; give 1 ≤ {name} ≤ {MAX_INDEX}"
                )));
            }
        }
        for (name, v) in [("i_min", i_min), ("j_min", j_min)] {
            if v.abs() > MAX_INDEX {
                return Err(grid_err(format!(
                    "{name} = {v} is outside ±{MAX_INDEX}; give a grid nearer the origin"
                )));
            }
        }
        let inner = GridSpec {
            resolution,
            i_min: i_min as i32,
            j_min: j_min as i32,
            nx: nx as u32,
            ny: ny as u32,
        };
        inner.validate().map_err(|e| errors::grid("", e))?;
        Self::checked(inner)
    }

    /// A grid of `length` × `width` [m] centred on the robot origin, cells of
    /// `resolution` [m].
    #[staticmethod]
    fn centred(resolution: f64, length: f64, width: f64) -> PyResult<Self> {
        Self::checked(
            GridSpec::centred(resolution, length, width).map_err(|e| errors::grid("", e))?,
        )
    }

    /// The paper's grid: 2 cm cells over 9.8 m × 7 m (490 × 350 = 171,500 cells).
    #[staticmethod]
    fn paper() -> Self {
        Self {
            inner: GridSpec::paper(),
        }
    }

    /// The smallest grid of cells of `resolution` [m] that covers the robot-frame box
    /// [x0, x1] × [y0, y1] [m] (with a margin of a cell or two).
    #[staticmethod]
    fn covering(resolution: f64, x0: f64, y0: f64, x1: f64, y1: f64) -> PyResult<Self> {
        Self::checked(
            GridSpec::covering(resolution, x0, y0, x1, y1).map_err(|e| errors::grid("", e))?,
        )
    }

    /// Cell side [m].
    #[getter]
    fn resolution(&self) -> f64 {
        self.inner.resolution
    }

    /// Index i of the first column.
    #[getter]
    fn i_min(&self) -> i32 {
        self.inner.i_min
    }

    /// Index j of the first row.
    #[getter]
    fn j_min(&self) -> i32 {
        self.inner.j_min
    }

    /// Number of columns (along x).
    #[getter]
    fn nx(&self) -> u32 {
        self.inner.nx
    }

    /// Number of rows (along y).
    #[getter]
    fn ny(&self) -> u32 {
        self.inner.ny
    }

    /// (ny, nx): the shape of a row-major numpy array of the grid's cells.
    #[getter]
    fn shape(&self) -> (usize, usize) {
        (self.inner.ny as usize, self.inner.nx as usize)
    }

    /// Number of cells, nx·ny.
    #[getter]
    fn cells(&self) -> usize {
        self.inner.cells()
    }

    /// The robot-frame box the grid covers: (xmin, ymin, xmax, ymax) [m].
    #[getter]
    fn extent(&self) -> (f64, f64, f64, f64) {
        let e = self.inner.extent();
        (e[0], e[1], e[2], e[3])
    }

    /// Indices (uint32, sorted, unique) of the cells that contain the robot-frame
    /// `points`, an (n, 2) array [m]; points outside the grid are dropped, non-finite
    /// points refused.
    fn cells_of_points<'py>(
        &self,
        points: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<u32>>> {
        let occ = with_points(points, "points", grid_err, |p| {
            Occupancy::from_points(&self.inner, p)
        })?
        .map_err(|e| errors::grid("points", e))?;
        Ok(PyArray1::from_slice(points.py(), occ.cells()))
    }

    /// Centres of the given cells (uint32 indices) as an (n, 2) float64 array
    /// [x m, y m], robot frame.
    fn cell_centres<'py>(&self, cells: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let spec = self.inner;
        let n = spec.cells();
        let mut buf = Vec::new();
        let flat = with_cells(
            cells,
            "cells",
            grid_err,
            &mut buf,
            |cs| -> PyResult<Vec<f64>> {
                let mut out = Vec::with_capacity(2 * cs.len());
                for (k, &c) in cs.iter().enumerate() {
                    if c as usize >= n {
                        return Err(errors::grid(
                            &format!("cells[{k}]"),
                            CoreGridError::CellOutOfRange {
                                index: c as u64,
                                cells: n,
                            },
                        ));
                    }
                    let b = spec.cell_box(c);
                    out.push((b[0] + b[2]) / 2.0);
                    out.push((b[1] + b[3]) / 2.0);
                }
                Ok(out)
            },
        )??;
        let rows = flat.len() / 2;
        PyArray1::from_vec(cells.py(), flat).reshape([rows, 2])
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyGridSpec>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __hash__(&self) -> u64 {
        let g = &self.inner;
        let mut h = std::collections::hash_map::DefaultHasher::new();
        (g.resolution.to_bits(), g.i_min, g.j_min, g.nx, g.ny).hash(&mut h);
        h.finish()
    }

    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let g = slf.get().inner;
        let args = (g.resolution, g.i_min, g.j_min, g.nx, g.ny).into_pyobject(slf.py())?;
        Ok((slf.get_type().into_any(), args))
    }

    fn __repr__(&self) -> String {
        let g = &self.inner;
        format!(
            "GridSpec(resolution={}, i_min={}, j_min={}, nx={}, ny={})",
            g.resolution, g.i_min, g.j_min, g.nx, g.ny
        )
    }
}
