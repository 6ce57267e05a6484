//! The chair's sensors: 2-D laser scanners cast against the world and the people,
//! odometry with noise, and the robot-centred local grid built from the scans.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::geometry::Pose2;
use crate::grid::{GridSpec, Occupancy};

use super::people::Person;
use super::world::World;

/// A 2-D laser scanner.
///
/// Defaults: a Hokuyo URG-04LX as its maker publishes it (240° field of view,
/// 0.352° steps = 682 beams, 10 Hz, 0.02–5.6 m, ±1 cm up to 1 m and ±1 % beyond).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScannerParams {
    /// Name, for logs.
    pub name: String,
    /// Pose of the scanner in the robot frame [m, m, rad].
    pub mount: Pose2,
    /// Field of view, centred on the scanner's x axis [rad].
    pub fov: f64,
    /// Number of beams, evenly spread over the field of view.
    pub beams: usize,
    /// Shortest range [m]; closer returns are dropped.
    pub range_min: f64,
    /// Longest range [m]; no return beyond.
    pub range_max: f64,
    /// Scans per second [Hz].
    pub rate: f64,
    /// Time of the first scan [s].
    pub phase: f64,
    /// Range noise, standard deviation at 0 m [m].
    pub sigma: f64,
    /// Range noise growing with range: extra standard deviation per metre [1].
    pub sigma_per_m: f64,
    /// Probability that a beam returns nothing [1].
    pub dropout: f64,
    /// The scanner stops delivering after this time [s] (a fault, for tests).
    pub fails_at: Option<f64>,
}

impl Default for ScannerParams {
    fn default() -> Self {
        Self {
            name: "laser".into(),
            mount: Pose2::default(),
            fov: 240f64.to_radians(),
            beams: 682,
            range_min: 0.02,
            range_max: 5.6,
            rate: 10.0,
            phase: 0.0,
            sigma: 0.01,
            sigma_per_m: 0.0,
            dropout: 0.001,
            fails_at: None,
        }
    }
}

impl ScannerParams {
    /// The RADHAR demonstrator's layout: three scanners, at the two front corners
    /// looking diagonally out and at the back looking backward, each a URG-04LX,
    /// staggered in time. Mounts fit [`crate::geometry::Footprint::wheelchair`].
    pub fn radhar_three() -> Vec<Self> {
        let deg = f64::to_radians;
        [
            ("front_left", Pose2::new(0.26, 0.29, deg(45.0)), 0.0),
            ("front_right", Pose2::new(0.26, -0.29, deg(-45.0)), 0.033),
            ("rear", Pose2::new(-0.73, 0.0, deg(180.0)), 0.066),
        ]
        .into_iter()
        .map(|(name, mount, phase)| Self {
            name: name.into(),
            mount,
            phase,
            ..Self::default()
        })
        .collect()
    }

    /// Heading of beam `k` in the scanner frame [rad].
    pub fn angle(&self, k: usize) -> f64 {
        -self.fov / 2.0 + self.increment() * k as f64
    }

    /// Angle between beams [rad].
    pub fn increment(&self) -> f64 {
        if self.beams > 1 {
            self.fov / (self.beams - 1) as f64
        } else {
            0.0
        }
    }
}

/// One scan: ranges [m] (`f32::INFINITY` = no return) at a time [s].
#[derive(Debug, Clone, Default)]
pub struct Scan {
    /// Time of the scan [s].
    pub t: f64,
    /// Range per beam [m], infinite where no return.
    pub ranges: Vec<f32>,
    /// Odometry pose of the robot when the scan was taken [m, m, rad].
    pub odom: Pose2,
    /// Returns as points in the robot frame at the time of the scan [m], x and y
    /// apart (for the local grid: [`Scan::cloud`]).
    pub xs: Vec<f32>,
    /// See `xs`.
    pub ys: Vec<f32>,
}

impl Scan {
    /// The returns as a [`Cloud`] seen from the scan's odometry pose.
    pub fn cloud(&self) -> Cloud<'_> {
        Cloud {
            pose: self.odom,
            xs: &self.xs,
            ys: &self.ys,
        }
    }
}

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

/// A scanner and its latest scan.
#[derive(Debug, Clone)]
pub struct Scanner {
    /// Its parameters.
    pub params: ScannerParams,
    /// The latest scan (empty before the first).
    pub scan: Scan,
    /// Whether a scan has been taken.
    pub has_scan: bool,
    next: f64,
    cos_sin: Vec<(f64, f64)>,
    /// Scratch: beam directions in the world, their ranges to the world and to the
    /// nearest person [m].
    dirs: Vec<[f64; 2]>,
    hits: Vec<f64>,
    people_hits: Vec<f64>,
}

impl Scanner {
    /// A scanner that takes its first scan at `params.phase`.
    pub fn new(params: ScannerParams) -> Self {
        let cos_sin = (0..params.beams)
            .map(|k| {
                let (s, c) = params.angle(k).sin_cos();
                (c, s)
            })
            .collect();
        Self {
            next: params.phase,
            scan: Scan::default(),
            has_scan: false,
            cos_sin,
            dirs: Vec::new(),
            hits: Vec::new(),
            people_hits: Vec::new(),
            params,
        }
    }

    /// Takes a scan if one is due at time `t` [s]; returns whether it did.
    ///
    /// `pose` is the true robot pose [m, m, rad] (rays are cast from it), `odom` the
    /// odometry estimate (the scan remembers it, for bringing its points along).
    pub fn update(
        &mut self,
        t: f64,
        pose: Pose2,
        odom: Pose2,
        world: &World,
        people: &[Person],
        rng: &mut ChaCha8Rng,
    ) -> bool {
        if t + 1e-9 < self.next {
            return false;
        }
        self.next += 1.0 / self.params.rate;
        if self.params.fails_at.is_some_and(|f| t >= f) {
            return false;
        }
        let p = &self.params;
        let origin = pose.compose(&p.mount);
        let s = &mut self.scan;
        s.t = t;
        s.odom = odom;
        s.ranges.clear();
        s.xs.clear();
        s.ys.clear();
        let (so, co) = origin.theta.sin_cos();
        let m = p.mount;
        let (sm, cm) = m.theta.sin_cos();
        // Every beam's heading in the world, then all rays cast together.
        self.dirs.clear();
        self.dirs.extend(
            self.cos_sin
                .iter()
                .map(|&(c, sn)| [co * c - so * sn, so * c + co * sn]),
        );
        self.hits.resize(self.dirs.len(), 0.0);
        world.raycast_many(
            [origin.x, origin.y],
            &self.dirs,
            p.range_max,
            &mut self.hits,
        );
        // The people, each on the beams that can meet it only.
        let o = [origin.x, origin.y];
        self.people_hits.clear();
        self.people_hits.resize(self.dirs.len(), f64::INFINITY);
        for person in people {
            let (dx, dy) = (person.pos[0] - o[0], person.pos[1] - o[1]);
            let d = dx.hypot(dy);
            if d - person.radius > p.range_max + 1e-6 {
                continue; // beyond the range, and rounding: no return either way
            }
            let bearing = super::chair::wrap(dy.atan2(dx) - origin.theta);
            for beams in beams_toward(p, bearing, d, person.radius) {
                for (h, dir) in self.people_hits[beams.clone()]
                    .iter_mut()
                    .zip(&self.dirs[beams])
                {
                    *h = h.min(person.raycast(o, *dir));
                }
            }
        }
        for ((&(c, sn), &hit), &person) in
            self.cos_sin.iter().zip(&self.hits).zip(&self.people_hits)
        {
            let range = hit.min(person);
            let mut out = f32::INFINITY;
            if range.is_finite() && range <= p.range_max {
                let dropped = p.dropout > 0.0 && rng.random::<f64>() < p.dropout;
                let sigma = p.sigma + p.sigma_per_m * range;
                let noise: f64 = StandardNormal.sample(rng);
                let r = range + sigma * noise;
                if !dropped && r >= p.range_min && r <= p.range_max {
                    out = r as f32;
                    // The return in the robot frame.
                    let (lx, ly) = (r * c, r * sn);
                    s.xs.push((m.x + cm * lx - sm * ly) as f32);
                    s.ys.push((m.y + sm * lx + cm * ly) as f32);
                }
            }
            s.ranges.push(out);
        }
        self.has_scan = true;
        true
    }
}

/// The beams of a scanner of `p` that can meet a disc of radius `r` [m] whose centre
/// is `d` [m] away at bearing `bearing` [rad, scanner frame, in (−π, π]]: up to three
/// index ranges (the disc's bearings, and those turned by ±2π). Every other beam
/// misses the disc, so that casting it there is skipped with no change: its ray
/// passes the disc by far more than rounding (a margin of 10⁻³ rad and a beam on
/// each side), or points away from it. From inside or near the disc, every beam.
fn beams_toward(p: &ScannerParams, bearing: f64, d: f64, r: f64) -> [std::ops::Range<usize>; 3] {
    let (n, inc) = (p.beams, p.increment());
    let tau = std::f64::consts::TAU;
    let near = d.is_nan() || d <= 1.01 * r;
    if near || inc.is_nan() || inc <= 0.0 || p.fov > tau {
        return [0..n, 0..0, 0..0];
    }
    // Beyond the disc's half-width seen from here, a ray's distance from the centre
    // exceeds the radius by at least d·cos(asin(r/d))·10⁻³ ≥ 1.4·10⁻⁴·r.
    let half = (r / d).asin() + 1e-3;
    let first = -p.fov / 2.0;
    let beams = |centre: f64| {
        let lo = ((centre - half - first) / inc).floor() - 1.0;
        let hi = ((centre + half - first) / inc).ceil() + 2.0; // exclusive
        let clamp = |x: f64| x.clamp(0.0, n as f64) as usize;
        clamp(lo)..clamp(hi)
    };
    [beams(bearing - tau), beams(bearing), beams(bearing + tau)]
}

/// Odometry noise.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OdometryParams {
    /// Relative standard deviation of the measured speed [1].
    pub sigma_v: f64,
    /// Relative standard deviation of the measured turn rate [1].
    pub sigma_omega: f64,
    /// Absolute turn-rate noise [rad/s].
    pub sigma_omega_abs: f64,
}

impl Default for OdometryParams {
    fn default() -> Self {
        Self {
            sigma_v: 0.02,
            sigma_omega: 0.02,
            sigma_omega_abs: 0.005,
        }
    }
}

/// Dead reckoning from noisy wheel speeds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Odometry {
    /// Estimated pose [m, m, rad], starting at the true start pose.
    pub pose: Pose2,
}

impl Odometry {
    /// Integrates measured (v [m/s], ω [rad/s]) over `dt` [s].
    pub fn advance(
        &mut self,
        p: &OdometryParams,
        v: f64,
        omega: f64,
        dt: f64,
        rng: &mut ChaCha8Rng,
    ) {
        let n: [f64; 3] = [
            StandardNormal.sample(rng),
            StandardNormal.sample(rng),
            StandardNormal.sample(rng),
        ];
        let vm = v * (1.0 + p.sigma_v * n[0]);
        let wm = omega * (1.0 + p.sigma_omega * n[1])
            + p.sigma_omega_abs * n[2] * (v != 0.0 || omega != 0.0) as u8 as f64;
        self.pose = self.pose.compose(&Pose2::after_arc(vm, wm, dt));
    }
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
        if std::arch::is_x86_feature_detected!("bmi2") {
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
        if std::arch::is_x86_feature_detected!("popcnt")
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
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has the feature, checked just above.
            unsafe { cells_of_avx512(xs, ys, out, m, n) };
            return;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: as above.
            unsafe { cells_of_avx2(xs, ys, out, m, n) };
            return;
        }
    }
    cells_of_generic(xs, ys, out, m, n);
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

    #[test]
    fn every_beam_left_out_for_a_person_misses_them() {
        // A scan casts each person only on the beams of `beams_toward`: any other
        // beam, with its direction computed as `Scanner::update` does, must miss.
        // People inside, at the edge, near and far, and behind the scanner across
        // the bearing's wrap at ±π; fields of view up to a full turn.
        use std::f64::consts::{PI, TAU};
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut missed, mut hit) = (0usize, 0usize);
        for case in 0..3000 {
            let params = ScannerParams {
                fov: rng.random_range(0.3..TAU),
                beams: rng.random_range(1..700),
                ..ScannerParams::default()
            };
            let scanner = Scanner::new(params.clone());
            let o = [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
            let heading: f64 = rng.random_range(-4.0..4.0);
            let r = rng.random_range(0.05..0.5);
            let d = match case % 4 {
                0 => rng.random_range(0.0..1.2 * r),
                1 => rng.random_range(1.005 * r..1.05 * r),
                2 => rng.random_range(r..3.0),
                _ => rng.random_range(3.0..8.0),
            };
            let at = heading
                + if case % 5 == 0 {
                    PI - 1e-4 * rng.random::<f64>()
                } else {
                    rng.random_range(-PI..PI)
                };
            let c = [o[0] + d * at.cos(), o[1] + d * at.sin()];
            let person = Person::new(&crate::sim::scenario::PersonSpec {
                name: String::new(),
                waypoints: vec![c, [c[0] + 1.0, c[1]]],
                speed: 1.0,
                radius: r,
                start_time: 0.0,
                looped: false,
                trigger_distance: None,
            });
            let (dx, dy) = (c[0] - o[0], c[1] - o[1]);
            let bearing = super::super::chair::wrap(dy.atan2(dx) - heading);
            let ranges = beams_toward(&params, bearing, dx.hypot(dy), r);
            let (so, co) = heading.sin_cos();
            for (k, &(cb, sb)) in scanner.cos_sin.iter().enumerate() {
                let dir = [co * cb - so * sb, so * cb + co * sb];
                if ranges.iter().any(|b| b.contains(&k)) {
                    hit += person.raycast(o, dir).is_finite() as usize;
                } else {
                    assert_eq!(
                        person.raycast(o, dir),
                        f64::INFINITY,
                        "case {case}, beam {k}"
                    );
                    missed += 1;
                }
            }
        }
        // Most beams are left out, and the beams kept do meet people.
        assert!(
            missed > 300_000 && hit > 10_000,
            "{missed} left out, {hit} hits"
        );
    }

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
        cells_of(&xs, &ys, &mut fast, m, [spec.nx, spec.ny]);
        cells_of_generic(&xs, &ys, &mut plain, m, [spec.nx, spec.ny]);
        assert_eq!(fast, plain);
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

    #[test]
    fn a_scanner_sees_a_wall_and_the_grid_holds_it() {
        let wall = vec![[1.98, -3.0], [2.1, -3.0], [2.1, 3.0], [1.98, 3.0]];
        let world = World::from_convex([-3.0, -3.0, 3.0, 3.0], 0.02, &[wall]).unwrap();
        let mut sc = Scanner::new(ScannerParams {
            dropout: 0.0,
            sigma: 0.0,
            fov: 1.5,
            ..Default::default()
        });
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let pose = Pose2::new(0.0, 0.0, 0.0);
        assert!(sc.update(0.0, pose, pose, &world, &[], &mut rng));
        assert!(!sc.update(0.05, pose, pose, &world, &[], &mut rng), "10 Hz");
        let mid = sc.params.beams / 2;
        assert!((sc.scan.ranges[mid] - 1.98).abs() < 0.021);
        let spec = GridSpec::paper();
        let mut b = LocalGridBuilder::new(spec);
        let mut occ = Occupancy::empty(&spec);
        b.build(pose, [sc.scan.cloud()], &mut occ);
        assert!(!occ.cells().is_empty());
        for &cell in occ.cells() {
            let bx = spec.cell_box(cell);
            assert!(bx[0] >= 1.94 && bx[0] <= 2.0, "{bx:?}");
        }
        // Seen after driving 0.5 m forward, the wall is 0.5 m closer.
        b.build(Pose2::new(0.5, 0.0, 0.0), [sc.scan.cloud()], &mut occ);
        assert!(occ.cells().iter().all(|&c| spec.cell_box(c)[0] < 1.5));
    }
}
