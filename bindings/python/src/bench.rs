//! Timing helpers for benchmarks, timed in Rust so that Python's call overhead does not
//! pollute the figures.

use std::time::Instant;

use numpy::PyArray1;
use pyo3::prelude::*;

use radhar::collision::{CollisionTable, PlainTable, QueryScratch};
use radhar::grid::Occupancy;

use crate::arrays::with_cells;
use crate::collision::{build_table, PyCollisionTable};
use crate::errors::{self, QueryError};
use crate::geometry::footprints_arg;
use crate::grid::{grid_err, PyGridSpec};
use crate::kernel::kernel_arg;
use crate::paths::PyPathSet;

const MIB: usize = 1 << 20;

/// Size of the buffer that evicts the caches [bytes]: twice the largest last-level
/// cache that sysfs reports for CPU 0, at least 256 MiB and at most 1 GiB; 1 GiB when
/// sysfs says nothing.
fn eviction_bytes() -> usize {
    let mut l3 = 0usize;
    if let Ok(dir) = std::fs::read_dir("/sys/devices/system/cpu/cpu0/cache") {
        for entry in dir.flatten() {
            let p = entry.path();
            let level = std::fs::read_to_string(p.join("level"))
                .ok()
                .and_then(|s| s.trim().parse::<u32>().ok());
            let size = std::fs::read_to_string(p.join("size"))
                .ok()
                .and_then(|s| parse_size(s.trim()));
            if let (Some(lv), Some(sz)) = (level, size) {
                if lv >= 3 {
                    l3 = l3.max(sz);
                }
            }
        }
    }
    if l3 == 0 {
        1024 * MIB
    } else {
        (2 * l3).clamp(256 * MIB, 1024 * MIB)
    }
}

/// "491520K", "32M", "1G" or plain bytes.
fn parse_size(s: &str) -> Option<usize> {
    let (num, mult) = match s.chars().last()? {
        'K' | 'k' => (&s[..s.len() - 1], 1024),
        'M' | 'm' => (&s[..s.len() - 1], MIB),
        'G' | 'g' => (&s[..s.len() - 1], 1024 * MIB),
        _ => (s, 1),
    };
    num.trim().parse::<usize>().ok().map(|n| n * mult)
}

/// Reads and writes every cache line of `buf`, so that nothing else stays cached.
fn evict(buf: &mut [u64], round: u64) {
    let mut sum = 0u64;
    for x in buf.iter_mut() {
        *x = x.wrapping_add(round);
        sum = sum.wrapping_add(*x);
    }
    std::hint::black_box(sum);
}

/// The default size of the cache-evicting buffer of `time_queries` [bytes].
#[pyfunction]
pub fn cache_eviction_bytes() -> usize {
    eviction_bytes()
}

/// The timers' `repeats` (≥ 0), or a `QueryError` naming it.
fn repeat_count(repeats: i64) -> PyResult<usize> {
    usize::try_from(repeats)
        .map_err(|_| errors::err::<QueryError>(format!("repeats = {repeats} must be ≥ 0")))
}

/// Wall time of each of `repeats` queries [µs], float64, measured with a monotonic
/// clock around the core query alone (no Python, no argument conversion), on the
/// occupied `cells` (uint32 indices) with footprint `footprint`.
///
/// After one untimed warm-up query, with `cold` each timed query is preceded by a
/// read-and-write pass over a scratch buffer of `evict_bytes` bytes (default
/// `cache_eviction_bytes()`: 2 × the last-level cache, 256 MiB … 1 GiB, allocated once
/// per call) so that the table is not in any cache. `kernel` names the kernel path
/// (default: the active one). Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (table, cells, footprint = 0, repeats = 1000, cold = false, evict_bytes = None, kernel = None))]
#[allow(clippy::too_many_arguments)]
pub fn time_queries<'py>(
    py: Python<'py>,
    table: PyRef<'py, PyCollisionTable>,
    cells: &Bound<'py, PyAny>,
    footprint: i64,
    repeats: i64,
    cold: bool,
    evict_bytes: Option<i64>,
    kernel: Option<&str>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let t: &CollisionTable = &table.table;
    let kernel = match kernel {
        Some(k) => kernel_arg(k)?,
        None => radhar::kernel::active(),
    };
    let (fp, repeats) = (table.footprint_index(footprint)?, repeat_count(repeats)?);
    let evict_len = match evict_bytes {
        None => eviction_bytes(),
        Some(b) => usize::try_from(b)
            .map_err(|_| errors::err::<QueryError>(format!("evict_bytes = {b} must be ≥ 0")))?,
    };
    let mut buf = Vec::new();
    let occ = with_cells(cells, "cells", grid_err, &mut buf, |c| {
        Occupancy::from_cells(t.spec(), c)
    })?
    .map_err(|e| errors::grid("cells", e))?;
    let times = py.detach(|| {
        errors::guard::<QueryError, _>("time_queries", || {
            let mut scratch = QueryScratch::default();
            let mut out = vec![0f32; t.len()];
            t.query_on(kernel, &occ, fp, &mut scratch, &mut out)
                .map_err(errors::query)?;
            let mut flush = if cold {
                vec![0u64; evict_len / 8]
            } else {
                Vec::new()
            };
            let mut times = Vec::with_capacity(repeats);
            for r in 0..repeats {
                if cold {
                    evict(&mut flush, r as u64 + 1);
                }
                let start = Instant::now();
                let res = t.query_on(kernel, &occ, fp, &mut scratch, &mut out);
                let dt = start.elapsed();
                res.map_err(errors::query)?;
                std::hint::black_box(&out);
                times.push(dt.as_secs_f64() * 1e6);
            }
            Ok(times)
        })
    })?;
    Ok(PyArray1::from_vec(py, times))
}

/// Wall time of building the table of `paths` × `footprints` on `spec` [s], measured
/// in Rust around the core build alone (all cores, without the GIL).
#[pyfunction]
pub fn time_build(
    py: Python<'_>,
    paths: PyRef<'_, PyPathSet>,
    footprints: &Bound<'_, PyAny>,
    spec: PyRef<'_, PyGridSpec>,
) -> PyResult<f64> {
    let fps = footprints_arg(footprints)?;
    let start = Instant::now();
    let t = build_table(py, &paths.inner, &fps, &spec.inner)?;
    let s = start.elapsed().as_secs_f64();
    drop(t);
    Ok(s)
}

/// Wall time of each of `repeats` hot queries [µs], float64, of the plain Algorithm 1
/// on `table`'s entries (a list of (path, first step) per cell, the least step per
/// path over the occupied cells: no windows, no vectors), on the same `cells`; and
/// whether it gave the table's free times bit for bit. The baseline that
/// `radhar bench collision` times the kernels against. Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (table, cells, footprint = 0, repeats = 1000))]
pub fn time_plain_queries<'py>(
    py: Python<'py>,
    table: PyRef<'py, PyCollisionTable>,
    cells: &Bound<'py, PyAny>,
    footprint: i64,
    repeats: i64,
) -> PyResult<(Bound<'py, PyArray1<f64>>, bool)> {
    let t: &CollisionTable = &table.table;
    let (fp, repeats) = (table.footprint_index(footprint)?, repeat_count(repeats)?);
    let mut buf = Vec::new();
    let occ = with_cells(cells, "cells", grid_err, &mut buf, |c| {
        Occupancy::from_cells(t.spec(), c)
    })?
    .map_err(|e| errors::grid("cells", e))?;
    let (times, same) = py.detach(|| {
        errors::guard::<QueryError, _>("time_plain_queries", || {
            let plain = PlainTable::new(t, fp).map_err(errors::query)?;
            let (mut steps, mut out, mut want) =
                (Vec::new(), vec![0f32; t.len()], vec![0f32; t.len()]);
            t.query(&occ, fp, &mut QueryScratch::default(), &mut want)
                .map_err(errors::query)?;
            plain
                .query(&occ, &mut steps, &mut out)
                .map_err(errors::query)?;
            let same = out
                .iter()
                .zip(&want)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            let mut times = Vec::with_capacity(repeats);
            for _ in 0..repeats {
                let start = Instant::now();
                let res = plain.query(&occ, &mut steps, &mut out);
                let dt = start.elapsed();
                res.map_err(errors::query)?;
                std::hint::black_box(&out);
                times.push(dt.as_secs_f64() * 1e6);
            }
            Ok((times, same))
        })
    })?;
    Ok((PyArray1::from_vec(py, times), same))
}
