//! Haptic guidance from the collision-free paths (paper section IV, ref. [15]).
//!
//! The environment is encoded as the set of circular paths with their
//! collision-free lengths. Each path sits at the joystick deflection that commands
//! it; its freedom is `min(free length / free_length, 1)` in [0, 1]. Over the
//! joystick's workspace the freedom is spread by a Gaussian kernel of width
//! `spread` [deflection], giving a smooth field F(d) in [0, 1]. The motor force is
//! an adaptive impedance from that field, −∇U of the potential
//! U(d) = ½ · resist · (1 − F(d)) · |d|² − bend · F(d) [N · unit deflection]:
//!
//! * resistance: a spring toward the centre of stiffness `resist · (1 − F(d))` —
//!   toward short paths the stick resists more, so the chair slows down. Its force
//!   is −resist · (1 − F) · d plus ½ · resist · |d|² · ∇F, the pull toward where
//!   the spring's energy is lower;
//! * bending: a pull of `bend` along the field's gradient — toward longer free paths.
//!
//! A gradient does no work around a closed loop, so the motor cannot pump energy
//! into the stick. The spring's −resist · (1 − F) · d alone could: it pushes the
//! stick in harder on the blocked side than it resists it going out on the free
//! side, and drove the stick around its target against a hand that outpushed it.
//!
//! Where the assistance deflects the command ([`super::Deflection`]), the stick also
//! follows it: a spring of stiffness `follow` pulls the hand toward the deflection that
//! commands the deflected curve ([`HapticGuidance::follow_force`]), so that the hand
//! feels the way the chair is steered and the stick and the chair agree. That spring's
//! target moves with the scene, so it is not a gradient; the stick's damping and the
//! clip bound it.
//!
//! The force is clipped to `max_force`, so that a bounded hand force always
//! overrules it: the driver keeps control. (Where the clip acts the field is no
//! longer exactly a gradient; the stick's damping takes up the difference.)

use crate::paths::PathSet;

use super::{check_free_time, non_negative, positive, ControlError, JoystickMap};

/// Parameters of the haptic guidance.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HapticGuidance {
    /// Free length at which a path counts as fully free [m].
    pub free_length: f64,
    /// Width of the kernel that spreads each path's freedom [deflection, 1].
    pub spread: f64,
    /// Extra centring stiffness where no path is free [N per unit deflection].
    pub resist: f64,
    /// Pull along the freedom's gradient [N per unit of freedom per unit deflection].
    pub bend: f64,
    /// Largest guidance force [N]: what the driver's hand must beat to overrule it.
    pub max_force: f64,
    /// Stiffness of the pull toward the deflected command's deflection [N per unit
    /// deflection] (0: no pull).
    pub follow: f64,
}

impl Default for HapticGuidance {
    /// Paths free for 2 m count as free; spread 0.1; up to 2 N of resistance at full
    /// deflection, 0.2 N of pull per unit gradient, 2 N per unit deflection toward
    /// the deflected command; at most 2.5 N.
    fn default() -> Self {
        Self {
            free_length: 2.0,
            spread: 0.1,
            resist: 2.0,
            bend: 0.2,
            max_force: 2.5,
            follow: 2.0,
        }
    }
}

/// The guidance at one deflection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuidanceForce {
    /// Motor force [N] per axis (forward, turn), clipped to `max_force`.
    pub force: [f64; 2],
    /// The freedom field F at the deflection [1].
    pub freedom: f64,
    /// Its gradient [1 per unit deflection].
    pub gradient: [f64; 2],
}

impl HapticGuidance {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), ControlError> {
        positive("free_length", self.free_length)?;
        positive("spread", self.spread)?;
        non_negative("resist", self.resist)?;
        non_negative("bend", self.bend)?;
        non_negative("follow", self.follow)?;
        non_negative("max_force", self.max_force)
    }

    /// Each path's place on the joystick [deflection] and its freedom [1], from the
    /// collision-free times `free_time` [s] (path order); spot turns' free length is
    /// taken at the footprint's reach `reach` [m] per radian.
    pub fn encode(
        &self,
        paths: &PathSet,
        free_time: &[f32],
        map: &JoystickMap,
        reach: f64,
    ) -> Result<Vec<([f64; 2], f64)>, ControlError> {
        let mut out = Vec::with_capacity(paths.len());
        self.encode_into(paths, free_time, map, reach, &mut out)?;
        Ok(out)
    }

    /// As [`HapticGuidance::encode`], into `out` (replaced; its allocation reused, for
    /// a control loop).
    pub fn encode_into(
        &self,
        paths: &PathSet,
        free_time: &[f32],
        map: &JoystickMap,
        reach: f64,
        out: &mut Vec<([f64; 2], f64)>,
    ) -> Result<(), ControlError> {
        self.validate()?;
        check_free_time(paths, free_time)?;
        out.clear();
        out.extend(paths.paths().iter().zip(free_time).map(|(p, &tf)| {
            let tf = tf as f64;
            let length = if p.v != 0.0 {
                p.v.abs() * tf
            } else {
                p.omega.abs() * tf * reach
            };
            let d = p.deflection([map.v_max, map.v_reverse_max, map.omega_max]);
            (
                [d[0].clamp(-1.0, 1.0), d[1].clamp(-1.0, 1.0)],
                (length / self.free_length).min(1.0),
            )
        }));
        Ok(())
    }

    /// The guidance force at `deflection` [1] over an encoding (see
    /// [`HapticGuidance::encode`]).
    pub fn force(&self, deflection: [f64; 2], encoding: &[([f64; 2], f64)]) -> GuidanceForce {
        let s2 = self.spread * self.spread;
        let (mut w_sum, mut f_sum, mut g) = (0.0, 0.0, [0.0f64; 2]);
        let mut wf_d = [0.0f64; 2];
        let mut w_d = [0.0f64; 2];
        for &(d, free) in encoding {
            let (dx, dy) = (d[0] - deflection[0], d[1] - deflection[1]);
            let w = (-0.5 * (dx * dx + dy * dy) / s2).exp();
            w_sum += w;
            f_sum += w * free;
            wf_d[0] += w * free * dx;
            wf_d[1] += w * free * dy;
            w_d[0] += w * dx;
            w_d[1] += w * dy;
        }
        if w_sum < 1e-300 {
            // No path near this deflection: nothing is known there, resist fully.
            let f = self.clip([-self.resist * deflection[0], -self.resist * deflection[1]]);
            return GuidanceForce {
                force: f,
                freedom: 0.0,
                gradient: [0.0, 0.0],
            };
        }
        let freedom = f_sum / w_sum;
        // ∇F = Σ w (free − F) (d_k − d) / σ² / Σ w.
        for a in 0..2 {
            g[a] = (wf_d[a] - freedom * w_d[a]) / (s2 * w_sum);
        }
        // −∇U: the spring toward the centre and the pull along ∇F, of `bend` plus
        // the spring's energy per unit of freedom.
        let k = self.resist * (1.0 - freedom);
        let r2 = deflection[0] * deflection[0] + deflection[1] * deflection[1];
        let pull = self.bend + 0.5 * self.resist * r2;
        let force = self.clip([
            -k * deflection[0] + pull * g[0],
            -k * deflection[1] + pull * g[1],
        ]);
        GuidanceForce {
            force,
            freedom,
            gradient: g,
        }
    }

    /// The guidance `force` [N] at the stick's `deflection` [1] with the pull toward
    /// `target` [1], the deflection that commands the deflected curve (None: not
    /// deflected, `force` stands), clipped to `max_force` as a whole.
    pub fn follow_force(
        &self,
        force: [f64; 2],
        deflection: [f64; 2],
        target: Option<[f64; 2]>,
    ) -> [f64; 2] {
        match target {
            Some(t) if self.follow > 0.0 => self.clip([
                force[0] + self.follow * (t[0] - deflection[0]),
                force[1] + self.follow * (t[1] - deflection[1]),
            ]),
            _ => force,
        }
    }

    fn clip(&self, f: [f64; 2]) -> [f64; 2] {
        let m = f[0].hypot(f[1]);
        if m > self.max_force {
            [f[0] * self.max_force / m, f[1] * self.max_force / m]
        } else {
            f
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn encoding(free_ahead: f32) -> (PathSet, Vec<([f64; 2], f64)>) {
        let paths = PathSet::paper_1000();
        // Straight ahead (|ω| < 0.2, forward) free for `free_ahead` s, all else 4 s.
        let free: Vec<f32> = paths
            .paths()
            .iter()
            .map(|p| {
                if p.v > 0.0 && p.omega.abs() < 0.2 {
                    free_ahead
                } else {
                    4.0
                }
            })
            .collect();
        let g = HapticGuidance::default();
        let e = g
            .encode(&paths, &free, &JoystickMap::default(), 0.6)
            .unwrap();
        (paths, e)
    }

    #[test]
    fn it_resists_toward_short_paths_and_bends_toward_free_ones() {
        let g = HapticGuidance::default();
        let (_, open) = encoding(4.0);
        let (_, wall) = encoding(0.3);
        let d = [0.6, 0.0];
        let a = g.force(d, &open);
        let b = g.force(d, &wall);
        assert!(
            a.freedom > 0.95 && b.freedom < 0.5,
            "{} {}",
            a.freedom,
            b.freedom
        );
        assert!(
            b.force[0] < a.force[0] - 0.3,
            "pushes back more toward the wall"
        );
        // Slightly left of straight ahead: the pull is further left, to free paths.
        let c = g.force([0.6, 0.1], &wall);
        assert!(
            c.force[1] > 0.0,
            "bends toward the free side: {:?}",
            c.force
        );
        assert!(g.force([0.6, -0.1], &wall).force[1] < 0.0);
    }

    #[test]
    fn unclipped_it_does_no_work_around_a_closed_loop() {
        // Stiff resistance, a strong pull, and a loop across the blocked band's edge.
        let g = HapticGuidance {
            resist: 4.0,
            bend: 0.5,
            max_force: 1e9,
            ..Default::default()
        };
        let (_, wall) = encoding(0.3);
        let (c, r, n) = ([0.6, 0.15], 0.2, 4000);
        let (mut work, mut scale) = (0.0, 0.0);
        for i in 0..n {
            // Midpoint rule on the circle, counter-clockwise.
            let a = std::f64::consts::TAU * (i as f64 + 0.5) / n as f64;
            let f = g
                .force([c[0] + r * a.cos(), c[1] + r * a.sin()], &wall)
                .force;
            let dl = std::f64::consts::TAU * r / n as f64;
            work += (-f[0] * a.sin() + f[1] * a.cos()) * dl;
            scale += f[0].hypot(f[1]) * dl;
        }
        assert!(scale > 0.1, "{scale}");
        assert!(work.abs() < 1e-6 * scale, "{work} of {scale}");
    }

    #[test]
    fn the_pull_toward_the_deflected_command_is_a_clipped_spring() {
        let g = HapticGuidance::default();
        let d = [0.8, 0.0];
        let base = [-0.3, 0.05];
        assert_eq!(g.follow_force(base, d, None), base);
        let f = g.follow_force(base, d, Some([0.6, 0.3]));
        assert!((f[0] - (base[0] - 0.2 * g.follow)).abs() < 1e-12, "{f:?}");
        assert!((f[1] - (base[1] + 0.3 * g.follow)).abs() < 1e-12, "{f:?}");
        let far = g.follow_force(base, d, Some([-1.0, 1.0]));
        assert!(far[0].hypot(far[1]) <= g.max_force + 1e-12, "{far:?}");
        let off = HapticGuidance { follow: 0.0, ..g };
        assert_eq!(off.follow_force(base, d, Some([0.6, 0.3])), base);
        assert!(HapticGuidance { follow: -1.0, ..g }.validate().is_err());
    }

    #[test]
    fn the_force_is_bounded_and_bad_input_refused() {
        let g = HapticGuidance {
            resist: 100.0,
            bend: 100.0,
            ..Default::default()
        };
        let (paths, wall) = encoding(0.0);
        for d in [[1.0, 0.0], [0.5, 0.5], [-0.7, 0.2], [0.0, 0.0]] {
            let f = g.force(d, &wall).force;
            assert!(f[0].hypot(f[1]) <= g.max_force + 1e-12);
        }
        assert!(g
            .encode(&paths, &[1.0; 3], &JoystickMap::default(), 0.6)
            .is_err());
        assert!(HapticGuidance { spread: 0.0, ..g }.validate().is_err());
    }
}
