//! `radhar.CollisionTable`: the precomputed path-set collision table and its queries.
//!
//! A table object keeps one `Occupancy` and one `QueryScratch` behind a mutex, so that
//! a warm query allocates nothing on the Rust side: the cell indices are copied once,
//! into the reused occupancy, and the results are written straight into the output
//! array.
//!
//! The GIL: queries (about 10 µs on the paper's table) keep it. Releasing it costs
//! only about 0.05 µs, but a thread that gives the GIL away waits, when another thread
//! is busy, up to the interpreter's switch interval (5 ms by default) to get it back:
//! latency a control loop must not have. Everything slow releases it: build, load,
//! save, cached, clearance (a distance transform of the whole grid, milliseconds).
//!
//! Locking (no deadlock with the GIL): the query state is only ever taken with
//! `try_lock`, with the GIL held, and a query that finds it taken uses a fresh state;
//! the clearance state is locked only inside a GIL-free section that calls no Python.

use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard, TryLockError};

use numpy::{PyArray1, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use radhar::collision::{CacheStatus, ClearanceScratch, CollisionTable, QueryScratch};
use radhar::geometry::Footprint;
use radhar::grid::{GridSpec, Occupancy, TimedCell};
use radhar::paths::PathSet;

use crate::arrays::{numpy, out_f32, shape_str, with_cells, with_f32, with_mask, with_points};
use crate::errors::{self, BuildError, QueryError, TableFileError};
use crate::geometry::{footprints_arg, PyFootprint};
use crate::grid::{grid_err, PyGridSpec};
use crate::paths::PyPathSet;

fn query_err(msg: String) -> PyErr {
    errors::err::<QueryError>(msg)
}

/// The reusable state of queries.
struct Online {
    occ: Occupancy,
    scratch: QueryScratch,
    /// Cell indices converted from arrays that are not contiguous uint32.
    cells: Vec<u32>,
    timed: Vec<TimedCell>,
}

impl Online {
    fn new(spec: &GridSpec) -> Self {
        Self {
            occ: Occupancy::empty(spec),
            scratch: QueryScratch::default(),
            cells: Vec::new(),
            timed: Vec::new(),
        }
    }
}

/// The table's shared query state, or a fresh one when another thread holds it.
enum OnlineRef<'a> {
    Shared(MutexGuard<'a, Online>),
    Own(Box<Online>),
}

impl std::ops::Deref for OnlineRef<'_> {
    type Target = Online;
    fn deref(&self) -> &Online {
        match self {
            Self::Shared(g) => g,
            Self::Own(o) => o,
        }
    }
}

impl std::ops::DerefMut for OnlineRef<'_> {
    fn deref_mut(&mut self) -> &mut Online {
        match self {
            Self::Shared(g) => g,
            Self::Own(o) => o,
        }
    }
}

/// The precomputed collision table of a path set × one or more footprints on one
/// local grid (paper section III). Queries give every path's collision-free time [s]:
/// never later than the exact first contact, at most about one cell of travel earlier.
#[pyclass(frozen, module = "radhar", name = "CollisionTable")]
pub struct PyCollisionTable {
    pub table: Arc<CollisionTable>,
    online: Mutex<Online>,
    clear: Mutex<(Occupancy, ClearanceScratch)>,
}

/// Locks `m`; a panic caught while it was held leaves it poisoned, and its state is
/// then started afresh by `fresh`.
fn lock_fresh<'a, T>(m: &'a Mutex<T>, fresh: impl FnOnce() -> T) -> MutexGuard<'a, T> {
    match m.lock() {
        Ok(g) => g,
        Err(poisoned) => {
            let mut g = poisoned.into_inner();
            *g = fresh();
            m.clear_poison();
            g
        }
    }
}

impl PyCollisionTable {
    pub(crate) fn wrap(table: CollisionTable) -> Self {
        let table = Arc::new(table);
        let online = Mutex::new(Online::new(table.spec()));
        let clear = Mutex::new((Occupancy::empty(table.spec()), ClearanceScratch::default()));
        Self {
            table,
            online,
            clear,
        }
    }

    /// The query state, never waited for: converting an argument may run Python code
    /// or let numpy release the GIL, so another thread may hold the state meanwhile; a
    /// call that finds it taken works on a fresh state of its own (which allocates).
    fn online(&self) -> OnlineRef<'_> {
        match self.online.try_lock() {
            Ok(g) => OnlineRef::Shared(g),
            Err(TryLockError::Poisoned(p)) => {
                let mut g = p.into_inner();
                *g = Online::new(self.table.spec());
                self.online.clear_poison();
                OnlineRef::Shared(g)
            }
            Err(TryLockError::WouldBlock) => {
                OnlineRef::Own(Box::new(Online::new(self.table.spec())))
            }
        }
    }

    /// `footprint` as an index of the table's footprints, or a `QueryError` naming it.
    pub(crate) fn footprint_index(&self, footprint: i64) -> PyResult<usize> {
        let count = self.table.footprints().len();
        usize::try_from(footprint)
            .ok()
            .filter(|&f| f < count)
            .ok_or_else(|| {
                query_err(format!(
                    "footprint {footprint} is not in the table (it has {count}); pick 0..{count}"
                ))
            })
    }

    /// Fills the occupancy's timed cells from `timed` (or clears them).
    fn set_timed(&self, on: &mut Online, timed: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        on.timed.clear();
        if let Some(t) = timed {
            read_timed(t, &mut on.timed)?;
        }
        on.occ
            .set_timed(&on.timed)
            .map_err(|e| errors::grid("timed", e))
    }

    /// Runs the query on the occupancy already set and writes `out`.
    fn run_query<'py>(
        &self,
        py: Python<'py>,
        on: &mut Online,
        footprint: usize,
        out: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let out = out_f32(py, out, self.table.len(), query_err)?;
        {
            let mut w = out
                .try_readwrite()
                .map_err(|e| query_err(format!("out: {e}")))?;
            let o = w
                .as_slice_mut()
                .map_err(|e| query_err(format!("out: {e}")))?;
            let Online { occ, scratch, .. } = on;
            errors::guard::<QueryError, _>("CollisionTable.query", || {
                self.table
                    .query(occ, footprint, scratch, o)
                    .map_err(errors::query)
            })?;
        }
        Ok(out)
    }
}

/// Reads timed cells: a float array-like of shape (m, 3) of rows [cell, t0 s, t1 s], or
/// a structured array with fields `cell`, `t0`, `t1`.
fn read_timed(obj: &Bound<'_, PyAny>, out: &mut Vec<TimedCell>) -> PyResult<()> {
    let py = obj.py();
    let arr = numpy(py)?
        .call_method1("asarray", (obj,))
        .map_err(|e| grid_err(format!("timed: cannot read as an array: {e}")))?
        .cast_into::<PyUntypedArray>()
        .map_err(|_| grid_err("timed: numpy did not return an array".into()))?;
    let f64_col = |a: Bound<'_, PyAny>| -> PyResult<Vec<f64>> {
        let c = numpy(py)?
            .call_method1("ascontiguousarray", (a, numpy::dtype::<f64>(py)))
            .map_err(|e| grid_err(format!("timed: {e}")))?
            .cast_into::<PyArray1<f64>>()
            .map_err(|_| grid_err("timed: fields must be 1-D".into()))?;
        let r = c
            .try_readonly()
            .map_err(|e| grid_err(format!("timed: {e}")))?;
        Ok(r.as_array().to_vec())
    };
    let (cell, t0, t1) = if arr.dtype().has_fields() {
        let names = arr.dtype().names().unwrap_or_default();
        for f in ["cell", "t0", "t1"] {
            if !names.iter().any(|n| n == f) {
                return Err(grid_err(format!(
                    "timed: structured array without field {f:?}; give fields cell (uint32), t0, t1 (float32, s)"
                )));
            }
        }
        if arr.ndim() != 1 {
            return Err(grid_err(format!(
                "timed: structured array of shape {}; give 1-D",
                shape_str(arr.shape())
            )));
        }
        (
            f64_col(arr.get_item("cell")?)?,
            f64_col(arr.get_item("t0")?)?,
            f64_col(arr.get_item("t1")?)?,
        )
    } else {
        let shape = arr.shape().to_vec();
        let empty = arr.is_empty() && shape.len() == 1;
        if !empty && (shape.len() != 2 || shape[1] != 3) {
            return Err(grid_err(format!(
                "timed: array of shape {}; give shape (m, 3) of rows [cell, t0 s, t1 s]",
                shape_str(&shape)
            )));
        }
        if empty {
            return Ok(());
        }
        let kind = arr.dtype().kind();
        if !matches!(kind, b'f' | b'i' | b'u') {
            return Err(grid_err(format!(
                "timed: dtype {}; give numbers [cell, t0 s, t1 s]",
                arr.dtype()
            )));
        }
        let col = |k: usize| -> PyResult<Vec<f64>> {
            let idx = (pyo3::types::PySlice::full(py), k).into_pyobject(py)?;
            f64_col(arr.get_item(idx)?)
        };
        (col(0)?, col(1)?, col(2)?)
    };
    out.reserve(cell.len());
    for (k, ((&c, &a), &b)) in cell.iter().zip(&t0).zip(&t1).enumerate() {
        if !(c >= 0.0 && c.fract() == 0.0 && c <= u32::MAX as f64) {
            return Err(grid_err(format!(
                "timed[{k}]: cell = {c} is not a cell index"
            )));
        }
        if !(a.is_finite() && b.is_finite()) {
            return Err(grid_err(format!(
                "timed[{k}]: window [{a}, {b}] s is not finite"
            )));
        }
        out.push(TimedCell {
            cell: c as u32,
            t0: a as f32,
            t1: b as f32,
        });
    }
    Ok(())
}

fn status_str(s: &CacheStatus) -> String {
    match s {
        CacheStatus::Loaded => "loaded".into(),
        CacheStatus::Built => "built".into(),
        CacheStatus::Rebuilt(why) => format!("rebuilt: {why}"),
    }
}

/// The table build of `paths` × `footprints` on `spec`, without the GIL.
pub fn build_table(
    py: Python<'_>,
    paths: &PathSet,
    footprints: &[Footprint],
    spec: &GridSpec,
) -> PyResult<CollisionTable> {
    py.detach(|| {
        errors::guard::<BuildError, _>("CollisionTable.build", || {
            CollisionTable::build(paths, footprints, spec).map_err(errors::build)
        })
    })
}

#[pymethods]
impl PyCollisionTable {
    /// Builds the table of `paths` × `footprints` (one Footprint or a list; queries pick
    /// one by index) over the local grid `spec`, on all cores, without the GIL.
    #[staticmethod]
    fn build(
        py: Python<'_>,
        paths: PyRef<'_, PyPathSet>,
        footprints: &Bound<'_, PyAny>,
        spec: PyRef<'_, PyGridSpec>,
    ) -> PyResult<Self> {
        let fps = footprints_arg(footprints)?;
        Ok(Self::wrap(build_table(
            py,
            &paths.inner,
            &fps,
            &spec.inner,
        )?))
    }

    /// Loads the table for these parameters from the folder `dir`, or builds it and
    /// saves it there when the file is missing, corrupt or for other parameters.
    /// Returns (table, status), status "loaded", "built" or "rebuilt: <why>".
    #[staticmethod]
    fn cached(
        py: Python<'_>,
        dir: PathBuf,
        paths: PyRef<'_, PyPathSet>,
        footprints: &Bound<'_, PyAny>,
        spec: PyRef<'_, PyGridSpec>,
    ) -> PyResult<(Self, String)> {
        let fps = footprints_arg(footprints)?;
        let (p, s) = (&paths.inner, &spec.inner);
        let (t, status) = py.detach(|| {
            errors::guard::<TableFileError, _>("CollisionTable.cached", || {
                CollisionTable::cached(&dir, p, &fps, s).map_err(errors::table_io)
            })
        })?;
        Ok((Self::wrap(t), status_str(&status)))
    }

    /// Writes the table to the file `path` (atomically: a temporary file renamed into
    /// place); raises TableFileError (an OSError).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| {
            errors::guard::<TableFileError, _>("CollisionTable.save", || {
                self.table.save(&path).map_err(errors::table_io)
            })
        })
    }

    /// Reads a table file, checking its version, checksum and layout; raises
    /// TableFileError (an OSError) naming the file when it is unreadable or corrupt.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let t = py.detach(|| {
            errors::guard::<TableFileError, _>("CollisionTable.load", || {
                CollisionTable::load(&path).map_err(errors::table_io)
            })
        })?;
        Ok(Self::wrap(t))
    }

    /// As `load`, and checks that the file was built for exactly these paths,
    /// footprints and grid (TableFileError otherwise).
    #[staticmethod]
    fn load_matching(
        py: Python<'_>,
        path: PathBuf,
        paths: PyRef<'_, PyPathSet>,
        footprints: &Bound<'_, PyAny>,
        spec: PyRef<'_, PyGridSpec>,
    ) -> PyResult<Self> {
        let fps = footprints_arg(footprints)?;
        let (p, s) = (&paths.inner, &spec.inner);
        let t = py.detach(|| {
            errors::guard::<TableFileError, _>("CollisionTable.load_matching", || {
                CollisionTable::load_matching(&path, p, &fps, s).map_err(errors::table_io)
            })
        })?;
        Ok(Self::wrap(t))
    }

    /// The local grid the table was built for.
    #[getter]
    fn spec(&self) -> PyGridSpec {
        PyGridSpec {
            inner: *self.table.spec(),
        }
    }

    /// The paths, in the user's order (the order of every per-path result).
    #[getter]
    fn paths(&self) -> PyPathSet {
        PyPathSet {
            inner: self.table.paths().clone(),
        }
    }

    /// The footprints; queries choose one by its index in this list.
    #[getter]
    fn footprints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let fps: Vec<PyFootprint> = self
            .table
            .footprints()
            .iter()
            .map(|f| PyFootprint { inner: f.clone() })
            .collect();
        PyList::new(py, fps)
    }

    /// Number of paths.
    fn __len__(&self) -> usize {
        self.table.len()
    }

    /// Memory of the table's arrays [bytes].
    #[getter]
    fn nbytes(&self) -> usize {
        self.table.bytes()
    }

    /// Size figures: {"entries": (cell, path) entries outside the start footprints,
    /// "windows": 32-path windows holding them, "zero_cells": cells under a footprint
    /// at the start pose, "bytes": memory of the arrays}, summed over footprints.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.table.stats();
        let d = PyDict::new(py);
        d.set_item("entries", s.entries)?;
        d.set_item("windows", s.windows)?;
        d.set_item("zero_cells", s.zero_cells)?;
        d.set_item("bytes", s.bytes)?;
        Ok(d)
    }

    /// Time step of each path's pose sampling [s], float32, user order.
    fn step_durations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_vec(py, self.table.step_durations())
    }

    /// Collision-free time of every path [s] (float32, len(table), user order) against
    /// the occupied cells `cells` (uint32 indices into the grid, any order, repeats
    /// allowed; a C-contiguous np.uint32 array is read without a copy).
    ///
    /// `footprint` indexes `footprints`. `timed` adds cells occupied only during a
    /// window: a float array (m, 3) of rows [cell, t0 s, t1 s], or a structured array
    /// with fields cell, t0, t1. `out`, when given, must be a writeable C-contiguous
    /// float32 array of len(table); it is filled in place and returned.
    #[pyo3(signature = (cells, footprint = 0, timed = None, out = None))]
    fn query<'py>(
        &self,
        py: Python<'py>,
        cells: &Bound<'py, PyAny>,
        footprint: i64,
        timed: Option<&Bound<'py, PyAny>>,
        out: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let fp = self.footprint_index(footprint)?;
        let mut guard = self.online();
        let on = &mut *guard;
        let Online {
            occ, cells: buf, ..
        } = on;
        with_cells(cells, "cells", grid_err, buf, |c| occ.set_cells(c))?
            .map_err(|e| errors::grid("cells", e))?;
        self.set_timed(on, timed)?;
        self.run_query(py, on, fp, out)
    }

    /// As `query`, the occupied cells given by a bool `mask` of shape spec.shape =
    /// (ny, nx), row-major (True = occupied).
    #[pyo3(signature = (mask, footprint = 0, timed = None, out = None))]
    fn query_mask<'py>(
        &self,
        py: Python<'py>,
        mask: &Bound<'py, PyAny>,
        footprint: i64,
        timed: Option<&Bound<'py, PyAny>>,
        out: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let fp = self.footprint_index(footprint)?;
        let spec = *self.table.spec();
        let mut guard = self.online();
        let on = &mut *guard;
        with_mask(mask, spec.ny as usize, spec.nx as usize, grid_err, |m| {
            on.occ.set_mask(m)
        })?
        .map_err(|e| errors::grid("mask", e))?;
        self.set_timed(on, timed)?;
        self.run_query(py, on, fp, out)
    }

    /// As `query`, the occupied cells being those that contain the robot-frame
    /// `points`, an (n, 2) float64 array [m]; points off the grid are ignored,
    /// non-finite points refused.
    #[pyo3(signature = (points, footprint = 0, timed = None, out = None))]
    fn query_points<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
        footprint: i64,
        timed: Option<&Bound<'py, PyAny>>,
        out: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let fp = self.footprint_index(footprint)?;
        let mut guard = self.online();
        let on = &mut *guard;
        with_points(points, "points", grid_err, |p| on.occ.set_points(p))?
            .map_err(|e| errors::grid("points", e))?;
        self.set_timed(on, timed)?;
        self.run_query(py, on, fp, out)
    }

    /// Collision-free length of every path [m] (float32): the distance the robot
    /// origin travels, |v|·t, from the collision-free times `free_time` [s].
    #[pyo3(signature = (free_time, out = None))]
    fn free_length<'py>(
        &self,
        py: Python<'py>,
        free_time: &Bound<'py, PyAny>,
        out: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let n = self.table.len();
        let out = out_f32(py, out, n, query_err)?;
        with_f32(free_time, n, "free_time", query_err, |t| -> PyResult<()> {
            let mut w = out
                .try_readwrite()
                .map_err(|e| query_err(format!("out: {e}")))?;
            let o = w
                .as_slice_mut()
                .map_err(|e| query_err(format!("out: {e}")))?;
            self.table.free_length(t, o).map_err(errors::query)
        })??;
        Ok(out)
    }

    /// Clearance of every path [m] (float32): distance from the footprint swept up to
    /// its collision-free time `free_time[k]` [s] to the nearest occupied cell of
    /// `cells` (uint32 indices), accurate to about one cell; 0 for a path blocked at
    /// once, inf when no cell is occupied. Runs without the GIL (a distance transform
    /// of the whole grid: milliseconds), reusing its working memory between calls.
    #[pyo3(signature = (cells, free_time, footprint = 0, out = None))]
    fn clearance<'py>(
        &self,
        py: Python<'py>,
        cells: &Bound<'py, PyAny>,
        free_time: &Bound<'py, PyAny>,
        footprint: i64,
        out: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let fp = self.footprint_index(footprint)?;
        let n = self.table.len();
        let out = out
            .map(|o| out_f32(py, Some(o), n, query_err))
            .transpose()?;
        // Inputs are copied (small next to the work) so that no numpy memory is read
        // while other Python threads run.
        let mut cell_list = Vec::new();
        with_cells(cells, "cells", grid_err, &mut Vec::new(), |c| {
            cell_list.extend_from_slice(c)
        })?;
        let times = with_f32(free_time, n, "free_time", query_err, |t| t.to_vec())?;
        let result = py.detach(|| {
            errors::guard::<QueryError, _>("CollisionTable.clearance", || {
                let mut st = lock_fresh(&self.clear, || {
                    (
                        Occupancy::empty(self.table.spec()),
                        ClearanceScratch::default(),
                    )
                });
                let (occ, scratch) = &mut *st;
                occ.set_cells(&cell_list)
                    .map_err(|e| errors::grid("cells", e))?;
                let mut res = vec![0f32; n];
                self.table
                    .clearance(occ, fp, &times, scratch, &mut res)
                    .map_err(errors::query)?;
                Ok(res)
            })
        })?;
        match out {
            None => Ok(PyArray1::from_vec(py, result)),
            Some(o) => {
                {
                    let mut w = o
                        .try_readwrite()
                        .map_err(|e| query_err(format!("out: {e}")))?;
                    w.as_slice_mut()
                        .map_err(|e| query_err(format!("out: {e}")))?
                        .copy_from_slice(&result);
                }
                Ok(o)
            }
        }
    }

    fn __repr__(&self) -> String {
        let t = &self.table;
        let g = t.spec();
        format!(
            "CollisionTable({} paths × {} footprint{}, grid {}×{} cells of {} m, {:.1} MiB)",
            t.len(),
            t.footprints().len(),
            if t.footprints().len() == 1 { "" } else { "s" },
            g.nx,
            g.ny,
            g.resolution,
            t.bytes() as f64 / (1024.0 * 1024.0)
        )
    }
}
