//! Online query: every path's collision-free time from the occupied cells.

use super::build::dwell_bin;
use super::{dwell_coordinate, CollisionTable, Layer, DWELL_ALL, DWELL_BINS, WIDE};
use crate::grid::{GridSpec, Occupancy};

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
    steps: Vec<i16>,
    times: Vec<f32>,
}

impl CollisionTable {
    /// Collision-free time of every path against the occupied cells [s], user order.
    ///
    /// `out[k]` is the time at which path k's footprint (`footprint` indexes
    /// [`CollisionTable::footprints`]) first touches an occupied cell, or its horizon
    /// when it stays free: never later than the exact contact, at most one cell of
    /// margin earlier. Timed cells block a path only if it covers them inside their
    /// window. Allocates nothing once `scratch` has served one query.
    pub fn query(
        &self,
        occ: &Occupancy,
        footprint: usize,
        scratch: &mut QueryScratch,
        out: &mut [f32],
    ) -> Result<(), QueryError> {
        let layer = self.layer(footprint)?;
        if occ.spec() != &self.spec {
            return Err(QueryError::GridMismatch { got: *occ.spec(), want: self.spec });
        }
        check_len(out.len(), self.len())?;
        scratch.steps.clear();
        scratch.steps.extend_from_slice(&self.steps);
        let blocked_now = static_kernel(layer, occ.cells(), &mut scratch.steps);
        scratch.times.clear();
        if blocked_now {
            scratch.times.resize(self.len(), 0.0);
        } else {
            let horizons = self.paths.paths();
            scratch.times.extend(scratch.steps.iter().zip(&self.steps).zip(&self.dt).zip(&self.order).map(
                |(((&s, &n), &dt), &u)| {
                    if s == n {
                        horizons[u as usize].horizon as f32
                    } else {
                        s as f32 * dt
                    }
                },
            ));
        }
        if !occ.timed().is_empty() {
            self.timed_pass(layer, occ, &mut scratch.times);
        }
        for (&t, &u) in scratch.times.iter().zip(&self.order) {
            out[u as usize] = t;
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
            .ok_or(QueryError::NoSuchFootprint { index: footprint, count: self.layers.len() })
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
                (p.horizon as f32, k * DWELL_BINS + dwell_bin(d, dw.lo[k], dw.scale[k]))
            };
            if layer.is_zero(tc.cell) {
                for (k, t) in times.iter_mut().enumerate() {
                    let (horizon, b) = bin(k);
                    let last = dw.zero[b];
                    let leave = if last == DWELL_ALL { horizon } else { (last as f32 + 1.0) * self.dt[k] };
                    if t0 <= leave.min(horizon) {
                        *t = t.min(t0);
                    }
                }
                continue;
            }
            let base = layer.runs(tc.cell, |_, _, _, _| {});
            layer.runs(tc.cell, |first, n, wide, bytes| {
                for m in 0..n {
                    let k = first + m;
                    let step = step_of(base, wide, bytes, m);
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
                }
            });
        }
    }
}

/// Step `m` of a run.
#[inline]
fn step_of(base: u16, wide: bool, bytes: &[u8], m: usize) -> i16 {
    if wide {
        i16::from_le_bytes([bytes[2 * m], bytes[2 * m + 1]])
    } else {
        (base + bytes[m] as u16) as i16
    }
}

/// Algorithm 1 over the static cells: `steps[k]` becomes the first step at which
/// internal path k meets an occupied cell. Returns true, leaving `steps` as it is,
/// when an occupied cell lies under the footprint now (every path is blocked at 0).
fn static_kernel(layer: &Layer, cells: &[u32], steps: &mut [i16]) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("bmi2")
        {
            // SAFETY: the CPU has the features, checked just above.
            return unsafe { avx512::static_kernel(layer, cells, steps) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: as above.
            return unsafe { static_kernel_avx2(layer, cells, steps) };
        }
    }
    static_kernel_generic(layer, cells, steps)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn static_kernel_avx2(layer: &Layer, cells: &[u32], steps: &mut [i16]) -> bool {
    static_kernel_generic(layer, cells, steps)
}

#[inline(always)]
fn static_kernel_generic(layer: &Layer, cells: &[u32], steps: &mut [i16]) -> bool {
    for &c in cells {
        if layer.is_zero(c) {
            return true;
        }
        let base = layer.runs(c, |_, _, _, _| {});
        layer.runs(c, |first, n, wide, bytes| {
            let dst = &mut steps[first..first + n];
            if wide {
                for (d, b) in dst.iter_mut().zip(bytes.chunks_exact(2)) {
                    *d = (*d).min(i16::from_le_bytes([b[0], b[1]]));
                }
            } else {
                for (d, &b) in dst.iter_mut().zip(bytes) {
                    *d = (*d).min((base + b as u16) as i16);
                }
            }
        });
    }
    false
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{Layer, WIDE};
    use std::arch::x86_64::*;

    /// The static kernel with one masked 32-lane operation per run.
    ///
    /// # Safety
    /// The CPU must support AVX-512BW, AVX-512VL and BMI2. The layer must be sound
    /// (built, or loaded and validated): every run lies inside its record and names
    /// paths below `steps.len()`.
    #[target_feature(enable = "avx512bw,avx512vl,avx512f,bmi2")]
    pub(super) unsafe fn static_kernel(layer: &Layer, cells: &[u32], steps: &mut [i16]) -> bool {
        let t = steps.as_mut_ptr();
        let data = layer.data.as_ptr();
        // Neighbouring cells update the same paths; visiting cells a quarter of the
        // list apart keeps a run's masked store from stalling the next run's load.
        let q = cells.len().div_ceil(4);
        let interleaved = (0..q).flat_map(|i| [i, i + q, i + 2 * q, i + 3 * q]).filter(|&i| i < cells.len());
        for c in interleaved.map(|i| cells[i]) {
            if layer.is_zero(c) {
                return true;
            }
            let (a, b) = (layer.offsets[c as usize] as usize, layer.offsets[c as usize + 1] as usize);
            if a == b {
                continue;
            }
            debug_assert!(b - a >= 4);
            // SAFETY (whole block): offsets and runs stay inside `data` and the
            // paths inside `steps` (the layer's soundness, checked at build or load);
            // masked loads and stores touch only the run's lanes.
            unsafe {
                let rec = data.add(a);
                let base = _mm512_set1_epi16(u16::from_le_bytes([*rec, *rec.add(1)]) as i16);
                let nruns = u16::from_le_bytes([*rec.add(2), *rec.add(3)]) as usize;
                let hdr = rec.add(4);
                let mut p = hdr.add(3 * nruns);
                for r in 0..nruns {
                    let h = hdr.add(3 * r);
                    let first = u16::from_le_bytes([*h, *h.add(1)]) as usize;
                    let flags = *h.add(2);
                    let n = (flags & !WIDE) as u32;
                    let k: __mmask32 = _bzhi_u32(u32::MAX, n);
                    let dst = t.add(first);
                    let cur = _mm512_maskz_loadu_epi16(k, dst);
                    let val = if flags & WIDE == 0 {
                        let d8 = _mm256_maskz_loadu_epi8(k, p as *const i8);
                        p = p.add(n as usize);
                        _mm512_add_epi16(_mm512_cvtepu8_epi16(d8), base)
                    } else {
                        let v = _mm512_maskz_loadu_epi16(k, p as *const i16);
                        p = p.add(2 * n as usize);
                        v
                    };
                    _mm512_mask_storeu_epi16(dst, k, _mm512_min_epi16(cur, val));
                }
            }
        }
        false
    }
}
