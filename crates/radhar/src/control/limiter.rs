//! The safety limiter: the executed command always keeps a collision-free path at
//! least as long as the chair's stopping distance plus a margin.
//!
//! The limiter executes only curves of the path set, whose collision-free length the
//! table gives: the driver's command (v, ω) is snapped to the path of the set with the
//! nearest curvature (the nearest direction of (v, ω), same sign of v), and driven
//! along that curve at the largest speed that can still stop inside its free length.
//! A path at a lower speed with the same curvature sweeps the same cells, so its free
//! length is the table's, and the table is never late: the guarantee holds on the
//! real geometry, up to the table's one-cell margin (which only makes it earlier).
//! Turning on the spot is limited the same way in angle.

use crate::paths::PathSet;

use super::{check_free_time, non_negative, positive, ControlError};

/// Why the limiter changed the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LimitReason {
    /// Passed on (snapped to the path set's curve only).
    Free,
    /// Slowed down: the free path ahead is shorter than the stopping distance at the
    /// speed asked for.
    Slowed,
    /// Stopped: no room to move along the curve asked for (blocked now, or the free
    /// length is within the margin).
    Blocked,
    /// Steered onto a nearby curve of the set that is free for longer than the one
    /// asked for ([`super::Deflection`]).
    Deflected,
    /// Moved out of the table's margin round an obstacle, along a curve checked
    /// against the obstacle's points ([`crate::assist::escape`]).
    Escaped,
}

/// The command the limiter lets through.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limited {
    /// Executed (v [m/s], ω [rad/s]).
    pub command: [f64; 2],
    /// Index of the path of the set whose curve it follows (None: standing still).
    pub path: Option<usize>,
    /// Collision-free length along that curve [m] (turning on the spot: [rad]).
    pub free: f64,
    /// What the limiter did.
    pub reason: LimitReason,
}

/// The safety limiter's parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafetyLimiter {
    /// Braking deceleration the chair is sure to reach [m/s²].
    pub decel: f64,
    /// Angular braking it is sure to reach [rad/s²].
    pub angular_decel: f64,
    /// Time before braking starts (sensing, decision and motor delay) [s].
    pub reaction: f64,
    /// Free length kept beyond the stopping distance [m].
    pub margin: f64,
    /// Free angle kept beyond the stopping angle when turning on the spot [rad].
    pub angular_margin: f64,
}

impl Default for SafetyLimiter {
    /// Braking of the default chair (1.2 m/s², 2 rad/s²), 0.2 s before it starts (an
    /// obstacle first seen is up to one 10 Hz scan old, then the decision and the
    /// motors' lag), and 2 cm (one cell of the local grid; 0.1 rad) kept free.
    ///
    /// The margin is small because the table is never late: it covers what the table
    /// does not (the scanners' 1 cm noise, odometry between scans), while the
    /// reaction time grows the room kept with speed. With 5 cm and 0.1 s the limiter
    /// held chairs at door posts and along walls that a driver passes 2–3 cm off
    /// (the default suite: 91 % success; with these, 94 %, no collision in either).
    fn default() -> Self {
        Self {
            decel: 1.2,
            angular_decel: 2.0,
            reaction: 0.2,
            margin: 0.02,
            angular_margin: 0.1,
        }
    }
}

impl SafetyLimiter {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), ControlError> {
        positive("decel", self.decel)?;
        positive("angular_decel", self.angular_decel)?;
        non_negative("reaction", self.reaction)?;
        non_negative("margin", self.margin)?;
        non_negative("angular_margin", self.angular_margin)
    }

    /// Distance the chair needs to stop from `speed` [m/s]: reaction, braking,
    /// margin [m].
    pub fn stopping_distance(&self, speed: f64) -> f64 {
        let s = speed.abs();
        s * self.reaction + s * s / (2.0 * self.decel) + self.margin
    }

    /// Angle needed to stop turning on the spot from `rate` [rad/s] [rad].
    pub fn stopping_angle(&self, rate: f64) -> f64 {
        let w = rate.abs();
        w * self.reaction + w * w / (2.0 * self.angular_decel) + self.angular_margin
    }

    /// The largest speed [m/s] that stops within `free` [m] of a curve.
    pub fn largest_speed(&self, free: f64) -> f64 {
        Self::largest(free, self.decel, self.reaction, self.margin)
    }

    /// The largest turn rate [rad/s] on the spot that stops within `free` [rad].
    pub fn largest_rate(&self, free: f64) -> f64 {
        Self::largest(free, self.angular_decel, self.reaction, self.angular_margin)
    }

    /// The largest speed whose stopping distance (or angle) fits in `free`: the root
    /// of s²/(2a) + s·t_r + margin = free, 0 when the margin does not fit.
    fn largest(free: f64, decel: f64, reaction: f64, margin: f64) -> f64 {
        let room = free - margin;
        if room <= 0.0 {
            return 0.0;
        }
        decel * (-reaction + (reaction * reaction + 2.0 * room / decel).sqrt())
    }

    /// Limits the command `asked` (v [m/s], ω [rad/s]) given every path's
    /// collision-free time `free_time` [s] (the table's query, path order). NaN or
    /// infinite commands are refused (the caller stops the chair).
    pub fn limit(
        &self,
        asked: [f64; 2],
        paths: &PathSet,
        free_time: &[f32],
    ) -> Result<Limited, ControlError> {
        self.validate()?;
        if !asked.iter().all(|x| x.is_finite()) {
            return Err(ControlError::NotFinite {
                what: "command",
                value: asked,
            });
        }
        check_free_time(paths, free_time)?;
        let [v, w] = asked;
        if v == 0.0 && w == 0.0 {
            return Ok(Limited {
                command: [0.0, 0.0],
                path: None,
                free: f64::INFINITY,
                reason: LimitReason::Free,
            });
        }
        let spot = v == 0.0;
        // The path of the set on the nearest curve: same kind of motion (on the spot,
        // forward, backward; for spot turns the same turn sign), nearest direction of
        // (v, ω). A curve asked sharper than the set's sharpest one may be nearest to
        // a turn on the spot the same way round: snapping it to the sharpest curve
        // would keep its creeping speed and lose nearly all of its turn.
        let want = w.atan2(v);
        let mut best: Option<(f64, usize)> = None;
        for (k, p) in paths.paths().iter().enumerate() {
            let turns_alike = p.v == 0.0 && p.omega != 0.0 && p.omega.signum() == w.signum();
            let same = if spot {
                turns_alike
            } else {
                (p.v != 0.0 && p.v.signum() == v.signum()) || (w != 0.0 && turns_alike)
            };
            if !same {
                continue;
            }
            // The angle between the directions, the short way round (backward curves
            // lie on either side of ±π).
            let d = {
                let a = (p.omega.atan2(p.v) - want).rem_euclid(std::f64::consts::TAU);
                a.min(std::f64::consts::TAU - a)
            };
            // Ties: the faster path (its free length is known further).
            let key = d - 1e-9 * p.v.abs().max(p.omega.abs());
            if best.is_none_or(|(b, _)| key < b) {
                best = Some((key, k));
            }
        }
        let Some((_, k)) = best else {
            // The set has no such motion: nothing is known about it.
            return Ok(Limited {
                command: [0.0, 0.0],
                path: None,
                free: 0.0,
                reason: LimitReason::Blocked,
            });
        };
        let p = paths.paths()[k];
        let tf = free_time[k] as f64;
        let (rate_asked, rate_path, free, top) = if p.v == 0.0 {
            let free = p.omega.abs() * tf;
            let top = Self::largest(free, self.angular_decel, self.reaction, self.angular_margin);
            (w.abs(), p.omega.abs(), free, top)
        } else {
            let free = p.v.abs() * tf;
            let top = Self::largest(free, self.decel, self.reaction, self.margin);
            (v.abs(), p.v.abs(), free, top)
        };
        let rate = rate_asked.min(top);
        let reason = if rate <= 0.0 {
            LimitReason::Blocked
        } else if rate < rate_asked {
            LimitReason::Slowed
        } else {
            LimitReason::Free
        };
        // Along the path's own curve, at the limited rate.
        let scale = rate / rate_path;
        Ok(Limited {
            command: [p.v * scale, p.omega * scale],
            path: Some(k),
            free,
            reason,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn free(paths: &PathSet, t: f32) -> Vec<f32> {
        vec![t; paths.len()]
    }

    #[test]
    fn a_free_command_passes_on_its_curve() {
        let paths = PathSet::paper_1000();
        let l = SafetyLimiter::default();
        let out = l.limit([0.5, 0.2], &paths, &free(&paths, 4.0)).unwrap();
        assert_eq!(out.reason, LimitReason::Free);
        let [v, w] = out.command;
        assert!((v - 0.5).abs() < 1e-9, "the speed asked for: {v}");
        assert!(
            (w / v - 0.4).abs() < 0.06,
            "about the curvature asked for: {}",
            w / v
        );
    }

    #[test]
    fn it_slows_smoothly_as_the_free_length_shrinks_and_stops_at_the_margin() {
        let paths = PathSet::paper_1000();
        let l = SafetyLimiter::default();
        let mut last = f64::INFINITY;
        for tf in [4.0f32, 2.0, 1.0, 0.6, 0.4, 0.2, 0.1, 0.05, 0.0] {
            let out = l.limit([1.0, 0.0], &paths, &free(&paths, tf)).unwrap();
            let s = out.command[0];
            assert!(s <= last + 1e-12, "never faster with less room");
            assert!(l.stopping_distance(s) <= out.free + 1e-9 || s == 0.0);
            last = s;
        }
        assert_eq!(last, 0.0);
        let out = l.limit([1.0, 0.0], &paths, &free(&paths, 0.4)).unwrap();
        assert_eq!(out.reason, LimitReason::Slowed);
        assert!(out.command[0] > 0.0, "slows down, does not stop hard");
    }

    #[test]
    fn a_trembling_spot_turn_keeps_its_turn_and_straight_back_takes_no_side() {
        let paths = PathSet::paper_1000();
        let l = SafetyLimiter::default();
        let ft = free(&paths, 4.0);
        // A spot turn with a tremble forward: nearest to the spot turn, not to the
        // sharpest forward curve at its creeping speed (which kept 1/25 of the turn).
        let out = l.limit([0.003, -0.94], &paths, &ft).unwrap();
        assert_eq!(out.command[0], 0.0, "{out:?}");
        assert!(out.command[1] < -0.9, "the turn kept: {out:?}");
        // Straight back (and backward curves either side) snap to the nearest curve:
        // the mirror images of a command go to the mirror images of a curve.
        for w in [0.0, 0.05, 0.2] {
            let a = l.limit([-0.4, w], &paths, &ft).unwrap().command;
            let b = l.limit([-0.4, -w], &paths, &ft).unwrap().command;
            assert!(
                (a[0] - b[0]).abs() < 1e-12 && (a[1] + b[1]).abs() < 0.06,
                "{w}: {a:?} {b:?}"
            );
            assert!((a[1] - w).abs() < 0.06, "{w}: {a:?}");
        }
    }

    #[test]
    fn spot_turns_are_limited_in_angle_and_bad_input_is_refused() {
        let paths = PathSet::paper_1000();
        let l = SafetyLimiter::default();
        let out = l.limit([0.0, -0.8], &paths, &free(&paths, 0.1)).unwrap();
        assert_eq!(out.command[0], 0.0);
        assert!(out.command[1] <= 0.0);
        assert!(l.stopping_angle(out.command[1]) <= out.free + 1e-9 || out.command[1] == 0.0);
        assert!(l
            .limit([f64::NAN, 0.0], &paths, &free(&paths, 4.0))
            .is_err());
        assert!(l.limit([0.5, 0.0], &paths, &[4.0; 3]).is_err());
        let mut nan = free(&paths, 4.0);
        nan[17] = f32::NAN;
        assert!(matches!(
            l.limit([0.5, 0.0], &paths, &nan),
            Err(ControlError::BadFreeTime { index: 17, .. })
        ));
        let stop = l.limit([0.0, 0.0], &paths, &free(&paths, 0.0)).unwrap();
        assert_eq!(stop.command, [0.0, 0.0]);
    }
}
