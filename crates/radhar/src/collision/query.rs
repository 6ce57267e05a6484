//! Online query: every path's collision-free time from the occupied cells.

use super::build::dwell_bin;
use super::{dwell_coordinate, CollisionTable, Layer, ABSENT, DWELL_ALL, DWELL_BINS, WINDOW};
use crate::grid::{GridSpec, Occupancy};
use crate::kernel::{self, Kernel, KernelError};

/// Errors of a query; the control loop gets them as values, never as panics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QueryError {
    /// The footprint index is not in the table.
    #[error("footprint {index} is not in the table (it has {count}); pick 0..{count}")]
    NoSuchFootprint {
        /// Index asked for.
        index: usize,
        /// Footprints in the table.
        count: usize,
    },
    /// An output buffer has the wrong length.
    #[error("buffer holds {got} values; the table has {want} paths")]
    BufferLength {
        /// Length given.
        got: usize,
        /// One value per path.
        want: usize,
    },
    /// The kernel path asked for cannot run on this CPU.
    #[error(transparent)]
    Kernel(#[from] KernelError),
    /// The occupancy was made for another grid.
    #[error("occupancy is on grid {got:?}, the table on {want:?}; cut the local grid with the table's spec")]
    GridMismatch {
        /// Grid of the occupancy.
        got: GridSpec,
        /// Grid of the table.
        want: GridSpec,
    },
}

pub(super) fn check_len(got: usize, want: usize) -> Result<(), QueryError> {
    if got == want {
        Ok(())
    } else {
        Err(QueryError::BufferLength { got, want })
    }
}

/// Reusable working memory of queries, so that a query allocates nothing once warm.
#[derive(Debug, Clone, Default)]
pub struct QueryScratch {
    blocks: Vec<Block>,
    times: Vec<f32>,
    bits: Vec<u64>,
    boundary: Vec<u32>,
}

/// The first-contact steps of 32 consecutive internal paths, one cache line.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
struct Block([i16; WINDOW]);

fn as_steps(blocks: &mut [Block]) -> &mut [i16] {
    // SAFETY: `Block` is `repr(C)` over `[i16; 32]`: the blocks are a contiguous
    // array of i16, and the borrow is carried over.
    unsafe {
        std::slice::from_raw_parts_mut(blocks.as_mut_ptr() as *mut i16, blocks.len() * WINDOW)
    }
}

impl CollisionTable {
    /// Collision-free time of every path against the occupied cells [s], user order.
    ///
    /// `out[k]` is the time at which path k's footprint (`footprint` indexes
    /// [`CollisionTable::footprints`]) first touches an occupied cell, or its horizon
    /// when it stays free: never later than the exact contact, at most one cell of
    /// margin earlier. A path whose footprint would reach past the local grid before
    /// its horizon is free at most until then: beyond the grid nothing is known. Timed cells block a path only if it covers them inside their
    /// window. Allocates nothing once `scratch` has served one query. Runs the
    /// kernel path [`kernel::active`]; every path gives the same times bit for bit.
    pub fn query(
        &self,
        occ: &Occupancy,
        footprint: usize,
        scratch: &mut QueryScratch,
        out: &mut [f32],
    ) -> Result<(), QueryError> {
        self.query_on(kernel::active(), occ, footprint, scratch, out)
    }

    /// [`CollisionTable::query`] on the kernel path `kernel` (for tests and
    /// benchmarks); [`QueryError::Kernel`] when this CPU lacks it.
    pub fn query_on(
        &self,
        kernel: Kernel,
        occ: &Occupancy,
        footprint: usize,
        scratch: &mut QueryScratch,
        out: &mut [f32],
    ) -> Result<(), QueryError> {
        if !kernel.is_available() {
            Kernel::parse(kernel.name())?;
        }
        let layer = self.layer(footprint)?;
        if occ.spec() != &self.spec {
            return Err(QueryError::GridMismatch {
                got: *occ.spec(),
                want: self.spec,
            });
        }
        check_len(out.len(), self.len())?;
        let np = self.len();
        scratch
            .blocks
            .resize(np.div_ceil(WINDOW), Block([i16::MAX; WINDOW]));
        let steps = as_steps(&mut scratch.blocks);
        steps[..np].copy_from_slice(&layer.visible);
        let blocked_now = blocked_at_start(layer, occ.cells()) || {
            let cells =
                if layer.prune_interior && occ.cells().len() >= PRUNE_MIN && clustered(occ.cells())
                {
                    boundary_cells(
                        &self.spec,
                        occ.cells(),
                        &mut scratch.bits,
                        &mut scratch.boundary,
                    );
                    &scratch.boundary[..]
                } else {
                    occ.cells()
                };
            static_kernel(kernel, layer, cells, &mut scratch.blocks);
            false
        };
        let steps = &as_steps(&mut scratch.blocks)[..np];
        let horizons = self.paths.paths();
        let time = |s: i16, n: i16, dt: f32, u: u16| {
            if s == n {
                horizons[u as usize].horizon as f32
            } else {
                s as f32 * dt
            }
        };
        if blocked_now {
            // Timed cells cannot make a path that is blocked now any freer.
            out.fill(0.0);
        } else if occ.timed().is_empty() {
            // Straight into user order: no timed pass to run in internal order.
            for (((&s, &n), &dt), &u) in
                steps.iter().zip(&self.steps).zip(&self.dt).zip(&self.order)
            {
                out[u as usize] = time(s, n, dt, u);
            }
        } else {
            scratch.times.clear();
            scratch.times.extend(
                steps
                    .iter()
                    .zip(&self.steps)
                    .zip(&self.dt)
                    .zip(&self.order)
                    .map(|(((&s, &n), &dt), &u)| time(s, n, dt, u)),
            );
            self.timed_pass(layer, occ, &mut scratch.times);
            for (&t, &u) in scratch.times.iter().zip(&self.order) {
                out[u as usize] = t;
            }
        }
        Ok(())
    }

    /// [`CollisionTable::query`] that also gives each path's collision-free length
    /// [m] (see [`CollisionTable::free_length`]).
    pub fn query_with_length(
        &self,
        occ: &Occupancy,
        footprint: usize,
        scratch: &mut QueryScratch,
        free_time: &mut [f32],
        free_length: &mut [f32],
    ) -> Result<(), QueryError> {
        self.query(occ, footprint, scratch, free_time)?;
        self.free_length(free_time, free_length)
    }

    pub(super) fn layer(&self, footprint: usize) -> Result<&Layer, QueryError> {
        self.layers
            .get(footprint)
            .ok_or(QueryError::NoSuchFootprint {
                index: footprint,
                count: self.layers.len(),
            })
    }

    fn timed_pass(&self, layer: &Layer, occ: &Occupancy, times: &mut [f32]) {
        let r = self.spec.resolution;
        let dw = &layer.dwell;
        for tc in occ.timed() {
            let (t0, t1) = (tc.t0, tc.t1);
            let (i, j) = self.spec.ij(tc.cell);
            let (x, y) = ((i as f64 + 0.5) * r, (j as f64 + 0.5) * r);
            let bin = |k: usize| {
                let p = &self.paths.paths()[self.order[k] as usize];
                let d = dwell_coordinate(p.v, p.omega, x, y) as f32;
                (
                    p.horizon as f32,
                    k * DWELL_BINS + dwell_bin(d, dw.lo[k], dw.scale[k]),
                )
            };
            if layer.is_zero(tc.cell) {
                for (k, t) in times.iter_mut().enumerate() {
                    let (horizon, b) = bin(k);
                    let last = dw.zero[b];
                    let leave = if last == DWELL_ALL {
                        horizon
                    } else {
                        (last as f32 + 1.0) * self.dt[k]
                    };
                    if t0 <= leave.min(horizon) {
                        *t = t.min(t0);
                    }
                }
                continue;
            }
            layer.entries(tc.cell, |k, step| {
                let (horizon, b) = bin(k);
                let stay = dw.moving[b];
                let enter = step as f32 * self.dt[k];
                let leave = if stay == DWELL_ALL {
                    horizon
                } else {
                    ((step as f32 + stay as f32 + 1.0) * self.dt[k]).min(horizon)
                };
                if enter <= t1 && leave >= t0 {
                    times[k] = times[k].min(enter.max(t0));
                }
            });
        }
    }
}

/// Fewest occupied cells for which dropping interior cells pays (measured: below
/// this the pass costs more than it saves on thin walls).
const PRUNE_MIN: usize = 4096;

/// Whether enough of the occupied cells (sorted) have their +x neighbour occupied
/// too for [`boundary_cells`] to pay.
///
/// An interior cell has both x neighbours occupied, so such pairs bound the cells the
/// pruning can drop. It costs about half the kernel's time per cell, so it pays only
/// when most cells are interior; on 20,000 scattered cells (12 % of the grid, almost
/// none interior) it added a quarter to the query. Every 8th cell is looked at: the
/// share is an estimate, and a wrong one costs time, never a result.
fn clustered(cells: &[u32]) -> bool {
    let (mut looked, mut pairs) = (0usize, 0usize);
    for w in cells.windows(2).step_by(CLUSTER_STRIDE) {
        looked += 1;
        pairs += (w[1] == w[0] + 1) as usize;
    }
    2 * pairs >= looked
}

/// Every how many occupied cells [`clustered`] looks at one.
const CLUSTER_STRIDE: usize = 8;

/// The occupied cells (sorted, unique) that have a free or off-grid edge neighbour,
/// sorted, into `out`.
///
/// A cell whose four edge neighbours are occupied is never met first: its boundary
/// lies in theirs, and a footprint larger than a cell that reaches the cell reaches
/// that boundary at the same pose. Dropping such cells changes no result and makes
/// thick walls and solid obstacles cheap. Works on 64-cell words of a bitmap.
///
/// It has to cost well under what the dropped cells would: on the small house (44 %
/// of 10,905 cells interior) the earlier pass cost as much as it saved. So the bitmap
/// is written, never read back while it is set: the cells come sorted, so a word's
/// bits gather in a register and each cell stores the word so far, in four
/// interleaved streams over parts of the cells that share no word (a read-modify-write
/// per cell waited on the previous cell's store to the same word, and walls put
/// thousands of cells in runs). The bitmap has zero words either side of the grid's,
/// so the four neighbour windows are plain shifts of fixed words without bounds
/// tests; only the words between the first and the last cell's are visited and
/// cleared.
fn boundary_cells(spec: &GridSpec, cells: &[u32], bits: &mut Vec<u64>, out: &mut Vec<u32>) {
    out.clear();
    let (Some(&first), Some(&last)) = (cells.first(), cells.last()) else {
        return;
    };
    let words = spec.cells().div_ceil(64);
    let nx = spec.nx as usize;
    // Grid word k is `bits[k + pad]`; the words off the grid stay zero.
    let pad = nx / 64 + 2;
    if bits.len() != words + 2 * pad {
        bits.clear();
        bits.resize(words + 2 * pad, 0);
    }
    set_sorted(cells, &mut bits[pad..pad + words]);
    let (k0, k1) = ((first >> 6) as usize + pad, (last >> 6) as usize + pad);
    let (q, sh) = (nx >> 6, (nx & 63) as u32);
    let b = &bits[..];
    // The 64 cells nx after / before those of word k.
    let up = |k: usize| {
        if sh == 0 {
            b[k + q]
        } else {
            (b[k + q] >> sh) | (b[k + q + 1] << (64 - sh))
        }
    };
    let down = |k: usize| {
        if sh == 0 {
            b[k - q]
        } else {
            (b[k - q - 1] >> (64 - sh)) | (b[k - q] << sh)
        }
    };
    // Bits of the cells on the first or last column, for the word starting at a cell
    // of column `col` (such cells have a neighbour off the grid).
    let edges = |col: usize| -> u64 {
        let mut m = 0u64;
        // Offsets within the word of cells of column 0, and those just before them.
        let mut b = if col == 0 { 0 } else { nx - col };
        while b < 64 + 1 {
            if b < 64 {
                m |= 1 << b;
            }
            if b >= 1 {
                m |= 1 << (b - 1);
            }
            b += nx;
        }
        m
    };
    out.resize(cells.len(), 0);
    let mut len = 0usize;
    let mut col = ((k0 - pad) * 64) % nx;
    for k in k0..=k1 {
        let w = b[k];
        if w != 0 {
            let interior = w
                & ((w >> 1) | (b[k + 1] << 63))
                & ((w << 1) | (b[k - 1] >> 63))
                & up(k)
                & down(k)
                & !edges(col);
            let base = ((k - pad) * 64) as u32;
            let mut boundary = w & !interior;
            while boundary != 0 {
                out[len] = base + boundary.trailing_zeros();
                len += 1;
                boundary &= boundary - 1;
            }
        }
        col += 64;
        while col >= nx {
            col -= nx;
        }
    }
    out.truncate(len);
    // Clear for the next query: only these words were set.
    bits[k0..=k1].fill(0);
}

/// Sets the bits of `cells` (sorted, unique, inside `bits`) in the zeroed `bits`,
/// storing each word whole (see [`boundary_cells`]): four streams over four parts of
/// the cells split where a word begins, so that no two streams write one word.
#[inline(always)]
fn set_sorted(cells: &[u32], bits: &mut [u64]) {
    let n = cells.len();
    let split = |j: usize| {
        let w = cells[n * j / 4] >> 6;
        cells.partition_point(|&c| (c >> 6) < w)
    };
    let (s1, s2, s3) = (split(1), split(2), split(3));
    let (p0, p1, p2, p3) = (&cells[..s1], &cells[s1..s2], &cells[s2..s3], &cells[s3..]);
    // Each stream's word so far and its index (none yet: past every word).
    let mut st = [(0u64, usize::MAX); 4];
    #[inline(always)]
    fn one(st: &mut (u64, usize), c: u32, bits: &mut [u64]) {
        let k = (c >> 6) as usize;
        let acc = if k == st.1 { st.0 } else { 0 } | 1 << (c & 63);
        bits[k] = acc;
        *st = (acc, k);
    }
    let m = p0.len().min(p1.len()).min(p2.len()).min(p3.len());
    let [s0, s1, s2, s3] = &mut st;
    for (((&a, &b), &c), &d) in p0[..m].iter().zip(&p1[..m]).zip(&p2[..m]).zip(&p3[..m]) {
        one(s0, a, bits);
        one(s1, b, bits);
        one(s2, c, bits);
        one(s3, d, bits);
    }
    for (s, p) in [(s0, p0), (s1, p1), (s2, p2), (s3, p3)] {
        for &c in &p[m..] {
            one(s, c, bits);
        }
    }
}

/// Whether an occupied cell (`cells` sorted) meets the footprint at the start pose.
fn blocked_at_start(layer: &Layer, cells: &[u32]) -> bool {
    // Only cells between the first and last zero cell can be one.
    match (layer.zero_cells.first(), layer.zero_cells.last()) {
        (Some(&z0), Some(&z1)) => {
            let (a, b) = (
                cells.partition_point(|&c| c < z0),
                cells.partition_point(|&c| c <= z1),
            );
            cells[a..b].iter().any(|&c| layer.is_zero(c))
        }
        _ => false,
    }
}

/// Algorithm 1 over the static cells, none of them under the footprint now:
/// `steps[k]` becomes the first step at which internal path k meets one. `kernel`
/// must be available (the caller checked).
fn static_kernel(kernel: Kernel, layer: &Layer, cells: &[u32], steps: &mut [Block]) {
    let sparse = sparse(cells);
    match kernel {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the caller checked that the CPU has the path's features; the layer
        // is sound (built, or loaded and validated).
        Kernel::Avx512 => unsafe { avx512::static_kernel(layer, cells, steps, sparse) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        Kernel::Avx2 => unsafe { static_kernel_avx2(layer, cells, steps, sparse) },
        _ => static_kernel_portable(layer, cells, steps, sparse),
    }
}

/// Whether the occupied cells (sorted) are sparse: their records are then scattered
/// over megabytes, and the kernels that can fetch the offsets and records some cells
/// ahead do, so that the misses overlap. Runs of neighbouring cells (walls) stream
/// well without it.
fn sparse(cells: &[u32]) -> bool {
    match (cells.first(), cells.last()) {
        (Some(&a), Some(&b)) => (b - a) as usize > SPARSE_GAP * cells.len(),
        _ => false,
    }
}

/// Mean index gap between occupied cells above which they count as sparse.
const SPARSE_GAP: usize = 4;
/// How many cells ahead the offsets, then the records, are prefetched.
const PREFETCH_OFFSETS: usize = 24;
const PREFETCH_RECORDS: usize = 8;

/// The portable kernel: plain Rust, vectorised by the compiler for the build target.
/// For sparse cells it reads the offsets, then the records, of cells some way ahead
/// (plain loads where there are no prefetch instructions), so that the CPU starts
/// their misses early and several overlap.
fn static_kernel_portable(layer: &Layer, cells: &[u32], blocks: &mut [Block], sparse: bool) {
    if !sparse {
        return static_kernel_generic(layer, cells, blocks, |_| {});
    }
    let (data, offsets) = (&layer.data[..], &layer.offsets[..]);
    let mut sink = 0u32;
    static_kernel_generic(layer, cells, blocks, |i| {
        if let Some(&c) = cells.get(i + PREFETCH_OFFSETS) {
            sink ^= offsets[c as usize];
        }
        if let Some(&c) = cells.get(i + PREFETCH_RECORDS) {
            sink ^= data[offsets[c as usize] as usize] as u32;
        }
    });
    std::hint::black_box(sink);
}

/// The static kernel for AVX2: per window, its 32 bytes widened in two halves,
/// offset by the cell's base, an absent byte's lane set to `0xffff` by its compare
/// mask, and folded into the block by an unsigned minimum. Unsigned is the signed
/// minimum here: every step is in [0, `i16::MAX`] (validated), and `0xffff` lies above
/// them all. 14 operations a window against the portable code's 17 (SSE2 has no
/// unsigned 16-bit minimum, so that one folds with a saturating add instead), and no
/// bounds checks, as in the AVX-512 kernel.
///
/// # Safety
/// The CPU must support AVX2. The layer must be sound (built, or loaded and
/// validated): every window lies inside its record and on a block inside `blocks`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,bmi1,bmi2,popcnt")]
unsafe fn static_kernel_avx2(layer: &Layer, cells: &[u32], blocks: &mut [Block], sparse: bool) {
    // SAFETY: as this function's.
    unsafe {
        if sparse {
            avx2_kernel::<true>(layer, cells, blocks)
        } else {
            avx2_kernel::<false>(layer, cells, blocks)
        }
    }
}

/// [`static_kernel_avx2`]'s loop; `PREFETCH` fetches sparse cells' offsets and
/// records some cells ahead.
///
/// # Safety
/// As [`static_kernel_avx2`]'s.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,bmi1,bmi2,popcnt")]
unsafe fn avx2_kernel<const PREFETCH: bool>(layer: &Layer, cells: &[u32], blocks: &mut [Block]) {
    use std::arch::x86_64::*;
    let t = blocks.as_mut_ptr() as *mut i16;
    let (data, offsets) = (layer.data.as_ptr(), layer.offsets.as_ptr());
    let absent = _mm256_set1_epi16(ABSENT as i16);
    // SAFETY (whole loop): as `Record::at`'s; every window's block of 32 paths (64
    // bytes, aligned) lies inside `blocks`.
    unsafe {
        for i in 0..cells.len() {
            let Some(r) = Record::at::<PREFETCH>(data, offsets, cells, i) else {
                continue;
            };
            let base = _mm256_set1_epi16(r.base);
            for w in 0..r.windows {
                let dst = t.add(r.first(w)) as *mut __m256i;
                let d8 = _mm256_loadu_si256(r.window(w) as *const __m256i);
                // A macro, not a closure: a closure need not inherit AVX2.
                macro_rules! fold {
                    ($dst:expr, $bytes:expr) => {{
                        let b16 = _mm256_cvtepu8_epi16($bytes);
                        let v = _mm256_or_si256(
                            _mm256_add_epi16(b16, base),
                            _mm256_cmpeq_epi16(b16, absent),
                        );
                        _mm256_store_si256($dst, _mm256_min_epu16(_mm256_load_si256($dst), v));
                    }};
                }
                fold!(dst, _mm256_castsi256_si128(d8));
                fold!(dst.add(1), _mm256_extracti128_si256::<1>(d8));
            }
            r.fold_wide(t);
        }
    }
}

/// One occupied cell's record as the intrinsic kernels read it, unchecked:
/// `[base: u16][windows: u16][wide: u16]`, the windows' first paths (u16 each), the
/// wide entries ((path: u16, step: i16) each), then the windows (`WINDOW` bytes each).
/// Every kernel path reads records so (the portable one without prefetches).
#[derive(Clone, Copy)]
struct Record {
    /// The step the window bytes count from.
    base: i16,
    windows: usize,
    wides: usize,
    /// The windows' first paths.
    firsts: *const u8,
    wide: *const u8,
    bytes: *const u8,
}

impl Record {
    /// The record of cell `cells[i]`, None when the cell has none; with `PREFETCH`,
    /// first fetches the offsets and the records of cells some way ahead (sparse
    /// cells, whose misses then overlap; x86-64 only, the intrinsic kernels).
    ///
    /// # Safety
    /// `data` and `offsets` are a sound layer's (built, or loaded and validated), and
    /// every cell of `cells` is on its grid: `offsets[c + 1]` exists, and a record,
    /// its headers and windows lie inside `data`, which is padded so that the 8-byte
    /// header load never leaves it.
    #[inline(always)]
    unsafe fn at<const PREFETCH: bool>(
        data: *const u8,
        offsets: *const u32,
        cells: &[u32],
        i: usize,
    ) -> Option<Self> {
        // SAFETY: as this function's; prefetches never fault.
        unsafe {
            #[cfg(target_arch = "x86_64")]
            {
                use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
                let n = cells.len();
                if PREFETCH && i + PREFETCH_OFFSETS < n {
                    let c = *cells.get_unchecked(i + PREFETCH_OFFSETS) as usize;
                    _mm_prefetch::<_MM_HINT_T0>(offsets.add(c) as *const i8);
                }
                if PREFETCH && i + PREFETCH_RECORDS < n {
                    let c = *cells.get_unchecked(i + PREFETCH_RECORDS) as usize;
                    let rec = data.add(*offsets.add(c) as usize) as *const i8;
                    _mm_prefetch::<_MM_HINT_T0>(rec);
                    _mm_prefetch::<_MM_HINT_T0>(rec.wrapping_add(64));
                }
            }
            let c = *cells.get_unchecked(i) as usize;
            let (a, b) = (*offsets.add(c) as usize, *offsets.add(c + 1) as usize);
            if a == b {
                return None;
            }
            debug_assert!(b - a >= 6);
            let rec = data.add(a);
            // The three u16 of the head, little-endian, in one load.
            let head = u64::from_le((rec as *const u64).read_unaligned());
            let (windows, wides) = ((head >> 16) as u16 as usize, (head >> 32) as u16 as usize);
            let firsts = rec.add(6);
            let wide = firsts.add(2 * windows);
            Some(Self {
                base: head as u16 as i16,
                windows,
                wides,
                firsts,
                wide,
                bytes: wide.add(4 * wides),
            })
        }
    }

    /// The first path of window `w` (< `windows`), a multiple of `WINDOW`.
    ///
    /// # Safety
    /// As [`Record::at`]'s.
    #[inline(always)]
    unsafe fn first(&self, w: usize) -> usize {
        // SAFETY: as this function's.
        unsafe { u16::from_le((self.firsts.add(2 * w) as *const u16).read_unaligned()) as usize }
    }

    /// Window `w`'s `WINDOW` bytes.
    ///
    /// # Safety
    /// As [`Record::at`]'s.
    #[inline(always)]
    unsafe fn window(&self, w: usize) -> *const u8 {
        // SAFETY: as this function's.
        unsafe { self.bytes.add(WINDOW * w) }
    }

    /// Folds the wide entries (paths whose step does not fit a window byte) into the
    /// steps `t`.
    ///
    /// # Safety
    /// As [`Record::at`]'s; `t` holds every path's step.
    #[inline(always)]
    unsafe fn fold_wide(&self, t: *mut i16) {
        for e in 0..self.wides {
            // SAFETY: as this function's.
            unsafe {
                let q = u32::from_le((self.wide.add(4 * e) as *const u32).read_unaligned());
                let d = t.add(q as u16 as usize);
                *d = (*d).min((q >> 16) as u16 as i16);
            }
        }
    }
}

/// Folds one window into its block: lane m takes the step `base + bytes[m]` where
/// the byte is not [`ABSENT`]. Straight-line lane code that compilers vectorise on
/// any target: an absent byte widens to `0x7fff` (its compare mask, `0x7f`, as the
/// high byte), which the saturating add of the base keeps at `i16::MAX`, so no lane
/// needs a select (SSE2 has no blend). Steps are below `i16::MAX` (validated), so
/// the add saturates only absent lanes. The masks are made on the bytes, sixteen to
/// a 128-bit register, and joined to them by the unpacking that widens them (made
/// on the widened lanes, they took twice the compares).
#[inline(always)]
fn fold_window(t: &mut [i16; WINDOW], base: i16, bytes: &[u8; WINDOW]) {
    let mut hi = [0u8; WINDOW];
    for (h, &b) in hi.iter_mut().zip(bytes) {
        *h = (b == ABSENT) as u8 * 0x7f;
    }
    for ((t, &b), &h) in t.iter_mut().zip(bytes).zip(&hi) {
        let v = i16::from_le_bytes([b, h]).saturating_add(base);
        *t = (*t).min(v);
    }
}

/// The kernels' loop over the occupied cells; `prefetch(i)` runs before cell `i`.
/// Records are read as the intrinsic kernels read them ([`Record`]), without bounds
/// checks: slicing each record (its headers, wide entries and windows) cost the
/// portable path a third more time per cell than the AVX2 one on a room's cells,
/// most of which have one window or none.
#[inline(always)]
fn static_kernel_generic(
    layer: &Layer,
    cells: &[u32],
    blocks: &mut [Block],
    mut prefetch: impl FnMut(usize),
) {
    let t = blocks.as_mut_ptr() as *mut i16;
    let (data, offsets) = (layer.data.as_ptr(), layer.offsets.as_ptr());
    // SAFETY (whole loop): the layer is sound (built, or loaded and validated) and
    // the cells are on its grid (an `Occupancy`'s), as `Record::at` needs; every
    // window's block of 32 paths lies inside `blocks`, and its bytes inside its record.
    unsafe {
        for i in 0..cells.len() {
            prefetch(i);
            let Some(r) = Record::at::<false>(data, offsets, cells, i) else {
                continue;
            };
            for w in 0..r.windows {
                fold_window(
                    &mut *(t.add(r.first(w)) as *mut [i16; WINDOW]),
                    r.base,
                    &*(r.window(w) as *const [u8; WINDOW]),
                );
            }
            r.fold_wide(t);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{Block, Layer, Record};
    use std::arch::x86_64::*;

    /// The static kernel with one 32-lane operation per window: the window's bytes
    /// are widened, offset by the cell's base and folded into its block of path
    /// steps by a min masked to the bytes that are not `ABSENT`, stored whole.
    ///
    /// # Safety
    /// The CPU must support AVX-512F/BW/VL. The layer must be sound (built, or
    /// loaded and validated): every window lies inside its record and on a block
    /// inside `blocks`.
    #[target_feature(enable = "avx512f,avx512bw,avx512vl,popcnt")]
    pub(super) unsafe fn static_kernel(
        layer: &Layer,
        cells: &[u32],
        blocks: &mut [Block],
        sparse: bool,
    ) {
        // SAFETY: as this function's.
        unsafe {
            if sparse {
                kernel::<true>(layer, cells, blocks)
            } else {
                kernel::<false>(layer, cells, blocks)
            }
        }
    }

    #[target_feature(enable = "avx512f,avx512bw,avx512vl,popcnt")]
    unsafe fn kernel<const PREFETCH: bool>(layer: &Layer, cells: &[u32], blocks: &mut [Block]) {
        let t = blocks.as_mut_ptr() as *mut i16;
        let (data, offsets) = (layer.data.as_ptr(), layer.offsets.as_ptr());
        let absent = _mm256_set1_epi8(-1);
        // SAFETY (whole loop): as `Record::at`'s. Every window's block of 32 paths lies
        // inside `blocks` (the layer's soundness, checked at build or load); its
        // whole store rewrites the lanes outside the mask with their own values.
        unsafe {
            for i in 0..cells.len() {
                let Some(r) = Record::at::<PREFETCH>(data, offsets, cells, i) else {
                    continue;
                };
                let base = _mm512_set1_epi16(r.base);
                for w in 0..r.windows {
                    // A whole aligned block of 32 paths.
                    let dst = t.add(r.first(w)) as *mut __m512i;
                    let cur = _mm512_load_si512(dst);
                    let d8 = _mm256_loadu_si256(r.window(w) as *const __m256i);
                    let k = _mm256_cmpneq_epi8_mask(d8, absent);
                    let val = _mm512_add_epi16(_mm512_cvtepu8_epi16(d8), base);
                    let mut v = _mm512_mask_min_epi16(cur, k, cur, val);
                    // The store must be whole: it then forwards to the next cell's
                    // load of this block, where a masked store stalls that load
                    // until it reaches the cache (the corridor query was 1.25× slower
                    // so). The empty asm hides from LLVM that the lanes outside the
                    // mask are unchanged, or it would emit the masked store.
                    std::arch::asm!("/* {v} */", v = inout(zmm_reg) v,
                        options(pure, nomem, nostack, preserves_flags));
                    _mm512_store_si512(dst, v);
                }
                r.fold_wide(t);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs of x neighbours count as clustered; scattered cells and vertical lines do
    /// not.
    #[test]
    fn clustered_counts_x_neighbours() {
        assert!(clustered(&[3, 4, 5, 6, 10]));
        assert!(!clustered(&[3, 5, 7, 9]));
        assert!(!clustered(&(0..100).map(|k| k * 490).collect::<Vec<_>>()));
        assert!(clustered(&(0..1000).collect::<Vec<_>>()));
        assert!(clustered(&[]));
    }
    use crate::geometry::Footprint;
    use crate::paths::PathSet;

    /// The boundary cells are those with an edge neighbour free or off the grid, on
    /// grids narrower and wider than a bitmap word, with a width a multiple of 64 or
    /// not, and the bitmap is left clear for the next call.
    #[test]
    fn boundary_cells_match_their_definition() {
        let mut x: u64 = 11;
        let (mut bits, mut out) = (Vec::new(), Vec::new());
        for (w, h) in [(7.0, 5.1), (0.9, 0.5), (1.28, 1.0), (2.56, 0.7), (9.8, 7.0)] {
            let spec = GridSpec::centred(0.02, w, h).unwrap();
            let (nx, ny) = (spec.nx as i64, spec.ny as i64);
            for density in [2u64, 8, 60] {
                let mut cells = Vec::new();
                for c in 0..spec.cells() as u32 {
                    x = x
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    if (x >> 57) < density {
                        cells.push(c);
                    }
                }
                let set: std::collections::HashSet<u32> = cells.iter().copied().collect();
                let has = |i: i64, j: i64| {
                    i >= 0 && j >= 0 && i < nx && j < ny && set.contains(&((j * nx + i) as u32))
                };
                let want: Vec<u32> = cells
                    .iter()
                    .copied()
                    .filter(|&c| {
                        let (i, j) = (c as i64 % nx, c as i64 / nx);
                        !(has(i - 1, j) && has(i + 1, j) && has(i, j - 1) && has(i, j + 1))
                    })
                    .collect();
                boundary_cells(&spec, &cells, &mut bits, &mut out);
                assert_eq!(out, want, "{w} x {h}, density {density}");
                assert!(bits.iter().all(|&b| b == 0), "the bitmap is left clear");
            }
            boundary_cells(&spec, &[], &mut bits, &mut out);
            assert!(out.is_empty());
        }
    }

    /// Dropping interior cells changes no result: solid blobs, the grid's edges and
    /// word boundaries of the bitmap (nx not a multiple of 64).
    #[test]
    fn pruning_interior_cells_changes_nothing() {
        let spec = GridSpec::centred(0.03, 7.3, 5.1).unwrap();
        let paths = PathSet::grid(9, 12, 1.0, 1.0, 3.0).unwrap();
        let t = CollisionTable::build(&paths, &[Footprint::wheelchair()], &spec).unwrap();
        let layer = &t.layers[0];
        assert!(layer.prune_interior);
        let mut x: u64 = 7;
        for scene in 0..20 {
            // Solid discs and the grid's border, away from the chair.
            let mut cells = Vec::new();
            for c in 0..spec.cells() as u32 {
                let b = spec.cell_box(c);
                let (cx, cy) = ((b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0);
                let edge = b[0] < -3.5 || b[2] > 3.5 || b[1] < -2.4 || b[3] > 2.4;
                // Walls two cells thick on all four sides, facing the chair: a rule
                // that dropped a facing cell would change the answer.
                let wall = ((cx.abs() - 2.0).abs() < 0.03 && cy.abs() < 1.8)
                    || ((cy.abs() - 1.6).abs() < 0.03 && cx.abs() < 2.5);
                let near = cx.abs() < 1.0 && cy.abs() < 0.6;
                if !near
                    && (edge
                        || wall
                        || ((cx - 1.5).powi(2) + (cy - 0.3 * scene as f64 / 10.0).powi(2)).sqrt()
                            < 0.8)
                {
                    cells.push(c);
                }
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                if !near && (x >> 56) == 0 {
                    cells.push(c);
                }
            }
            cells.sort_unstable();
            cells.dedup();
            assert!(cells.len() >= PRUNE_MIN, "{} cells", cells.len());
            // The query below prunes these cells, or this test would test nothing.
            assert!(clustered(&cells), "scene {scene} is not clustered");
            let occ = Occupancy::from_cells(&spec, &cells).unwrap();
            let mut pruned = vec![0f32; t.len()];
            t.query(&occ, 0, &mut QueryScratch::default(), &mut pruned)
                .unwrap();
            let mut blocks = vec![Block([i16::MAX; WINDOW]); t.len().div_ceil(WINDOW)];
            as_steps(&mut blocks)[..t.len()].copy_from_slice(&layer.visible);
            assert!(!blocked_at_start(layer, &cells));
            static_kernel_portable(layer, &cells, &mut blocks, false);
            let all = as_steps(&mut blocks);
            for k in 0..t.len() {
                let want = if all[k] == t.steps[k] {
                    paths.paths()[t.order[k] as usize].horizon as f32
                } else {
                    all[k] as f32 * t.dt[k]
                };
                assert_eq!(pruned[t.order[k] as usize], want, "scene {scene} path {k}");
            }
            let (mut bits, mut out) = (Vec::new(), Vec::new());
            boundary_cells(&spec, &cells, &mut bits, &mut out);
            assert!(
                out.len() < cells.len(),
                "nothing was pruned in scene {scene}"
            );
        }
    }
}
