//! Intent-preserving deflection: when the curve the driver asks for is blocked or too
//! short for its speed, execute the admissible path of the set nearest to the
//! driver's command, at the largest speed that still stops within that path's free
//! length.
//!
//! Every path of the set is a candidate curve. Along path k's curve (its direction
//! u = (v, ω)/|v|), the executed command is s·u at a speed s [m/s] that stops within
//! the curve's collision-free length (the [`SafetyLimiter`]'s stopping distance),
//! turns no faster than the chair can, and changes the turn rate asked for by at most
//! `reach` × ω_max. Among those, the one nearest to the asked command in command
//! space wins: the distance is measured in shares of the chair's limits, the turn
//! rate weighted by `turn_weight`, and on each curve the nearest speed is the
//! projection of the asked command onto it. A curve on the other side of the driver's
//! than the last deflection costs `hysteresis` more, so the choice does not chatter
//! between left and right; with a posterior over the plans (the recognition), a
//! plan's cost shrinks by `posterior_weight` × its probability relative to the most
//! probable plan's.
//!
//! The guarantee is the limiter's, on the chosen path: the command keeps a
//! collision-free length along its own curve of at least its stopping distance plus
//! the margin. The sign of the forward command is never reversed (only curves of the
//! same direction of travel are candidates); turning on the spot is left to the
//! limiter. Beyond `reach` nothing is deflected: a driver who steers clearly
//! elsewhere gets that curve, limited, and so always overrules the deflection.

use crate::paths::PathSet;

use super::limiter::{LimitReason, Limited, SafetyLimiter};
use super::{non_negative, ControlError};

/// Parameters of the deflection.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Deflection {
    /// Largest change of the asked turn rate, as a share of the chair's ω_max [1]
    /// (0: no deflection, the limiter alone).
    pub reach: f64,
    /// Weight of a turn-rate difference against a speed difference, both as shares
    /// of the chair's limits [1].
    pub turn_weight: f64,
    /// Extra cost of deflecting to the other side than last time [1, a squared share].
    pub hysteresis: f64,
    /// How much the recognised plan's posterior lowers its cost [1], in [0, 1).
    pub posterior_weight: f64,
}

impl Default for Deflection {
    /// Up to 0.5 ω_max of change, turn and speed weighed alike, a hysteresis of 0.01
    /// (a tenth of the limits), and the recognised plan's cost down by up to half.
    fn default() -> Self {
        Self {
            reach: 0.5,
            turn_weight: 1.0,
            hysteresis: 0.01,
            posterior_weight: 0.5,
        }
    }
}

/// What the deflection remembers between ticks: the side it last deflected to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DeflectionState {
    /// −1 right of the driver's curve, +1 left, 0 not deflecting.
    pub side: i8,
}

impl Deflection {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), ControlError> {
        non_negative("reach", self.reach)?;
        non_negative("turn_weight", self.turn_weight)?;
        non_negative("hysteresis", self.hysteresis)?;
        if !(0.0..1.0).contains(&self.posterior_weight) {
            return Err(ControlError::BadParameter(crate::params::ParamError::new(
                "posterior_weight",
                self.posterior_weight,
                concat!("must be ", "in [0, 1)"),
            )));
        }
        Ok(())
    }

    /// Limits the command `asked` (v [m/s], ω [rad/s]) as the `limiter` does, and
    /// where the limiter would slow or stop it, deflects it to the nearest admissible
    /// curve (see the module). `limits` are the chair's (v_max, v_reverse_max,
    /// ω_max) [m/s, m/s, rad/s]; `posterior` (one probability per path, or empty)
    /// weighs the candidates by the recognition. `state` keeps the hysteresis.
    #[allow(clippy::too_many_arguments)]
    pub fn limit(
        &self,
        limiter: &SafetyLimiter,
        asked: [f64; 2],
        paths: &PathSet,
        free_time: &[f32],
        limits: [f64; 3],
        posterior: &[f64],
        state: &mut DeflectionState,
    ) -> Result<Limited, ControlError> {
        let plain = limiter.limit(asked, paths, free_time)?;
        let [v, w] = asked;
        if plain.reason == LimitReason::Free || v == 0.0 || self.reach <= 0.0 {
            state.side = 0;
            return Ok(plain);
        }
        self.validate()?;
        let [v_max, v_rev, w_max] = limits;
        let v_lim = if v > 0.0 { v_max } else { v_rev };
        if !(v_lim > 0.0 && w_max > 0.0) {
            return Ok(plain);
        }
        let use_posterior = posterior.len() == paths.len();
        let p_max = if use_posterior {
            posterior.iter().copied().fold(0.0, f64::max)
        } else {
            0.0
        };
        let (a, b) = (1.0 / (v_lim * v_lim), self.turn_weight / (w_max * w_max));
        let kappa_asked = w / v;
        let speed = v.abs();
        // The plain limiter's choice is a candidate too: the same curve, slowed.
        let cost_of = |c: [f64; 2]| a * (speed - c[0].abs()).powi(2) + b * (w - c[1]).powi(2);
        let mut best = (cost_of(plain.command), plain, 0i8);
        for (k, p) in paths.paths().iter().enumerate() {
            if p.v == 0.0 || p.v.signum() != v.signum() {
                continue;
            }
            // Along this curve: u = (±1, κ') per m/s of speed.
            let kp = p.omega / p.v.abs();
            let free = p.v.abs() * free_time[k] as f64;
            let mut top = limiter.largest_speed(free).min(speed);
            if kp != 0.0 {
                top = top.min(w_max / kp.abs());
            }
            if top <= 0.0 {
                continue;
            }
            // The nearest speed on the curve to the asked command, then clamped.
            let s = ((a * speed + b * w * kp) / (a + b * kp * kp)).clamp(0.0, top);
            let c = [p.v.signum() * s, kp * s];
            if (c[1] - w).abs() > self.reach * w_max {
                continue;
            }
            let side = if p.omega / p.v > kappa_asked {
                1
            } else if p.omega / p.v < kappa_asked {
                -1
            } else {
                0
            };
            let mut cost = cost_of(c);
            if state.side != 0 && side != 0 && side != state.side {
                cost += self.hysteresis;
            }
            if use_posterior && p_max > 0.0 {
                cost *= 1.0 - self.posterior_weight * posterior[k] / p_max;
            }
            if cost < best.0 {
                let reason = if side == 0 {
                    LimitReason::Slowed
                } else {
                    LimitReason::Deflected
                };
                let limited = Limited {
                    command: c,
                    path: Some(k),
                    free,
                    reason,
                };
                best = (cost, limited, side);
            }
        }
        let (_, mut out, side) = best;
        if out.command[0] == 0.0 && out.command[1] == 0.0 {
            out.reason = LimitReason::Blocked;
        }
        state.side = if out.reason == LimitReason::Deflected {
            side
        } else {
            0
        };
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: [f64; 3] = [1.0, 0.6, 1.0];

    /// `d`'s command for `asked` with the default limiter and [`LIMITS`].
    fn deflect(
        d: &Deflection,
        asked: [f64; 2],
        paths: &PathSet,
        ft: &[f32],
        posterior: &[f64],
        st: &mut DeflectionState,
    ) -> Limited {
        d.limit(
            &SafetyLimiter::default(),
            asked,
            paths,
            ft,
            LIMITS,
            posterior,
            st,
        )
        .unwrap()
    }

    /// Free times of a set whose straight-ahead curves (|ω/v| < 0.2) are blocked
    /// at `short` s, and every other curve free for its horizon.
    fn post_ahead(paths: &PathSet, short: f32) -> Vec<f32> {
        paths
            .paths()
            .iter()
            .map(|p| {
                if p.v > 0.0 && (p.omega / p.v).abs() < 0.2 {
                    short
                } else {
                    p.horizon as f32
                }
            })
            .collect()
    }

    #[test]
    fn a_blocked_curve_is_deflected_to_a_near_free_one_that_stops_in_time() {
        let paths = PathSet::paper_1000();
        let l = SafetyLimiter::default();
        let d = Deflection::default();
        let ft = post_ahead(&paths, 0.0);
        let mut st = DeflectionState::default();
        let plain = l.limit([0.6, 0.0], &paths, &ft).unwrap();
        assert_eq!(plain.reason, LimitReason::Blocked);
        let out = deflect(&d, [0.6, 0.0], &paths, &ft, &[], &mut st);
        assert_eq!(out.reason, LimitReason::Deflected);
        let [cv, cw] = out.command;
        assert!(cv > 0.2, "keeps going forward: {cv}");
        assert!(cw.abs() <= 0.5 + 1e-9, "within its reach: {cw}");
        assert!(l.stopping_distance(cv) <= out.free + 1e-9, "stops in time");
        let k = out.path.unwrap();
        let p = paths.paths()[k];
        assert!(
            (cw / cv - p.omega / p.v).abs() < 1e-9,
            "on its path's curve"
        );
        assert_eq!(st.side, cw.signum() as i8);
    }

    #[test]
    fn it_never_reverses_and_never_deflects_beyond_its_reach() {
        let paths = PathSet::paper_1000();
        let l = SafetyLimiter::default();
        let d = Deflection::default();
        // Everything forward blocked: it stops, it does not back up.
        let ft: Vec<f32> = paths
            .paths()
            .iter()
            .map(|p| if p.v > 0.0 { 0.0 } else { 4.0 })
            .collect();
        let mut st = DeflectionState::default();
        let out = deflect(&d, [0.8, 0.1], &paths, &ft, &[], &mut st);
        assert_eq!(out.command, [0.0, 0.0]);
        assert_eq!(out.reason, LimitReason::Blocked);
        // Only sharp curves free: it turns no more than its reach from the driver's
        // turn rate, slowing down to stay on such a curve.
        let ft: Vec<f32> = paths
            .paths()
            .iter()
            .map(|p| {
                if (p.omega / p.v).abs() > 1.5 {
                    4.0
                } else {
                    0.0
                }
            })
            .collect();
        for w in [0.0, 0.3, -0.3] {
            let out = deflect(&d, [0.8, w], &paths, &ft, &[], &mut st);
            assert!(
                (out.command[1] - w).abs() <= 0.5 + 1e-9,
                "{:?}",
                out.command
            );
            assert!(out.command[0] >= 0.0);
        }
        // Reach 0 is the limiter alone.
        let off = Deflection { reach: 0.0, ..d };
        let ft = post_ahead(&paths, 0.05);
        let a = deflect(&off, [0.6, 0.0], &paths, &ft, &[], &mut st);
        assert_eq!(a, l.limit([0.6, 0.0], &paths, &ft).unwrap());
    }

    #[test]
    fn hysteresis_keeps_the_side_and_a_clear_steer_overrules_it() {
        let paths = PathSet::paper_1000();
        let d = Deflection::default();
        let ft = post_ahead(&paths, 0.05);
        // Symmetric: left and right cost the same, so the side taken last wins.
        for side in [-1i8, 1] {
            let mut st = DeflectionState { side };
            let out = deflect(&d, [0.6, 0.0], &paths, &ft, &[], &mut st);
            assert_eq!(out.command[1].signum() as i8, side);
        }
        // Steering clearly right overrules a deflection that went left.
        let mut st = DeflectionState { side: 1 };
        let out = deflect(&d, [0.6, -0.3], &paths, &ft, &[], &mut st);
        assert!(out.command[1] < 0.0, "{:?}", out.command);
    }

    #[test]
    fn a_free_command_passes_and_bad_input_is_refused() {
        let paths = PathSet::paper_1000();
        let l = SafetyLimiter::default();
        let d = Deflection::default();
        let ft = vec![4.0f32; paths.len()];
        let mut st = DeflectionState { side: 1 };
        let out = deflect(&d, [0.5, 0.2], &paths, &ft, &[], &mut st);
        assert_eq!(out, l.limit([0.5, 0.2], &paths, &ft).unwrap());
        assert_eq!(st.side, 0);
        assert!(d
            .limit(&l, [f64::NAN, 0.0], &paths, &ft, LIMITS, &[], &mut st)
            .is_err());
        let bad = Deflection {
            posterior_weight: 1.0,
            ..d
        };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn the_posterior_leans_the_choice_toward_the_recognised_plan() {
        let paths = PathSet::paper_1000();
        let d = Deflection::default();
        let ft = post_ahead(&paths, 0.05);
        let mut st = DeflectionState::default();
        let base = deflect(&d, [0.6, 0.0], &paths, &ft, &[], &mut st);
        // The recognition is sure of a plan on the other side.
        let other = paths
            .paths()
            .iter()
            .position(|p| {
                p.v > 0.5 && (p.omega / p.v).signum() == -base.command[1].signum() && {
                    let k = (p.omega / p.v).abs();
                    k > 0.25 && k < 0.6
                }
            })
            .unwrap();
        let mut post = vec![1e-6; paths.len()];
        post[other] = 1.0;
        let mut st = DeflectionState::default();
        let out = deflect(&d, [0.6, 0.0], &paths, &ft, &post, &mut st);
        assert_eq!(out.command[1].signum(), -base.command[1].signum());
    }
}
