//! The robot-centred local grid built from scan points, each tick.

use crate::geometry::Pose2;

use super::{GridSpec, Occupancy};

/// Points [m] in the robot frame of a moment, with the robot's pose then (in the
/// frame the current pose is given in: odometry or world).
#[derive(Debug, Clone, Copy)]
pub struct Cloud<'a> {
    /// The robot's pose when the points were seen [m, m, rad].
    pub pose: Pose2,
    /// x of each point [m].
    pub xs: &'a [f32],
    /// y of each point [m].
    pub ys: &'a [f32],
}

/// Builds the collision engine's local grid from the latest scans, each tick.
///
/// The scans' points are kept in the odometry frame and brought into the current
/// robot frame with the current odometry pose, so the grid follows the chair between
/// scans. Cells are marked in a bitmap, and its words in a byte array, and
/// collected in index order: sorted and unique without a sort, visiting only the
/// words that were marked. Both passes avoid data-dependent branches, which
/// mispredict on scattered points.
#[derive(Debug, Clone)]
pub struct LocalGridBuilder {
    spec: GridSpec,
    bits: Vec<u64>,
    /// One byte per word of `bits`, 1 where the word was marked (padded to whole
    /// groups of [`MARK_GROUP`]).
    marked: Vec<u8>,
    idx: Vec<u32>,
    out: Vec<u32>,
}

impl LocalGridBuilder {
    /// A builder for grids of `spec`.
    pub fn new(spec: GridSpec) -> Self {
        // One spare word past the grid's, for the points outside it.
        let words = spec.cells().div_ceil(64) + 1;
        Self {
            spec,
            bits: vec![0; words],
            marked: vec![0; words.div_ceil(MARK_GROUP) * MARK_GROUP],
            idx: Vec::new(),
            out: Vec::new(),
        }
    }

    /// The grid's spec.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// Writes into `occ` the cells of every point of `clouds`, brought into the robot
    /// frame of pose `now` [m, m, rad] (the same frame as the clouds' poses); points
    /// outside the grid are dropped.
    pub fn build<'a>(
        &mut self,
        now: Pose2,
        clouds: impl IntoIterator<Item = Cloud<'a>>,
        occ: &mut Occupancy,
    ) {
        assert_eq!(
            occ.spec(),
            &self.spec,
            "the occupancy is of this builder's grid"
        );
        let inv = 1.0 / self.spec.resolution;
        let (i0, j0) = (self.spec.i_min as f64, self.spec.j_min as f64);
        // Pass 1: the cell of every point, u32::MAX outside the grid.
        self.idx.clear();
        for cloud in clouds {
            let n = cloud.xs.len().min(cloud.ys.len());
            // Cloud frame → robot frame now → grid cell units, as one affine map.
            let [ox, oy] = now.inverse_transform([cloud.pose.x, cloud.pose.y]);
            let (s, c) = (cloud.pose.theta - now.theta).sin_cos();
            let m = [
                (c * inv) as f32,
                (-s * inv) as f32,
                (ox * inv - i0) as f32,
                (s * inv) as f32,
                (c * inv) as f32,
                (oy * inv - j0) as f32,
            ];
            let base = self.idx.len();
            self.idx.resize(base + n, 0);
            cells_of(
                &cloud.xs[..n],
                &cloud.ys[..n],
                &mut self.idx[base..],
                m,
                [self.spec.nx, self.spec.ny],
            );
        }
        // Pass 2: mark each cell, and its word (see `mark`).
        mark(&self.idx, &mut self.bits, &mut self.marked);
        // Pass 3: collect the marked words in order, clearing as we go.
        let words = self.spec.cells().div_ceil(64);
        self.out.clear();
        self.out.resize(self.idx.len() + COLLECT_SLACK, 0);
        let n = collect(&mut self.bits, &mut self.marked, words, &mut self.out);
        let cells = occ.cells_mut();
        cells.clear();
        cells.extend_from_slice(&self.out[..n]);
    }
}

/// Sets the bit of each cell of `idx` in `bits` and the byte of its word in `marked`,
/// without a branch on the data (a branch per point mispredicts on scattered
/// points). Points outside the grid mark the spare word past the grid's, which is
/// never collected. The marks are made in four interleaved streams from four parts
/// of the points: neighbouring points of a scan mostly share a word, and each
/// read-modify-write of it waits on the previous one's store; interleaved, four such
/// chains overlap (a grid of 2,045 elevator points: 5.7 → 4.4 µs). The word marks
/// are plain byte stores: a summary bitmap set by read-modify-write made nearly
/// every point wait on the previous point's store to the same summary word.
fn mark(idx: &[u32], bits: &mut [u64], marked: &mut [u8]) {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::kernel::active() != crate::kernel::Kernel::Portable
            && std::arch::is_x86_feature_detected!("bmi2")
        {
            // SAFETY: the CPU has the feature, checked just above.
            return unsafe { mark_bmi(idx, bits, marked) };
        }
    }
    mark_generic(idx, bits, marked)
}

#[inline(always)]
fn mark_generic(idx: &[u32], bits: &mut [u64], marked: &mut [u8]) {
    let mut one = |k: u32| {
        let w = (k >> 6) as usize;
        bits[w] |= 1 << (k & 63);
        marked[w] = 1;
    };
    let q = idx.len() / 4;
    let (a, rest) = idx.split_at(q);
    let (b, rest) = rest.split_at(q);
    let (c, d) = rest.split_at(q);
    for (((&ka, &kb), &kc), &kd) in a.iter().zip(b).zip(c).zip(d) {
        one(ka);
        one(kb);
        one(kc);
        one(kd);
    }
    for &k in &d[q..] {
        one(k);
    }
}

/// [`mark`] compiled for BMI2 (a shift by a register is one instruction there).
///
/// # Safety
/// The CPU must support BMI2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "bmi2")]
unsafe fn mark_bmi(idx: &[u32], bits: &mut [u64], marked: &mut [u8]) {
    mark_generic(idx, bits, marked)
}

/// Entries of room the collection may write past the cells it returns (the second
/// of a word's two unconditional writes).
const COLLECT_SLACK: usize = 2;

/// Writes the cells set in the marked words of `bits` (`marked`: a byte per word,
/// padded to whole groups of [`MARK_GROUP`]) in index order into `out`, and clears
/// both; words from `words` on are dropped. Returns how many cells it wrote. `out`
/// must hold the cells plus [`COLLECT_SLACK`] (it panics otherwise).
fn collect(bits: &mut [u64], marked: &mut [u8], words: usize, out: &mut [u32]) -> usize {
    assert!(
        marked.len().is_multiple_of(MARK_GROUP) && bits.len() <= marked.len(),
        "a mark per word, in whole groups"
    );
    #[cfg(target_arch = "x86_64")]
    {
        if crate::kernel::active() != crate::kernel::Kernel::Portable
            && std::arch::is_x86_feature_detected!("popcnt")
            && std::arch::is_x86_feature_detected!("bmi1")
            && std::arch::is_x86_feature_detected!("bmi2")
        {
            // SAFETY: the CPU has the features, checked just above.
            return unsafe { collect_bmi(bits, marked, words, out) };
        }
    }
    collect_generic(bits, marked, words, out)
}

/// [`collect`], 64 marks at a time: the marks (bytes 0 or 1) are packed into one
/// bit per word, branch-free, and only the words set there are visited, so that the
/// loop over them ends (and mispredicts) once per 64 words instead of once per 8.
/// The first two cells of a word are written without a branch (most words hold one
/// or two), only further ones loop.
#[inline(always)]
fn collect_generic(bits: &mut [u64], marked: &mut [u8], words: usize, out: &mut [u32]) -> usize {
    let mut n = 0;
    for (g, group) in marked.chunks_exact_mut(MARK_GROUP).enumerate() {
        let mut m = 0u64;
        for (j, chunk) in group.chunks_exact(8).enumerate() {
            let x = u64::from_le_bytes(chunk.try_into().expect("8 marks"));
            // Bytes of 0 or 1 → their 8 bits: byte i lands on bit 56 + i.
            m |= (x.wrapping_mul(0x0102_0408_1020_4080) >> 56) << (8 * j);
        }
        if m == 0 {
            continue;
        }
        group.fill(0);
        while m != 0 {
            let w = g * MARK_GROUP + m.trailing_zeros() as usize;
            m &= m - 1;
            let b = std::mem::take(&mut bits[w]);
            if w >= words {
                continue;
            }
            let base = (w as u32) << 6;
            let b2 = b & b.wrapping_sub(1);
            out[n] = base | b.trailing_zeros();
            out[n + 1] = base | b2.trailing_zeros();
            n += (b.count_ones() as usize).min(2);
            let mut rest = b2 & b2.wrapping_sub(1);
            while rest != 0 {
                out[n] = base | rest.trailing_zeros();
                n += 1;
                rest &= rest - 1;
            }
        }
    }
    n
}

/// Marks [`collect`] packs into one 64-bit word; `marked` is padded to whole groups.
const MARK_GROUP: usize = 64;

/// [`collect`] compiled for the POPCNT and BMI instructions (the baseline x86-64
/// target has neither: a population count is a dozen instructions there).
///
/// # Safety
/// The CPU must support POPCNT, BMI1 and BMI2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "popcnt,bmi1,bmi2")]
unsafe fn collect_bmi(bits: &mut [u64], marked: &mut [u8], words: usize, out: &mut [u32]) -> usize {
    collect_generic(bits, marked, words, out)
}

/// Where points outside a grid of `n` = [nx, ny] cells are marked: the first bit of
/// the spare word after the grid's words.
#[inline(always)]
fn outside_index(n: [u32; 2]) -> u32 {
    (n[0] * n[1]).div_ceil(64) * 64
}

/// The grid cell of each point (x, y) under the affine map `m` (to cell units),
/// [`outside_index`] outside the grid of `n` = [nx, ny] cells.
fn cells_of(xs: &[f32], ys: &[f32], out: &mut [u32], m: [f32; 6], n: [u32; 2]) {
    cells_of_on(crate::kernel::active(), xs, ys, out, m, n)
}

/// [`cells_of`] on the kernel path `kernel` (the portable one when the CPU lacks it).
fn cells_of_on(
    kernel: crate::kernel::Kernel,
    xs: &[f32],
    ys: &[f32],
    out: &mut [u32],
    m: [f32; 6],
    n: [u32; 2],
) {
    match kernel {
        #[cfg(target_arch = "x86_64")]
        crate::kernel::Kernel::Avx512 if kernel.is_available() => {
            // SAFETY: the CPU has the features, checked just above.
            unsafe { cells_of_avx512(xs, ys, out, m, n) }
        }
        #[cfg(target_arch = "x86_64")]
        crate::kernel::Kernel::Avx2 if kernel.is_available() => {
            // SAFETY: as above.
            unsafe { cells_of_avx2(xs, ys, out, m, n) }
        }
        _ => cells_of_generic(xs, ys, out, m, n),
    }
}

/// [`cells_of`] compiled for AVX-512: the same code, vectorised 16 points at a time.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn cells_of_avx512(xs: &[f32], ys: &[f32], out: &mut [u32], m: [f32; 6], n: [u32; 2]) {
    cells_of_generic(xs, ys, out, m, n)
}

/// [`cells_of`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn cells_of_avx2(xs: &[f32], ys: &[f32], out: &mut [u32], m: [f32; 6], n: [u32; 2]) {
    cells_of_generic(xs, ys, out, m, n)
}

#[inline(always)]
fn cells_of_generic(xs: &[f32], ys: &[f32], out: &mut [u32], m: [f32; 6], n: [u32; 2]) {
    let (nx, ny) = (n[0] as f32, n[1] as f32);
    for ((&x, &y), o) in xs.iter().zip(ys).zip(out.iter_mut()) {
        let u = m[0] * x + m[1] * y + m[2];
        let v = m[3] * x + m[4] * y + m[5];
        let inside = u >= 0.0 && v >= 0.0 && u < nx && v < ny;
        // `max` and `min` never return NaN: the values are in [0, n − 1], where
        // the unchecked conversion is exact (a plain truncation, i.e. floor).
        let uc = u.max(0.0).min(nx - 1.0);
        let vc = v.max(0.0).min(ny - 1.0);
        // SAFETY: uc and vc are finite and within [0, 2^28) (see above).
        let k = unsafe { vc.to_int_unchecked::<u32>() * n[0] + uc.to_int_unchecked::<u32>() };
        // Outside: the first index of the spare word (see `LocalGridBuilder::build`).
        *o = if inside { k } else { outside_index(n) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_vectorised_cells_match_the_grid_convention() {
        let spec = GridSpec::paper();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (xs, ys): (Vec<f32>, Vec<f32>) = (0..5000)
            .map(|_| {
                (
                    rng.random_range(-6.0f32..6.0),
                    rng.random_range(-4.5f32..4.5),
                )
            })
            .unzip();
        let inv = 1.0 / spec.resolution;
        let m = [
            inv as f32,
            0.0,
            -spec.i_min as f32,
            0.0,
            inv as f32,
            -spec.j_min as f32,
        ];
        let (mut fast, mut plain) = (vec![0; xs.len()], vec![0; xs.len()]);
        cells_of_generic(&xs, &ys, &mut plain, m, [spec.nx, spec.ny]);
        // Every kernel path bins alike, bit for bit.
        for k in crate::kernel::available() {
            cells_of_on(k, &xs, &ys, &mut fast, m, [spec.nx, spec.ny]);
            assert_eq!(fast, plain, "{k}");
        }
        let mut checked = 0;
        let outside = outside_index([spec.nx, spec.ny]);
        for ((&x, &y), &k) in xs.iter().zip(&ys).zip(&fast) {
            let (u, v) = (x as f64 * inv, y as f64 * inv);
            if (u - u.round()).abs() < 1e-3 || (v - v.round()).abs() < 1e-3 {
                continue; // on a cell boundary: f32 may round either way
            }
            assert_eq!(spec.cell_of([x as f64, y as f64]).unwrap_or(outside), k);
            checked += 1;
        }
        assert!(checked > 4900 && fast.contains(&outside));
    }

    #[test]
    fn the_local_grid_holds_exactly_the_cells_of_the_points() {
        let spec = GridSpec::paper();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut b = LocalGridBuilder::new(spec);
        let mut occ = Occupancy::empty(&spec);
        for round in 0..20 {
            let clouds: Vec<(Pose2, Vec<f32>, Vec<f32>)> = (0..3)
                .map(|_| {
                    let pose = Pose2::new(
                        rng.random_range(-0.5..0.5),
                        rng.random_range(-0.5..0.5),
                        rng.random_range(-3.0..3.0),
                    );
                    // Dense clusters (many points per cell and word) and spread ones.
                    let n = rng.random_range(0..3000);
                    let spread = if round % 2 == 0 { 0.3 } else { 6.0 };
                    let xs = (0..n).map(|_| rng.random_range(-spread..spread)).collect();
                    let ys = (0..n).map(|_| rng.random_range(-spread..spread)).collect();
                    (pose, xs, ys)
                })
                .collect();
            let now = Pose2::new(0.1, -0.2, 0.3);
            b.build(
                now,
                clouds.iter().map(|(p, xs, ys)| Cloud { pose: *p, xs, ys }),
                &mut occ,
            );
            let mut want = std::collections::BTreeSet::new();
            for (p, xs, ys) in &clouds {
                for (&x, &y) in xs.iter().zip(ys) {
                    let q = now.inverse_transform(p.transform([x as f64, y as f64]));
                    let (u, v) = (q[0] / spec.resolution, q[1] / spec.resolution);
                    if (u - u.round()).abs() < 1e-3 || (v - v.round()).abs() < 1e-3 {
                        continue; // f32 may round a boundary point either way
                    }
                    if let Some(c) = spec.cell_of(q) {
                        want.insert(c);
                    }
                }
            }
            let got: std::collections::BTreeSet<u32> = occ.cells().iter().copied().collect();
            assert!(
                occ.cells().windows(2).all(|w| w[0] < w[1]),
                "sorted, unique"
            );
            assert!(want.is_subset(&got), "round {round}");
            assert!(
                got.len() <= want.len() + 20,
                "round {round}: only boundary points add"
            );
        }
    }
}
