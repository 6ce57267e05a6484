//! Fast collision checking of a large, fixed set of circular paths (paper section III).
//!
//! Offline, [`CollisionTable::build`] sweeps each footprint along each path and records,
//! for every cell of the robot-centred local grid, which paths cross it and the
//! earliest time along each at which the footprint touches it. Online,
//! [`CollisionTable::query`] walks only the occupied cells (Algorithm 1 of the paper)
//! and yields every path's collision-free time.
//!
//! The promise: the reported time is never later than the exact first contact of the
//! footprint with an occupied cell's square, and never earlier than the first contact
//! of the footprint grown by one cell width on every side. [`reference`] holds the
//! exact, table-free checker that the randomized tests hold the table to.

mod build;
mod clearance;
mod io;
mod plain;
mod query;
pub mod reference;

pub use build::BuildError;
pub use clearance::ClearanceScratch;
pub use io::{CacheStatus, TableIoError};
pub use plain::PlainTable;
pub use query::{QueryError, QueryScratch};

use crate::geometry::Footprint;
use crate::grid::GridSpec;
use crate::paths::PathSet;

/// Longest path a table may hold, in pose steps (step indices are `i16`).
pub const MAX_STEPS: usize = i16::MAX as usize;

/// The precomputed path-set collision table for one grid, one path set and one or
/// more footprints.
///
/// Time along path k is measured in pose steps of `dt[k]` seconds, chosen so that no
/// footprint point moves more than half a cell between poses.
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionTable {
    spec: GridSpec,
    paths: PathSet,
    footprints: Vec<Footprint>,
    /// Internal path k is user path `order[k]`; internal order groups similar paths.
    order: Vec<u16>,
    /// Step length of internal path k [s].
    dt: Vec<f32>,
    /// Number of steps of internal path k (its horizon is `steps[k]·dt[k]`).
    steps: Vec<i16>,
    layers: Vec<Layer>,
}

/// The part of a table for one footprint.
///
/// Cell c's record is `data[offsets[c]..offsets[c+1]]`: empty, or
/// `[base: u16][windows: u16][wide: u16]`, the window headers `[first internal path:
/// u16]`, the wide entries, then the windows' bytes, [`WINDOW`] per window. A window
/// covers the aligned block of paths `first..first+32`: its byte m is the step of
/// path `first + m` above the base, or [`ABSENT`] when that path does not cross the
/// cell. A wide entry `[path: u16][step: i16]` holds a step too far above the base
/// for a byte. Little-endian. One byte per path, unpacked, so that every kernel
/// path folds a window with plain widening, compare and min operations (a packed
/// window, one byte per crossing path behind a mask, is cheap to expand only with
/// AVX-512 VBMI2).
#[derive(Debug, Clone, PartialEq, Default)]
struct Layer {
    /// Cells that meet the footprint at the start pose: every path collides at t = 0.
    zero_mask: Vec<u64>,
    /// The same cells, sorted.
    zero_cells: Vec<u32>,
    offsets: Vec<u32>,
    data: Vec<u8>,
    /// How long the footprint stays on a cell, for timed cells.
    dwell: Dwell,
    /// Per internal path, the poses before its grown footprint reaches past the grid:
    /// beyond the grid nothing is known, so a path is free at most until then.
    visible: Vec<i16>,
    /// Whether occupied cells inside an occupied region may be skipped: true when
    /// every polygon of the footprint is wider than a cell's diagonal.
    prune_interior: bool,
}

/// Paths one window spans (one 32-lane vector operation).
const WINDOW: usize = 32;
/// A window's byte for a path that does not cross the cell.
const ABSENT: u8 = u8::MAX;
/// Zero bytes after a layer's data, so that an 8-byte header load past a record's
/// end never leaves the data.
const PAD: usize = 32;
/// Bins of [`Dwell`] per path.
const DWELL_BINS: usize = 64;
/// Dwell meaning "until the horizon".
const DWELL_ALL: u16 = u16::MAX;

/// How long (in steps) the footprint of each path stays on a cell once it entered it,
/// at most, by the cell's distance from the path's centre of rotation (its y for a
/// straight path): cells at the same distance ride the same circle through the
/// footprint. Cautious, bin by bin: the longest stay seen in the bin.
#[derive(Debug, Clone, PartialEq, Default)]
struct Dwell {
    /// Smallest distance of each internal path's bins [m].
    lo: Vec<f32>,
    /// Bins per metre of each internal path.
    scale: Vec<f32>,
    /// Stay after entering, cells outside the zero cells: `paths × DWELL_BINS`.
    moving: Vec<u16>,
    /// Last step covered, zero cells: `paths × DWELL_BINS`.
    zero: Vec<u16>,
}

impl Layer {
    #[inline]
    fn is_zero(&self, cell: u32) -> bool {
        self.zero_mask[(cell >> 6) as usize] >> (cell & 63) & 1 != 0
    }

    fn bytes(&self) -> usize {
        self.zero_mask.len() * 8
            + self.zero_cells.len() * 4
            + self.offsets.len() * 4
            + self.data.len()
            + (self.dwell.lo.len() + self.dwell.scale.len()) * 4
            + (self.dwell.moving.len() + self.dwell.zero.len() + self.visible.len()) * 2
    }

    /// Calls `win(base, first path, window bytes)` for each window of cell `c` and
    /// `wide(path, step)` for each wide entry.
    #[inline]
    fn visit(
        &self,
        c: u32,
        mut win: impl FnMut(u16, usize, &[u8; WINDOW]),
        mut wide: impl FnMut(usize, i16),
    ) {
        let rec =
            &self.data[self.offsets[c as usize] as usize..self.offsets[c as usize + 1] as usize];
        if rec.is_empty() {
            return;
        }
        let u16_at = |p: usize| u16::from_le_bytes([rec[p], rec[p + 1]]);
        let (base, nwin, nwide) = (u16_at(0), u16_at(2) as usize, u16_at(4) as usize);
        let bytes = 6 + 2 * nwin + 4 * nwide;
        for (h, w) in rec[6..6 + 2 * nwin]
            .chunks_exact(2)
            .zip(rec[bytes..].chunks_exact(WINDOW))
        {
            let first = u16::from_le_bytes([h[0], h[1]]) as usize;
            win(base, first, w.try_into().expect("a whole window"));
        }
        for w in rec[6 + 2 * nwin..bytes].chunks_exact(4) {
            wide(
                u16::from_le_bytes([w[0], w[1]]) as usize,
                i16::from_le_bytes([w[2], w[3]]),
            );
        }
    }

    /// Calls `f(internal path, step)` for every entry of cell `c`.
    fn entries(&self, c: u32, mut f: impl FnMut(usize, i16)) {
        let f = std::cell::RefCell::new(&mut f);
        self.visit(
            c,
            |base, first, bytes| {
                for (m, &b) in bytes.iter().enumerate() {
                    if b != ABSENT {
                        (f.borrow_mut())(first + m, (base + b as u16) as i16);
                    }
                }
            },
            |k, s| (f.borrow_mut())(k, s),
        );
    }
}

/// Paths of a window that cross its cell.
fn crossing(w: &[u8; WINDOW]) -> usize {
    w.iter().filter(|&&b| b != ABSENT).count()
}

/// The bitmap over `cells` grid cells of the sorted `zero` cells.
fn zero_mask_of(zero: &[u32], cells: usize) -> Vec<u64> {
    let mut mask = vec![0u64; cells.div_ceil(64)];
    for &c in zero {
        mask[(c >> 6) as usize] |= 1 << (c & 63);
    }
    mask
}

/// A cell's distance coordinate for path `(v, ω)`: from the centre of rotation, or
/// the lateral offset y for a straight path [m].
#[inline]
fn dwell_coordinate(v: f64, omega: f64, x: f64, y: f64) -> f64 {
    if omega.abs() < 1e-12 {
        y
    } else {
        let dy = y - v / omega;
        (x * x + dy * dy).sqrt()
    }
}

/// Size figures of a table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct TableStats {
    /// (cell, path) entries outside the start footprint, all footprints.
    pub entries: usize,
    /// 32-path windows holding those entries.
    pub windows: usize,
    /// Cells covered by a footprint at the start pose, all footprints.
    pub zero_cells: usize,
    /// Memory of the table's arrays [bytes].
    pub bytes: usize,
}

impl CollisionTable {
    /// The grid the table was built for.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// The paths, in the user's order.
    pub fn paths(&self) -> &PathSet {
        &self.paths
    }

    /// The footprints; queries choose one by index.
    pub fn footprints(&self) -> &[Footprint] {
        &self.footprints
    }

    /// Number of paths.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// Never true: a table holds at least one path.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// Memory of the table's arrays [bytes].
    pub fn bytes(&self) -> usize {
        self.stats().bytes
    }

    /// Size figures.
    pub fn stats(&self) -> TableStats {
        let (mut narrow, mut windows, mut wide) = (0, 0, 0);
        for l in &self.layers {
            for c in 0..l.offsets.len() as u32 - 1 {
                l.visit(
                    c,
                    |_, _, w| {
                        windows += 1;
                        narrow += crossing(w);
                    },
                    |_, _| wide += 1,
                );
            }
        }
        let entries = narrow + wide;
        TableStats {
            entries,
            windows,
            zero_cells: self.layers.iter().map(|l| l.zero_cells.len()).sum(),
            bytes: self.layers.iter().map(Layer::bytes).sum::<usize>() + self.order.len() * 8,
        }
    }

    /// Windows and entries the static query visits for these cells (for benchmarks).
    pub fn visit_counts(&self, cells: &[u32], footprint: usize) -> (usize, usize) {
        let (mut windows, mut narrow, mut wide) = (0, 0, 0);
        if let Some(l) = self.layers.get(footprint) {
            for &c in cells.iter().filter(|&&c| (c as usize) < self.spec.cells()) {
                l.visit(
                    c,
                    |_, _, w| {
                        windows += 1;
                        narrow += crossing(w);
                    },
                    |_, _| wide += 1,
                );
            }
        }
        (windows, narrow + wide)
    }

    /// Step length [s] of each path, user order.
    pub fn step_durations(&self) -> Vec<f32> {
        let mut out = vec![0.0; self.len()];
        for (k, &u) in self.order.iter().enumerate() {
            out[u as usize] = self.dt[k];
        }
        out
    }

    /// Collision-free length [m] of each path from its collision-free time [s]: the
    /// distance the robot origin travels, |v|·t (0 for turning on the spot).
    pub fn free_length(&self, free_time: &[f32], out: &mut [f32]) -> Result<(), QueryError> {
        query::check_len(free_time.len(), self.len())?;
        query::check_len(out.len(), self.len())?;
        for ((o, &t), p) in out.iter_mut().zip(free_time).zip(self.paths.paths()) {
            *o = (p.v.abs() * t as f64) as f32;
        }
        Ok(())
    }
}
