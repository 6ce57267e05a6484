//! The chair's sensors: 2-D laser scanners cast against the world and the people,
//! and odometry with noise (the local grid built from the scans is `grid::LocalGridBuilder`).

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::geometry::Pose2;
pub use crate::grid::{Cloud, LocalGridBuilder};
use crate::params::{check, non_negative, up_to, within, Checked};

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
    /// Checks every field: field of view in (0, 2π] rad, 1 to 100,000 beams, ranges
    /// 0 ≤ range_min < range_max ≤ 1000 m, rate in (0, 1000] Hz, phase ≥ 0 s, noise
    /// in [0, 1] m and [0, 1] per m, dropout a probability, `fails_at` not NaN, and
    /// the mount finite within 10 m of the drive axle.
    pub fn validate(&self) -> Checked {
        up_to("fov", self.fov, std::f64::consts::TAU, "rad")?;
        check(
            (1..=100_000).contains(&self.beams),
            "beams",
            self.beams,
            "must be from 1 to 100000",
        )?;
        within("range_max", self.range_max, 0.0, 1000.0, "m")?;
        within("range_min", self.range_min, 0.0, 1000.0, "m")?;
        check(
            self.range_max > self.range_min,
            "range_max",
            self.range_max,
            &format!("must be above range_min ({} m)", self.range_min),
        )?;
        up_to("rate", self.rate, 1000.0, "Hz")?;
        non_negative("phase", self.phase)?;
        within("sigma", self.sigma, 0.0, 1.0, "m")?;
        within("sigma_per_m", self.sigma_per_m, 0.0, 1.0, "")?;
        within("dropout", self.dropout, 0.0, 1.0, "")?;
        if let Some(f) = self.fails_at {
            check(!f.is_nan(), "fails_at", f, "must be a time [s], not NaN")?;
        }
        let m = self.mount;
        for (what, v) in [("mount.x", m.x), ("mount.y", m.y)] {
            within(what, v, -10.0, 10.0, "m")?;
        }
        check(
            m.theta.is_finite(),
            "mount.theta",
            m.theta,
            "must be finite [rad]",
        )
    }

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

impl OdometryParams {
    /// Checks every field: relative noises in [0, 1], the absolute turn-rate noise
    /// in [0, 1] rad/s.
    pub fn validate(&self) -> Checked {
        within("sigma_v", self.sigma_v, 0.0, 1.0, "")?;
        within("sigma_omega", self.sigma_omega, 0.0, 1.0, "")?;
        within("sigma_omega_abs", self.sigma_omega_abs, 0.0, 1.0, "rad/s")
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{GridSpec, Occupancy};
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
