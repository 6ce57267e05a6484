//! Release from contact: a way out for a chair that stands within the table's margin
//! of an obstacle.
//!
//! The table is conservative by up to a cell's diagonal and half a cell (a cell counts
//! as hit when its square meets the footprint grown by a sampling step), so a chair whose motors
//! carried it past the limited curve, or that was set down beside a wall, can stand
//! 1–3 cm from an obstacle with every path of the set blocked at once, backward and on
//! the spot included: the limiter would hold it there for good. The table cannot tell
//! a path that moves away from such an obstacle from one that moves into it; the
//! points can.
//!
//! When the limiter blocks a command of a chair at rest (under 2 cm/s and 0.05 rad/s
//! measured: a chair still braking stops first, since its motors would carry it past
//! the length checked), the escape takes the obstacle points the latest scans show
//! near the footprint (the contact points; remembered points carry the odometry's
//! drift, so they stay in the grid, where the table's cells cover them) and tries the
//! paths of the set,
//! nearest to the driver's command first, in the driver's direction of travel:
//!
//! 1. on the grid without the contact points' cells, the table's free time gives the
//!    speed that stops in time for everything else (the limiter's rule);
//! 2. against the contact points themselves: the footprint's distance to each,
//!    sampled every `step` of the motion of its fastest point over the stopping
//!    distance at that speed, stays at least the chair's clearance now (the least of
//!    those distances) less `slack`, and need not exceed `keep`; no point comes below
//!    `closest`, and one that is nearer than that now (the scanners' noise puts
//!    some inside the footprint) comes no nearer. The path set has no
//!    straight curve, so a chair beside a wall can only leave it along a curve that
//!    swings one end a millimetre toward it; `slack` lets it, and `closest` bounds
//!    where a run of such cycles ends. Between two samples the distance may be
//!    `step` / 2 less.
//!
//! The first path that passes both is driven at that speed, at most `speed` (`rate` on
//! the spot). Each cycle decides afresh, so the chair commits to no more than the
//! stopping distance that was checked.
//!
//! A chair that left along an escape's curve is no longer at rest, but it is on that
//! curve: its motors lag its speed and its turn rate alike, so a command of the same
//! curvature keeps it there. The next cycle may go on along the same curve ([`Moving`]),
//! checked over the stopping distance from the faster of the speed it has and the
//! speed it is given; any other curve waits for rest. Without this the chair would
//! crawl, released at rest and braked again as soon as it moves.

use crate::geometry::{Footprint, Point, Pose2};
use crate::paths::PathSet;

use crate::control::{LimitReason, Limited, SafetyLimiter};

/// Parameters of the release from contact.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Escape {
    /// Fastest escape along a curve [m/s] (0 with `rate` 0: no escape, the limiter
    /// holds the chair).
    pub speed: f64,
    /// Fastest escape on the spot [rad/s].
    pub rate: f64,
    /// Clearance kept where the chair has at least this now [m].
    pub keep: f64,
    /// How much the clearance may fall in one cycle's check [m].
    pub slack: f64,
    /// Least clearance that `slack` may take the chair to [m].
    pub closest: f64,
    /// Largest motion of any footprint point between two checked poses [m].
    pub step: f64,
    /// Obstacle points within this of the footprint are contact points [m].
    pub band: f64,
    /// Most paths tried in one cycle [1].
    pub candidates: usize,
}

impl Default for Escape {
    /// At most 0.15 m/s (0.3 rad/s on the spot), the limiter's 2 cm kept, 2 mm of
    /// slack down to 1 cm (the scanners' noise), poses every 2 mm of motion, points within 25 cm, the 160
    /// nearest curves (a third of a direction of travel's) a cycle.
    fn default() -> Self {
        Self {
            speed: 0.15,
            rate: 0.3,
            keep: 0.02,
            slack: 0.002,
            closest: 0.01,
            step: 0.002,
            band: 0.25,
            candidates: 160,
        }
    }
}

impl Escape {
    /// Checks the parameters.
    pub fn validate(&self) -> crate::params::Checked {
        use crate::params::{check, within};
        within("speed", self.speed, 0.0, 2.0, "m/s")?;
        within("rate", self.rate, 0.0, 4.0, "rad/s")?;
        within("keep", self.keep, 0.0, 0.2, "m")?;
        within("slack", self.slack, 0.0, 0.02, "m")?;
        within("closest", self.closest, 0.0, self.keep, "m (at most keep)")?;
        within("step", self.step, 0.0005, 0.02, "m")?;
        within("band", self.band, 0.01, 1.0, "m")?;
        check(
            (1..=4096).contains(&self.candidates),
            "candidates",
            self.candidates,
            "must be in [1, 4096]",
        )
    }

    /// Whether it may move the chair at all.
    pub fn is_on(&self) -> bool {
        self.speed > 0.0 || self.rate > 0.0
    }
}

/// The escape's working memory, kept between cycles so that nothing is allocated
/// once warm.
#[derive(Debug, Clone, Default)]
pub struct EscapeScratch {
    /// Contact points in the robot frame now [m], nearest first.
    pub points: Vec<Point>,
    /// Distance of each contact point to the footprint now [m], ascending.
    pub dist: Vec<f64>,
    /// Scratch of the sort: (distance, point).
    pairs: Vec<(f64, Point)>,
    /// The least of them: the chair's clearance now [m].
    pub clearance: f64,
    /// Cells of the contact points (for the caller's grid without them).
    pub cells: Vec<u32>,
    /// Candidate paths, cheapest first: (cost, path index).
    order: Vec<(f64, usize)>,
}

impl EscapeScratch {
    /// Takes the contact points from `clouds` (points in the frame of `odom`'s
    /// parent: odometry), as seen from the robot at `odom` [m, m, rad]. A point may
    /// lie inside the footprint: the scanners' noise (1 cm) puts some of the many
    /// remembered points of a wall 2 cm away there; the clearance is then negative,
    /// and the escape may only move away from it.
    pub fn gather<'a>(
        &mut self,
        esc: &Escape,
        fp: &Footprint,
        odom: Pose2,
        clouds: impl IntoIterator<Item = crate::grid::Cloud<'a>>,
    ) {
        self.points.clear();
        self.dist.clear();
        self.pairs.clear();
        self.cells.clear();
        self.clearance = f64::INFINITY;
        let reach = fp.radius() + esc.band;
        for c in clouds {
            for (&x, &y) in c.xs.iter().zip(c.ys) {
                let q = odom.inverse_transform(c.pose.transform([x as f64, y as f64]));
                if q[0].abs() > reach || q[1].abs() > reach {
                    continue;
                }
                let d = fp.signed_distance(q);
                if d < esc.band {
                    self.pairs.push((d, q));
                }
            }
        }
        // Nearest first: a curve that fails, fails on these, and the check of a pose
        // stops at the first point that cannot have come near enough.
        self.pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        self.dist.extend(self.pairs.iter().map(|p| p.0));
        self.points.extend(self.pairs.iter().map(|p| p.1));
        self.clearance = self.dist.first().copied().unwrap_or(f64::INFINITY);
    }
}

/// A chair moving along the curve of the last cycle's escape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moving {
    /// The path it escaped along.
    pub path: usize,
    /// Its speed now [m/s] (turn rate [rad/s] on the spot).
    pub speed: f64,
}

impl Moving {
    /// The chair's speed along `p` [m/s] (turn rate on the spot [rad/s]) at the
    /// measured `velocity` (v [m/s], ω [rad/s]), or None where the chair is not on that
    /// curve: another direction of travel or turn, faster than an escape goes (with 5 cm/s
    /// or 0.1 rad/s for the odometry's noise), or off its curvature by more than the
    /// noise allows.
    pub fn on(p: &crate::paths::CircularPath, velocity: [f64; 2], esc: &Escape) -> Option<f64> {
        let [v, w] = velocity;
        if p.v == 0.0 {
            let same = w * p.omega > 0.0 && v.abs() < 0.02 && w.abs() <= esc.rate + 0.1;
            return same.then_some(w.abs());
        }
        if v * p.v <= 0.0 || v.abs() > esc.speed + 0.05 {
            return None;
        }
        // The turn rate the curve has at this speed, within 0.05 rad/s.
        let on_curve = (w - v.abs() * p.omega / p.v.abs()).abs() <= 0.05;
        on_curve.then_some(v.abs())
    }
}

/// What the escape needs to try the paths.
pub struct Attempt<'a> {
    /// The parameters.
    pub esc: &'a Escape,
    /// The limiter, whose stopping rule the escape keeps.
    pub limiter: &'a SafetyLimiter,
    /// The path set.
    pub paths: &'a PathSet,
    /// Every path's free time on the grid without the contact points' cells [s].
    pub free_time: &'a [f32],
    /// The footprint of the posture now.
    pub footprint: &'a Footprint,
    /// The chair's limits (v_max, v_reverse_max, ω_max) [m/s, m/s, rad/s].
    pub limits: [f64; 3],
    /// The grid's cell size [m].
    pub resolution: f64,
    /// Where the chair is already leaving along an escape's curve: only that curve is
    /// tried, from the speed it has.
    pub along: Option<Moving>,
}

impl Attempt<'_> {
    /// The escape for the command `asked` (v [m/s], ω [rad/s]) from the contact
    /// points of `s`, or None when no path tried passes.
    pub fn run(&self, asked: [f64; 2], s: &mut EscapeScratch) -> Option<Limited> {
        let [v, w] = asked;
        if (v == 0.0 && w == 0.0) || s.points.is_empty() {
            return None;
        }
        let spot = v == 0.0;
        if (spot && self.esc.rate <= 0.0) || (!spot && self.esc.speed <= 0.0) {
            return None;
        }
        let [v_max, v_rev, w_max] = self.limits;
        let v_lim = if v > 0.0 { v_max } else { v_rev };
        // The candidates: the driver's kind of motion, nearest in direction first (the
        // direction of (v, ω) in shares of the chair's limits: the curve; the speed is
        // the escape's own).
        let dir = |v: f64, w: f64| (w / w_max).atan2(v.abs() / v_lim);
        let want = dir(v, w);
        // The driver's kind of motion: forward, backward, or on the spot to its side.
        let kind = |p: &crate::paths::CircularPath| {
            if spot {
                p.v == 0.0 && p.omega != 0.0 && p.omega.signum() == w.signum()
            } else {
                p.v != 0.0 && p.v.signum() == v.signum()
            }
        };
        s.order.clear();
        match self.along {
            // Under way: that curve or none, and only while the driver asks for that
            // kind of motion.
            Some(m) => {
                if kind(&self.paths.paths()[m.path]) {
                    s.order.push((0.0, m.path));
                }
            }
            None => {
                for (k, p) in self.paths.paths().iter().enumerate() {
                    if !kind(p) {
                        continue;
                    }
                    let cost = if spot {
                        (w - p.omega).abs()
                    } else {
                        (dir(p.v, p.omega) - want).abs()
                    };
                    s.order.push((cost, k));
                }
            }
        }
        s.order.sort_by(|x, y| x.0.total_cmp(&y.0));
        let r = self.footprint.radius();
        for &(_, k) in s.order.iter().take(self.esc.candidates) {
            let p = self.paths.paths()[k];
            let tf = self.free_time[k] as f64;
            // The fastest rate along this curve (on the spot: turn rate) that stops in
            // time for everything but the contact points; then, nearest the driver's
            // curve first, the fastest of it, a half, a quarter and an eighth whose
            // stopping distance (reaction and braking: the floor is the escape's
            // margin) keeps the contact points off.
            let (top, free_top, path_rate, point_speed) = if spot {
                let free_top = self.limiter.largest_rate(p.omega.abs() * tf);
                (
                    w.abs().min(self.esc.rate).min(free_top),
                    free_top,
                    p.omega.abs(),
                    r * p.omega.abs(),
                )
            } else {
                let kp = p.omega / p.v.abs();
                let free_top = self.limiter.largest_speed(p.v.abs() * tf);
                let mut top = free_top;
                if kp != 0.0 {
                    top = top.min(w_max / kp.abs());
                }
                (
                    v.abs().min(self.esc.speed).min(top),
                    free_top,
                    p.v.abs(),
                    p.v.abs() + p.omega.abs() * r,
                )
            };
            // A chair under way must also stop in time for everything else from the
            // speed it has, whatever it is given.
            let under_way_too_fast = self.along.is_some_and(|m| m.speed > free_top);
            if top <= 0.0 || under_way_too_fast {
                continue;
            }
            // A point of a contact cell may lie a cell diagonal beyond the band: the
            // motion checked must not reach that far.
            let reach = self.esc.band - self.resolution * std::f64::consts::SQRT_2;
            // A chair under way stops from the faster of its speed and the new one.
            let now = self.along.map_or(0.0, |m| m.speed);
            for rate in [top, top / 2.0, top / 4.0, top / 8.0] {
                let stop = if spot {
                    self.limiter.stopping_angle(rate.max(now)) - self.limiter.angular_margin
                } else {
                    self.limiter.stopping_distance(rate.max(now)) - self.limiter.margin
                };
                let t_check = stop / path_rate;
                if point_speed * t_check > reach || !self.clear_along(&p, t_check, point_speed, s) {
                    continue;
                }
                let scale = rate / path_rate;
                return Some(Limited {
                    command: [p.v * scale, p.omega * scale],
                    path: Some(k),
                    free: path_rate * tf,
                    reason: LimitReason::Escaped,
                });
            }
        }
        None
    }

    /// The least clearance [m] the chair may come to from its clearance now `c` [m]
    /// (see the module).
    fn floor(&self, c: f64) -> f64 {
        let e = self.esc;
        e.keep.min((c - e.slack).max(e.closest.min(c)))
    }

    /// Whether, along path `p` for `t_end` [s] (its own speed; any point of the
    /// footprint moves at most `point_speed` [m/s]), no contact point comes nearer
    /// than the floor of the clearance now.
    fn clear_along(
        &self,
        p: &crate::paths::CircularPath,
        t_end: f64,
        point_speed: f64,
        s: &EscapeScratch,
    ) -> bool {
        // The chair's floor, and each point's: none may come below `closest` (or below
        // its distance now where that is less), whatever the nearest point allows.
        let floor = self.floor(s.clearance).max(self.esc.closest);
        let dt = self.esc.step / point_speed.max(1e-9);
        let n = (t_end / dt).ceil().max(1.0) as usize;
        for i in 1..=n {
            let t = (i as f64 * dt).min(t_end);
            let moved = point_speed * t;
            let pose = p.pose_at(t);
            for (&q, &d0) in s.points.iter().zip(&s.dist) {
                // No footprint point has moved more than `moved`: the distance cannot
                // have fallen by more, here or at any further point (they are sorted).
                if d0 - moved >= floor {
                    break;
                }
                let floor = floor.min(d0);
                // (1 nm: a wall passed exactly parallel keeps its distance, up to
                // rounding.)
                if self.footprint.signed_distance(pose.inverse_transform(q)) < floor - 1e-9 {
                    return false;
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paths::PathSet;

    fn attempt<'a>(
        esc: &'a Escape,
        limiter: &'a SafetyLimiter,
        paths: &'a PathSet,
        ft: &'a [f32],
        fp: &'a Footprint,
    ) -> Attempt<'a> {
        Attempt {
            esc,
            limiter,
            paths,
            free_time: ft,
            footprint: fp,
            limits: [1.0, 0.6, 1.0],
            resolution: 0.02,
            along: None,
        }
    }

    /// The default chair, the paper's 1000 paths each free for its horizon, and the
    /// default escape and limiter.
    fn fixture() -> (Footprint, PathSet, Escape, SafetyLimiter, Vec<f32>) {
        let paths = PathSet::paper_1000();
        let ft = paths.paths().iter().map(|p| p.horizon as f32).collect();
        let (esc, lim) = (Escape::default(), SafetyLimiter::default());
        (Footprint::wheelchair(), paths, esc, lim, ft)
    }

    /// A wall of points along y = `y` [m], x in [−1, 1], every 5 mm.
    fn wall(y: f64) -> Vec<Point> {
        (0..=400).map(|i| [-1.0 + i as f64 * 0.005, y]).collect()
    }

    fn scratch(fp: &Footprint, pts: &[Point]) -> EscapeScratch {
        let (xs, ys): (Vec<f32>, Vec<f32>) = pts.iter().map(|p| (p[0] as f32, p[1] as f32)).unzip();
        let mut s = EscapeScratch::default();
        let cloud = crate::grid::Cloud {
            pose: Pose2::new(0.0, 0.0, 0.0),
            xs: &xs,
            ys: &ys,
        };
        s.gather(&Escape::default(), fp, Pose2::new(0.0, 0.0, 0.0), [cloud]);
        s
    }

    #[test]
    fn a_chair_15_mm_from_a_wall_on_its_left_leaves_along_it_and_not_into_it() {
        let (fp, paths, esc, lim, ft) = fixture();
        let mut s = scratch(&fp, &wall(0.345));
        let a = attempt(&esc, &lim, &paths, &ft, &fp);
        // Asked forward and a little left. The drive axle is near the front: a left
        // curve takes the front-left corner toward the wall, a right one swings the
        // rear out into it; only the gentlest curves come less than `slack` nearer.
        let out = a.run([0.5, 0.1], &mut s).expect("a way out");
        assert_eq!(out.reason, LimitReason::Escaped);
        let [cv, cw] = out.command;
        assert!(cv > 0.0 && cv <= esc.speed + 1e-12, "forward, slowly: {cv}");
        assert!(cw.abs() / cv < 0.2, "a gentle curve along the wall: {cw}");
        // Backward and straight keeps its distance (the wall is parallel).
        let back = a
            .run([-0.3, 0.0], &mut s)
            .expect("straight back along the wall");
        assert!(back.command[0] < 0.0);
        // On the spot to the right, the rear-left corner swings 0.7 m × the angle
        // into the wall: only a creep whose stopping angle moves it less than `slack`.
        if let Some(l) = a.run([0.0, -0.5], &mut s) {
            assert!(l.command[1].abs() < 0.05, "{l:?}");
        }
        // At `closest` (1 cm) nothing may come nearer: only what keeps the distance.
        let mut at = scratch(&fp, &wall(0.34));
        if let Some(l) = a.run([0.5, 0.1], &mut at) {
            assert!(l.command[1].abs() / l.command[0] < 0.05, "{l:?}");
        }
        // A wall 5 cm off: a left curve may take the corner to `keep` (2 cm), no nearer.
        let mut far = scratch(&fp, &wall(0.38));
        let left = a
            .run([0.15, 0.3], &mut far)
            .expect("a left curve toward the wall");
        assert!(left.command[1] > 0.0);
    }

    #[test]
    fn a_point_inside_lets_the_chair_only_move_away_and_no_point_no_escape() {
        let (fp, paths, esc, lim, ft) = fixture();
        // A noisy return 5 mm inside the front edge: forward only brings it deeper,
        // backward takes the chair off it.
        let mut s = scratch(&fp, &[[0.295, 0.0]]);
        assert!((s.clearance + 0.005).abs() < 1e-6, "{}", s.clearance);
        let a = attempt(&esc, &lim, &paths, &ft, &fp);
        assert!(a.run([0.3, 0.0], &mut s).is_none());
        assert!(a
            .run([-0.3, 0.0], &mut s)
            .is_some_and(|l| l.command[0] < 0.0));
        let mut empty = EscapeScratch::default();
        assert!(a.run([0.5, 0.0], &mut empty).is_none());
        let off = Escape {
            speed: 0.0,
            rate: 0.0,
            ..Escape::default()
        };
        assert!(!off.is_on());
        assert!(Escape {
            step: 0.0,
            ..Escape::default()
        }
        .validate()
        .is_err());
    }

    #[test]
    fn a_noisy_point_inside_does_not_let_the_chair_drive_into_a_post() {
        // A noisy return 5 mm inside the rear edge sets the chair's clearance at
        // −5 mm; a post 12 mm ahead of the front edge must still keep 1 cm, so that
        // no forward curve passes (even the slowest creep needs 4 mm to stop).
        let (fp, paths, esc, lim, ft) = fixture();
        let post = [0.312, 0.0];
        let mut s = scratch(&fp, &[[-0.745, 0.0], post]);
        assert!((s.clearance + 0.005).abs() < 1e-6, "{}", s.clearance);
        let a = attempt(&esc, &lim, &paths, &ft, &fp);
        let out = a.run([0.3, 0.0], &mut s);
        assert!(out.is_none(), "{out:?}");
    }

    #[test]
    fn every_escape_keeps_its_clearance_over_its_stopping_distance() {
        // A post 8 mm off the front-left corner: whatever the driver asks, the
        // chosen curve, sampled finely, brings the post at most `slack` nearer.
        let (fp, paths, esc, lim, ft) = fixture();
        let post: Vec<Point> = (0..20)
            .map(|i| {
                [
                    0.188 + 0.002 * (i % 5) as f64,
                    0.338 + 0.002 * (i / 5) as f64,
                ]
            })
            .collect();
        let mut s = scratch(&fp, &post);
        let d_now = s.dist.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(d_now > 0.0 && d_now < 0.02, "{d_now}");
        let a = attempt(&esc, &lim, &paths, &ft, &fp);
        let mut tried = 0;
        for asked in [
            [0.5, 0.5],
            [0.5, -0.5],
            [-0.4, 0.3],
            [-0.4, -0.3],
            [0.0, 0.8],
            [0.0, -0.8],
        ] {
            let Some(out) = a.run(asked, &mut s) else {
                continue;
            };
            tried += 1;
            let [cv, cw] = out.command;
            if asked[0] == 0.0 {
                assert_eq!(cv, 0.0, "on the spot stays on the spot");
            } else {
                assert_eq!(
                    cv.signum(),
                    asked[0].signum(),
                    "the direction of travel kept"
                );
            }
            let len = if cv == 0.0 {
                lim.stopping_angle(cw) / cw.abs()
            } else {
                lim.stopping_distance(cv) / cv.abs()
            };
            for i in 0..=400 {
                let pose = Pose2::after_arc(cv, cw, len * i as f64 / 400.0);
                for q in &post {
                    let d = fp.signed_distance(pose.inverse_transform(*q));
                    let least = esc
                        .keep
                        .min((d_now - esc.slack).max(esc.closest.min(d_now)))
                        - esc.step / 2.0;
                    assert!(d >= least, "{asked:?} -> {:?}: {d} < {least}", out.command);
                }
            }
        }
        assert!(tried >= 2, "some ways out exist");
    }

    #[test]
    fn a_chair_under_way_goes_on_along_its_escape_and_stops_in_time_from_its_speed() {
        // 15 mm beside a wall on the left: the escape from rest picks a gentle curve.
        let (fp, paths, esc, lim, ft) = fixture();
        let mut s = scratch(&fp, &wall(0.345));
        let rest = attempt(&esc, &lim, &paths, &ft, &fp);
        let first = rest.run([0.5, 0.0], &mut s).expect("a way out");
        let k = first.path.expect("a path of the set");
        let p = paths.paths()[k];
        // The chair on that curve at 0.1 m/s goes on along it, nothing else.
        let speed = Moving::on(&p, [0.1, 0.1 * p.omega / p.v], &esc).expect("on the curve");
        assert!((speed - 0.1).abs() < 1e-12);
        let mut a = attempt(&esc, &lim, &paths, &ft, &fp);
        a.along = Some(Moving { path: k, speed });
        let next = a.run([0.5, 0.0], &mut s).expect("goes on");
        assert_eq!(next.path, Some(k));
        assert!(next.command[0] > 0.0 && next.command[0] <= esc.speed + 1e-12);
        // Something that is no contact point (a remembered one, in the grid) cuts the
        // curve's free length to what stops from 5 cm/s: a chair under way at 0.1 m/s
        // could not stop in time, whatever it is given, so it does not go on.
        let mut short = ft.clone();
        short[k] = (lim.stopping_distance(0.05) / p.v.abs()) as f32;
        let mut cut = attempt(&esc, &lim, &paths, &short, &fp);
        cut.along = Some(Moving { path: k, speed });
        assert!(cut.run([0.5, 0.0], &mut s).is_none());
        // Not on it: backing, turning off its curvature, or faster than an escape.
        assert!(Moving::on(&p, [-0.1, 0.0], &esc).is_none());
        assert!(Moving::on(&p, [0.1, 0.4], &esc).is_none());
        assert!(Moving::on(&p, [0.5, 0.5 * p.omega / p.v], &esc).is_none());
        // A driver who now asks to back up waits for rest: no forward curve under way.
        assert!(a.run([-0.3, 0.0], &mut s).is_none());
        // A post ahead that a chair starting from rest would stop short of, but that
        // one already at 0.15 m/s would not: under way, it is refused.
        let ahead = |gap: f64| -> Vec<Point> {
            let mut pts = wall(0.345);
            pts.extend((0..40).map(|i| [0.30 + gap, -0.2 + 0.01 * i as f64]));
            pts
        };
        let gap = lim.stopping_distance(0.15) - lim.margin - 0.02;
        let slow = lim.stopping_distance(0.15 / 8.0) - lim.margin;
        assert!(gap > slow + 0.01, "the post lies between the two stops");
        let mut s2 = scratch(&fp, &ahead(gap));
        assert!(
            rest.run([0.5, 0.0], &mut s2).is_some(),
            "from rest a creep passes"
        );
        a.along = Some(Moving {
            path: k,
            speed: 0.15,
        });
        assert!(
            a.run([0.5, 0.0], &mut s2).is_none(),
            "under way at 0.15 m/s it would not stop"
        );
    }
}
