//! The local map with memory: obstacle points seen in the last seconds, carried along
//! by odometry, so that the blind sides and the rear of the chair stay covered after
//! the scanners have turned away from them.
//!
//! Each scanner's latest scan is the grid's own; when a newer scan of that scanner
//! arrives, the older one's points pass into the memory, kept in the odometry frame
//! (so they move with the chair exactly as odometry says, drift included). A
//! remembered point is forgotten when a newer beam of any scanner reaches it or
//! passes through it (the place is seen again: the current scan has it, or it is
//! free), when the chair has driven `distance` since it was seen (odometry drifts
//! with the driving, not with the time), when it is older than `seconds` (things do
//! move: a door, a chair), or when the memory is full (oldest first); but a point
//! within `guard` of the chair outlives `seconds` and `distance` (a chair that
//! shuffles at a door for minutes keeps the post on its blind side). A chair held
//! still keeps its blind sides covered however long it waits. Points within a tracked person's disc are never remembered: walking people
//! are the prediction's timed cells, and would otherwise leave trails. The collision
//! engine's guarantee holds for what the grid holds: the current scans and these
//! points.

use crate::geometry::Pose2;
use crate::grid::Cloud;

use super::{ScanView, TrackedPerson};

/// Parameters of the memory.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Memory {
    /// How long a point is remembered unseen [s] (0: no memory, the current scans
    /// only).
    pub seconds: f64,
    /// How far the chair may drive before a point it no longer sees is forgotten:
    /// the odometry's path length, each radian turned counting as 0.5 m [m].
    pub distance: f64,
    /// Most points remembered [1]; the oldest go first.
    pub max_points: usize,
    /// A beam that ends within this of a remembered point, or beyond it, clears it
    /// (plus the beam spacing at its range) [m].
    pub tolerance: f64,
    /// Room round a tracked person within which nothing is remembered [m].
    pub people_margin: f64,
    /// Points within this of the chair (its odometry origin) are not forgotten by
    /// `seconds` or `distance`, only by a beam or a full memory [m]: they are where
    /// the footprint can reach within a moment, often on its blind sides, and a
    /// chair that shuffles at a door for minutes must not forget the post beside it
    /// (0: no such guard).
    pub guard: f64,
}

impl Default for Memory {
    /// 30 s, 3 m of driving (a few per cent of odometry drift: centimetres), at most
    /// 20,000 points, 5 cm, 0.2 m round people, and a guard of 1.1 m (the default
    /// footprint's reach of 0.81 m and 0.3 m).
    fn default() -> Self {
        Self {
            seconds: 30.0,
            distance: 3.0,
            max_points: 20_000,
            tolerance: 0.05,
            people_margin: 0.2,
            guard: 1.1,
        }
    }
}

impl Memory {
    /// Checks the parameters: at most 600 s and 2^22 points remembered, a finite
    /// distance [m], a tolerance in [0, 1] m and a margin round people in [0, 2] m.
    pub fn validate(&self) -> crate::params::Checked {
        use crate::params::{check, non_negative, within};
        within("seconds", self.seconds, 0.0, 600.0, "s")?;
        non_negative("distance", self.distance)?;
        check(
            self.max_points <= 1 << 22,
            "max_points",
            self.max_points,
            "must be at most 4194304",
        )?;
        within("tolerance", self.tolerance, 0.0, 1.0, "m")?;
        within("people_margin", self.people_margin, 0.0, 2.0, "m")?;
        within("guard", self.guard, 0.0, 10.0, "m")
    }
}

/// One scanner's latest scan, as the memory holds it.
#[derive(Debug, Clone, Default)]
struct Slot {
    /// Time of the scan [s] (NaN: none yet).
    t: f64,
    /// The odometry's path length when it arrived [m].
    d: f64,
    xs: Vec<f32>,
    ys: Vec<f32>,
}

/// The remembered points and each scanner's latest scan, in the odometry frame.
#[derive(Debug, Clone, Default)]
pub struct ScanMemory {
    params: Memory,
    slots: Vec<Slot>,
    xs: Vec<f32>,
    ys: Vec<f32>,
    /// When each remembered point was seen [s].
    ts: Vec<f64>,
    /// The odometry's path length when each was seen [m] (see [`Memory::distance`]).
    ds: Vec<f64>,
    /// The odometry's path length so far [m], and the pose it was last taken at.
    travelled: f64,
    last_odom: Option<Pose2>,
    /// Scratch: the tracked people's discs in the odometry frame [m, m; m].
    discs: Vec<([f64; 2], f64)>,
}

impl ScanMemory {
    /// An empty memory.
    pub fn new(params: Memory) -> Self {
        Self {
            params,
            ..Self::default()
        }
    }

    /// Whether it remembers anything at all (`seconds` > 0).
    pub fn is_on(&self) -> bool {
        self.params.seconds > 0.0
    }

    /// Points remembered now.
    pub fn len(&self) -> usize {
        self.xs.len()
    }

    /// Whether nothing is remembered.
    pub fn is_empty(&self) -> bool {
        self.xs.is_empty()
    }

    /// Forgets everything.
    pub fn clear(&mut self) {
        self.slots.clear();
        self.xs.clear();
        self.ys.clear();
        self.ts.clear();
        self.ds.clear();
        self.travelled = 0.0;
        self.last_odom = None;
    }

    /// The remembered points, in the odometry frame, for the local grid.
    pub fn cloud(&self) -> Cloud<'_> {
        Cloud {
            pose: Pose2::new(0.0, 0.0, 0.0),
            xs: &self.xs,
            ys: &self.ys,
        }
    }

    /// Each scanner's latest scan as the memory took it in (its points, in the
    /// odometry frame; people's discs left out), beside [`ScanMemory::cloud`]: with it,
    /// every point the grid holds. Empty while the memory is off.
    pub fn latest(&self) -> impl Iterator<Item = Cloud<'_>> + '_ {
        self.slots.iter().map(|s| Cloud {
            pose: Pose2::new(0.0, 0.0, 0.0),
            xs: &s.xs,
            ys: &s.ys,
        })
    }

    /// Takes in the scans at time `t` [s], the odometry pose now `odom`, and the
    /// tracked people (robot frame now): a scanner's older scan passes into memory
    /// when a newer one arrives, newer beams clear what they reach, and old points
    /// expire.
    pub fn update(
        &mut self,
        t: f64,
        odom: Pose2,
        scans: &[Option<ScanView<'_>>],
        people: &[TrackedPerson],
    ) {
        if !self.is_on() {
            return;
        }
        if let Some(last) = self.last_odom {
            let dth = odom.theta - last.theta;
            let turned = dth.sin().atan2(dth.cos()).abs();
            self.travelled += (odom.x - last.x).hypot(odom.y - last.y) + 0.5 * turned;
        }
        self.last_odom = Some(odom);
        if self.slots.len() != scans.len() {
            self.slots = vec![
                Slot {
                    t: f64::NAN,
                    ..Slot::default()
                };
                scans.len()
            ];
        }
        // People in the odometry frame, with the room round each.
        let m = self.params.people_margin;
        let mut discs = std::mem::take(&mut self.discs);
        discs.clear();
        discs.extend(people.iter().map(|p| (odom.transform(p.pos), p.radius + m)));
        for (k, view) in scans.iter().enumerate() {
            let Some(view) = view else { continue };
            if view.t == self.slots[k].t {
                continue;
            }
            // The older scan of this scanner becomes memory.
            let slot = &mut self.slots[k];
            if slot.t.is_finite() {
                self.xs.extend_from_slice(&slot.xs);
                self.ys.extend_from_slice(&slot.ys);
                self.ts.extend(std::iter::repeat_n(slot.t, slot.xs.len()));
                self.ds.extend(std::iter::repeat_n(slot.d, slot.xs.len()));
            }
            // The new scan keeps its own points, in the odometry frame.
            slot.t = view.t;
            slot.d = self.travelled;
            slot.xs.clear();
            slot.ys.clear();
            let c = view.cloud;
            let (s, co) = c.pose.theta.sin_cos();
            for (&x, &y) in c.xs.iter().zip(c.ys) {
                // `c.pose.transform`, with the rotation taken out of the loop.
                let (x, y) = (x as f64, y as f64);
                let q = [c.pose.x + co * x - s * y, c.pose.y + s * x + co * y];
                // The square root of the sum of squares, not `hypot` (a libm call
                // of about 20 ns, paid per point and person every scan): the two
                // differ by an ulp at most, which moves a comparison only for a point
                // within 10⁻¹⁵ m of a rim.
                if discs.iter().any(|(d, r)| {
                    let (ex, ey) = (q[0] - d[0], q[1] - d[1]);
                    (ex * ex + ey * ey).sqrt() < *r
                }) {
                    continue;
                }
                slot.xs.push(q[0] as f32);
                slot.ys.push(q[1] as f32);
            }
            if let Some(b) = &view.beams {
                self.clear_seen(c.pose.compose(&b.mount), b);
            }
        }
        self.discs = discs;
        self.expire(t, odom);
    }

    /// Forgets the remembered points that the beams of a scan taken from `sensor`
    /// (odometry frame) reach or pass through.
    fn clear_seen(&mut self, sensor: Pose2, b: &super::ScanBeams<'_>) {
        let n = b.ranges.len();
        if n == 0 || !(b.increment > 0.0 || n == 1) {
            return;
        }
        let (s, c) = (-sensor.theta).sin_cos();
        let inv = if b.increment > 0.0 {
            1.0 / b.increment
        } else {
            0.0
        };
        let tol = self.params.tolerance;
        let mut keep = 0;
        for i in 0..self.xs.len() {
            let dx = self.xs[i] as f64 - sensor.x;
            let dy = self.ys[i] as f64 - sensor.y;
            let (lx, ly) = (c * dx - s * dy, s * dx + c * dy);
            let r = (lx * lx + ly * ly).sqrt(); // not `hypot`: see `update`
            let k = ((fast_atan2(ly as f32, lx as f32) as f64 - b.angle_min) * inv).round();
            let seen = r <= b.range_max && k >= 0.0 && (k as usize) < n && {
                let hit = b.ranges[k as usize] as f64;
                hit.is_finite() && hit >= r - tol - r * b.increment
            };
            if !seen {
                self.xs[keep] = self.xs[i];
                self.ys[keep] = self.ys[i];
                self.ts[keep] = self.ts[i];
                self.ds[keep] = self.ds[i];
                keep += 1;
            }
        }
        self.xs.truncate(keep);
        self.ys.truncate(keep);
        self.ts.truncate(keep);
        self.ds.truncate(keep);
    }

    /// Drops the points older than `seconds` or seen `distance` of driving ago (but
    /// those within `guard` of the chair at odometry pose `odom`), then the oldest
    /// beyond `max_points`.
    fn expire(&mut self, t: f64, odom: Pose2) {
        // Points come in time order, and so in path-length order: the expired ones
        // are a prefix.
        let p = self.params;
        let by_time = self.ts.partition_point(|&ts| t - ts > p.seconds);
        let by_way = self
            .ds
            .partition_point(|&ds| self.travelled - ds > p.distance);
        let old = by_time.max(by_way);
        // Those within the guard are kept, stamped now (so the order holds): only the
        // expiring prefix is looked at, a few points a cycle.
        let g2 = p.guard * p.guard;
        if g2 > 0.0 {
            for i in 0..old {
                let (dx, dy) = (self.xs[i] as f64 - odom.x, self.ys[i] as f64 - odom.y);
                if dx * dx + dy * dy < g2 {
                    self.xs.push(self.xs[i]);
                    self.ys.push(self.ys[i]);
                    self.ts.push(t);
                    self.ds.push(self.travelled);
                }
            }
        }
        let over = self.xs.len().saturating_sub(old + self.params.max_points);
        let drop = old + over;
        if drop > 0 {
            self.xs.drain(..drop);
            self.ys.drain(..drop);
            self.ts.drain(..drop);
            self.ds.drain(..drop);
        }
    }
}

/// atan2 within 2.1e-4 rad (a polynomial on [0, 1]), a thirtieth of a laser
/// scanner's beam spacing (6e-3 rad), at a fraction of the library call's cost [rad].
fn fast_atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = if ax < ay { (ax, ay) } else { (ay, ax) };
    if hi == 0.0 {
        return 0.0;
    }
    let a = lo / hi;
    let s = a * a;
    let mut r = ((-0.046_496_474_f32 * s + 0.159_314_22) * s - 0.327_622_76) * s * a + a;
    if ay > ax {
        r = std::f32::consts::FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = std::f32::consts::PI - r;
    }
    if y < 0.0 {
        -r
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::super::ScanBeams;
    use super::*;

    #[test]
    fn fast_atan2_is_close_to_the_library() {
        let mut worst = 0f32;
        for i in 0..2000 {
            let a = (i as f32 / 1000.0 - 1.0) * std::f32::consts::PI;
            for r in [0.01f32, 1.0, 7.0] {
                let (y, x) = (r * a.sin(), r * a.cos());
                worst = worst.max((fast_atan2(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < 2.1e-4, "{worst}");
        assert_eq!(fast_atan2(0.0, 0.0), 0.0);
    }

    /// A scan taken at `t` from `pose`, with beams over 240° ending at `ranges`
    /// (`None`: no beams).
    fn view<'a>(
        t: f64,
        pose: Pose2,
        xs: &'a [f32],
        ys: &'a [f32],
        ranges: Option<&'a [f32]>,
    ) -> Option<ScanView<'a>> {
        let fov = 240f64.to_radians();
        Some(ScanView {
            t,
            cloud: Cloud { pose, xs, ys },
            beams: ranges.map(|ranges| ScanBeams {
                mount: Pose2::new(0.0, 0.0, 0.0),
                angle_min: -fov / 2.0,
                increment: fov / (ranges.len() - 1) as f64,
                range_max: 5.6,
                ranges,
            }),
        })
    }

    #[test]
    fn a_point_is_remembered_out_of_sight_and_forgotten_when_seen_through() {
        let mut m = ScanMemory::new(Memory::default());
        let origin = Pose2::new(0.0, 0.0, 0.0);
        let (none, through) = (vec![f32::INFINITY; 241], vec![3.0f32; 241]);
        // Scan 1 sees a point 1 m to the left.
        m.update(
            0.0,
            origin,
            &[view(0.0, origin, &[0.0], &[1.0], Some(&none))],
            &[],
        );
        assert!(m.is_empty(), "the current scan is not memory");
        // Scan 2, from a chair turned so that the point is behind it (out of the
        // field of view): the point is remembered.
        let turned = Pose2::new(0.0, 0.0, -std::f64::consts::FRAC_PI_2 - 0.3);
        m.update(
            0.1,
            turned,
            &[view(0.1, turned, &[], &[], Some(&none))],
            &[],
        );
        assert_eq!(m.len(), 1);
        assert_eq!((m.cloud().xs[0], m.cloud().ys[0]), (0.0, 1.0));
        // Scan 3 looks at it and its beam runs on to 3 m: seen through, forgotten.
        m.update(
            0.2,
            origin,
            &[view(0.2, origin, &[], &[], Some(&through))],
            &[],
        );
        assert!(m.is_empty());
    }

    #[test]
    fn old_points_expire_and_people_leave_no_trail() {
        let mut m = ScanMemory::new(Memory {
            seconds: 1.0,
            ..Memory::default()
        });
        let origin = Pose2::new(0.0, 0.0, 0.0);
        let person = TrackedPerson {
            pos: [0.0, 1.5],
            vel: [0.5, 0.0],
            radius: 0.25,
        };
        // A wall point and a point on the person; then a scan that sees neither.
        let first = view(0.0, origin, &[2.0, 0.0], &[0.0, 1.5], None);
        m.update(0.0, origin, &[first], &[person]);
        m.update(0.1, origin, &[view(0.1, origin, &[], &[], None)], &[person]);
        assert_eq!(m.len(), 1, "the wall point, not the person's");
        assert_eq!(m.cloud().xs[0], 2.0);
        m.update(1.5, origin, &[view(1.5, origin, &[], &[], None)], &[]);
        assert!(m.is_empty(), "older than a second");
    }

    #[test]
    fn a_chair_that_shuffles_beside_a_post_keeps_it_past_seconds_and_distance() {
        let mut m = ScanMemory::new(Memory {
            seconds: 5.0,
            distance: 1.0,
            ..Memory::default()
        });
        let origin = Pose2::new(0.0, 0.0, 0.0);
        // A post 0.8 m behind the chair and a wall point 3 m ahead, both seen once.
        m.update(
            0.0,
            origin,
            &[view(0.0, origin, &[-0.8, 3.0], &[0.0, 0.0], None)],
            &[],
        );
        // A minute of shuffling 0.2 m back and forth, unseen: 60 s and 24 m of driving.
        for k in 1..=600 {
            let t = 0.1 * k as f64;
            let at = Pose2::new(if k % 2 == 0 { 0.0 } else { 0.2 }, 0.0, 0.0);
            m.update(t, at, &[view(t, at, &[], &[], None)], &[]);
        }
        assert_eq!(m.len(), 1, "the post within the guard, not the far wall");
        assert_eq!(m.cloud().xs[0], -0.8);
        let unguarded = Memory {
            seconds: 5.0,
            distance: 1.0,
            guard: 0.0,
            ..Memory::default()
        };
        let mut m = ScanMemory::new(unguarded);
        m.update(
            0.0,
            origin,
            &[view(0.0, origin, &[-0.8], &[0.0], None)],
            &[],
        );
        m.update(6.0, origin, &[view(6.0, origin, &[], &[], None)], &[]);
        assert!(m.is_empty());
    }

    #[test]
    fn a_chair_held_still_remembers_and_one_that_drives_on_forgets() {
        let mut m = ScanMemory::new(Memory {
            seconds: 30.0,
            distance: 1.0,
            ..Memory::default()
        });
        let origin = Pose2::new(0.0, 0.0, 0.0);
        m.update(0.0, origin, &[view(0.0, origin, &[0.0], &[0.5], None)], &[]);
        // Standing still for 20 s: the point beside the chair stays.
        for k in 1..=200 {
            let t = 0.1 * k as f64;
            m.update(t, origin, &[view(t, origin, &[], &[], None)], &[]);
        }
        assert_eq!(m.len(), 1);
        // Driving 1.2 m on: forgotten (odometry has drifted since).
        for k in 1..=12 {
            let t = 20.0 + 0.1 * k as f64;
            let at = Pose2::new(0.1 * k as f64, 0.0, 0.0);
            m.update(t, at, &[view(t, at, &[], &[], None)], &[]);
        }
        assert!(m.is_empty());
    }
}
