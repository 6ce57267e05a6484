//! The haptic joystick: a 2-DOF mass-spring-damper stick with a motor, and the map
//! from its deflection to a command.
//!
//! Axis 0 is forward (push = positive), axis 1 is turn (left = positive), both in the
//! stick's tip coordinates [m]. The stick's tip has an effective mass, a centring
//! spring and a damper; the driver's hand and the assistance's motor push it; a
//! circular gate of radius `travel` stops it. Deflection = tip position / travel.

use super::{non_negative, positive, ControlError};

/// Physical parameters of the haptic joystick.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JoystickParams {
    /// Effective mass of stick and hand interface at the tip [kg].
    pub mass: f64,
    /// Centring spring [N/m].
    pub stiffness: f64,
    /// Viscous damping [N·s/m].
    pub damping: f64,
    /// Radius of the gate: the tip's largest excursion [m].
    pub travel: f64,
    /// Largest motor force per axis [N].
    pub motor_limit: f64,
    /// Longest integration step [s]: longer ticks are split (1 ms = the haptic loop).
    pub max_step: f64,
}

impl Default for JoystickParams {
    /// A compact wheelchair joystick with a 1 kHz haptic motor: 20 mm travel, 2 N of
    /// centring force at full deflection, 3 N of motor force.
    fn default() -> Self {
        Self {
            mass: 0.05,
            stiffness: 100.0,
            damping: 2.0,
            travel: 0.02,
            motor_limit: 3.0,
            max_step: 1e-3,
        }
    }
}

impl JoystickParams {
    /// Checks the parameters; the integration is stable for them at `max_step`, which
    /// is from 10 µs to 10 ms [s].
    pub fn validate(&self) -> Result<(), ControlError> {
        positive("mass", self.mass)?;
        non_negative("stiffness", self.stiffness)?;
        non_negative("damping", self.damping)?;
        positive("travel", self.travel)?;
        non_negative("motor_limit", self.motor_limit)?;
        // Finer steps than 10 µs would cost a tick thousands of sub-steps.
        crate::params::within("max_step", self.max_step, 1e-5, 0.01, "s")?;
        // Semi-implicit Euler is stable for ω_n·h < 2 and damping·h/mass < 2; kept
        // below 1, and named by the parameter that breaks it.
        let h = self.max_step;
        let stiff = self.mass / (h * h);
        if self.stiffness >= stiff {
            return Err(ControlError::BadParameter(crate::params::ParamError::new(
                "stiffness",
                self.stiffness,
                format!("must be below mass / max_step² ({stiff} N/m) for stable sub-steps"),
            )));
        }
        let damp = self.mass / h;
        if self.damping >= damp {
            return Err(ControlError::BadParameter(crate::params::ParamError::new(
                "damping",
                self.damping,
                format!("must be below mass / max_step ({damp} N·s/m) for stable sub-steps"),
            )));
        }
        Ok(())
    }

    /// Hand force that holds the stick at `deflection` against the spring [N].
    pub fn holding_force(&self, deflection: [f64; 2]) -> [f64; 2] {
        [
            self.stiffness * self.travel * deflection[0],
            self.stiffness * self.travel * deflection[1],
        ]
    }
}

/// The joystick's state, stepped by the forces on it.
#[derive(Debug, Clone, PartialEq)]
pub struct Joystick {
    params: JoystickParams,
    /// Tip position [m].
    pos: [f64; 2],
    /// Tip velocity [m/s].
    vel: [f64; 2],
}

impl Joystick {
    /// A joystick at rest in the centre.
    pub fn new(params: JoystickParams) -> Result<Self, ControlError> {
        params.validate()?;
        Ok(Self {
            params,
            pos: [0.0; 2],
            vel: [0.0; 2],
        })
    }

    /// Its parameters.
    pub fn params(&self) -> &JoystickParams {
        &self.params
    }

    /// Deflection [1] per axis, inside the unit disc.
    pub fn deflection(&self) -> [f64; 2] {
        [
            self.pos[0] / self.params.travel,
            self.pos[1] / self.params.travel,
        ]
    }

    /// Tip velocity [m/s].
    pub fn velocity(&self) -> [f64; 2] {
        self.vel
    }

    /// Advances `dt` [s] under the driver's hand force and the motor force [N] (the
    /// motor's clipped to its limit per axis), in steps of at most `max_step`.
    /// Returns the motor force applied [N]. NaN or infinite forces are refused and
    /// change nothing.
    pub fn step(
        &mut self,
        dt: f64,
        hand: [f64; 2],
        motor: [f64; 2],
    ) -> Result<[f64; 2], ControlError> {
        let held = Hand {
            aim: [0.0; 2],
            feedforward: hand,
            stiffness: 0.0,
            damping: 0.0,
        };
        self.step_held(dt, &held, motor).map(|s| s.motor)
    }

    /// Advances `dt` [s] with the driver's hand holding the stick (an impedance about
    /// its aim, acting every sub-step) and the motor force [N] (clipped per axis).
    /// Refuses NaN or infinite inputs, and a hand so stiff that the sub-steps would
    /// be unstable, changing nothing.
    pub fn step_held(
        &mut self,
        dt: f64,
        hand: &Hand,
        motor: [f64; 2],
    ) -> Result<HeldStep, ControlError> {
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(ControlError::BadParameter(crate::params::ParamError::new(
                "dt",
                dt,
                concat!("must be ", "finite and ≥ 0 s"),
            )));
        }
        for (what, f) in [
            ("hand force", hand.feedforward),
            ("motor force", motor),
            ("hand aim", hand.aim),
        ] {
            if !f.iter().all(|x| x.is_finite()) {
                return Err(ControlError::NotFinite { what, value: f });
            }
        }
        hand.validate(&self.params)?;
        let p = self.params;
        let lim = p.motor_limit;
        let motor = [motor[0].clamp(-lim, lim), motor[1].clamp(-lim, lim)];
        let n = (dt / p.max_step).ceil().max(1.0) as usize;
        let h = dt / n as f64;
        let aim = [hand.aim[0] * p.travel, hand.aim[1] * p.travel];
        let mut effort = 0.0;
        for _ in 0..n {
            let mut f_hand = [0.0; 2];
            for a in 0..2 {
                f_hand[a] = hand.feedforward[a] + hand.stiffness * (aim[a] - self.pos[a])
                    - hand.damping * self.vel[a];
                let f = f_hand[a] + motor[a] - p.stiffness * self.pos[a] - p.damping * self.vel[a];
                self.vel[a] += f / p.mass * h;
                self.pos[a] += self.vel[a] * h;
            }
            effort += f_hand[0].hypot(f_hand[1]);
            // The gate: a circular end stop that takes the outward velocity.
            let r = self.pos[0].hypot(self.pos[1]);
            if r > p.travel {
                let (ux, uy) = (self.pos[0] / r, self.pos[1] / r);
                self.pos = [ux * p.travel, uy * p.travel];
                let out = self.vel[0] * ux + self.vel[1] * uy;
                if out > 0.0 {
                    self.vel = [self.vel[0] - out * ux, self.vel[1] - out * uy];
                }
            }
        }
        Ok(HeldStep {
            motor,
            hand_force: effort / n as f64,
        })
    }
}

/// The driver's hand on the stick: a feed-forward force plus a spring and damper
/// about where it aims (the arm's impedance, stiffer when it co-contracts).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hand {
    /// Where the hand aims the stick [deflection, 1].
    pub aim: [f64; 2],
    /// Feed-forward force [N] (e.g. what holds the aim against the centring spring).
    pub feedforward: [f64; 2],
    /// Stiffness about the aim [N/m] at the tip.
    pub stiffness: f64,
    /// Damping [N·s/m] at the tip.
    pub damping: f64,
}

impl Hand {
    /// The hand that holds `aim` [1] against the stick's centring spring, with this
    /// stiffness [N/m] and damping [N·s/m] about it.
    pub fn holding(params: &JoystickParams, aim: [f64; 2], stiffness: f64, damping: f64) -> Self {
        Self {
            aim,
            feedforward: params.holding_force(aim),
            stiffness,
            damping,
        }
    }

    /// Checks the impedance against the stick: stable sub-steps (as
    /// [`JoystickParams::validate`], with the hand's spring and damper added).
    pub fn validate(&self, params: &JoystickParams) -> Result<(), ControlError> {
        non_negative("hand stiffness", self.stiffness)?;
        non_negative("hand damping", self.damping)?;
        let wn = ((params.stiffness + self.stiffness) / params.mass).sqrt();
        if wn * params.max_step >= 1.0 {
            return Err(ControlError::BadParameter(crate::params::ParamError::new(
                "hand stiffness",
                self.stiffness,
                "must be soft enough for stable sub-steps with the stick's stiffness, mass and max_step [N/m]",
            )));
        }
        if (params.damping + self.damping) * params.max_step / params.mass >= 1.0 {
            return Err(ControlError::BadParameter(crate::params::ParamError::new(
                "hand damping",
                self.damping,
                "must be light enough for stable sub-steps with the stick's damping, mass and max_step [N·s/m]",
            )));
        }
        Ok(())
    }
}

/// What a held step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldStep {
    /// The motor force applied [N] (after its limit).
    pub motor: [f64; 2],
    /// Mean magnitude of the hand's force over the step [N]: the driver's effort.
    pub hand_force: f64,
}

/// The map from deflection to the command (v [m/s], ω [rad/s]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JoystickMap {
    /// Radial dead zone [deflection, 1]: inside it the command is zero.
    pub dead_zone: f64,
    /// Shape: command ∝ (deflection beyond the dead zone, rescaled to [0, 1]) to this
    /// power [1] (1 = linear, 2 = fine control near the centre).
    pub exponent: f64,
    /// Speed at full forward deflection [m/s].
    pub v_max: f64,
    /// Speed at full backward deflection [m/s].
    pub v_reverse_max: f64,
    /// Turn rate at full turn deflection [rad/s].
    pub omega_max: f64,
}

impl Default for JoystickMap {
    /// 5 % dead zone, linear, the default chair's limits (1 m/s, 0.6 m/s, 1 rad/s).
    fn default() -> Self {
        Self {
            dead_zone: 0.05,
            exponent: 1.0,
            v_max: 1.0,
            v_reverse_max: 0.6,
            omega_max: 1.0,
        }
    }
}

impl JoystickMap {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), ControlError> {
        if !(0.0..1.0).contains(&self.dead_zone) {
            return Err(ControlError::BadParameter(crate::params::ParamError::new(
                "dead_zone",
                self.dead_zone,
                concat!("must be ", "in [0, 1)"),
            )));
        }
        positive("exponent", self.exponent)?;
        positive("v_max", self.v_max)?;
        positive("v_reverse_max", self.v_reverse_max)?;
        positive("omega_max", self.omega_max)
    }

    /// The command of a deflection [1] (clipped to the unit disc): (v [m/s], ω
    /// [rad/s]). NaN deflections are refused.
    pub fn command(&self, deflection: [f64; 2]) -> Result<[f64; 2], ControlError> {
        if !deflection.iter().all(|x| x.is_finite()) {
            return Err(ControlError::NotFinite {
                what: "deflection",
                value: deflection,
            });
        }
        let r = deflection[0].hypot(deflection[1]);
        if r <= self.dead_zone {
            return Ok([0.0, 0.0]);
        }
        // Radial shaping keeps the direction of the stick.
        let m = ((r.min(1.0) - self.dead_zone) / (1.0 - self.dead_zone)).powf(self.exponent);
        let (f, t) = (deflection[0] / r * m, deflection[1] / r * m);
        let v = if f >= 0.0 {
            f * self.v_max
        } else {
            f * self.v_reverse_max
        };
        Ok([v, t * self.omega_max])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_hand_force_settles_at_its_spring_deflection() {
        let p = JoystickParams::default();
        let mut j = Joystick::new(p).unwrap();
        let hand = p.holding_force([0.5, -0.25]);
        for _ in 0..2000 {
            j.step(1e-3, hand, [0.0; 2]).unwrap();
        }
        let d = j.deflection();
        assert!(
            (d[0] - 0.5).abs() < 1e-6 && (d[1] + 0.25).abs() < 1e-6,
            "{d:?}"
        );
        // Let go: back to the centre.
        for _ in 0..2000 {
            j.step(1e-3, [0.0; 2], [0.0; 2]).unwrap();
        }
        assert!(j.deflection().iter().all(|x| x.abs() < 1e-6));
    }

    #[test]
    fn the_gate_stops_the_stick_and_long_ticks_are_split() {
        let p = JoystickParams::default();
        let mut a = Joystick::new(p).unwrap();
        let mut b = Joystick::new(p).unwrap();
        let push = [10.0, 10.0];
        a.step(0.01, push, [0.0; 2]).unwrap();
        for _ in 0..10 {
            b.step(1e-3, push, [0.0; 2]).unwrap();
        }
        assert_eq!(a, b);
        for _ in 0..100 {
            a.step(1e-3, push, [0.0; 2]).unwrap();
        }
        let d = a.deflection();
        assert!((d[0].hypot(d[1]) - 1.0).abs() < 1e-9);
        assert!(a.step(0.01, [f64::NAN, 0.0], [0.0; 2]).is_err());
        assert_eq!(a.deflection(), d, "a refused step changes nothing");
        let m = a.step(1e-3, [0.0; 2], [50.0, -50.0]).unwrap();
        assert_eq!(m, [p.motor_limit, -p.motor_limit]);
    }

    #[test]
    fn a_held_stick_yields_to_the_motor_by_the_hands_stiffness() {
        let p = JoystickParams::default();
        let mut j = Joystick::new(p).unwrap();
        let (k, push) = (300.0, [0.0, 1.0]);
        let hand = Hand::holding(&p, [0.5, 0.0], k, 2.0);
        let mut last = HeldStep {
            motor: [0.0; 2],
            hand_force: 0.0,
        };
        for _ in 0..300 {
            last = j.step_held(1e-2, &hand, push).unwrap();
        }
        // Springs in parallel: the motor's 1 N moves the stick 1 / ((100 + 300) N/m).
        let d = j.deflection();
        let want = 1.0 / ((p.stiffness + k) * p.travel);
        assert!((d[0] - 0.5).abs() < 1e-6, "{d:?}");
        assert!((d[1] - want).abs() < 1e-6, "{d:?} vs {want}");
        // The hand then pushes back with the spring's share, on top of holding 0.5.
        let f = (p.holding_force([0.5, 0.0])[0]).hypot(k * want * p.travel);
        assert!(
            (last.hand_force - f).abs() < 1e-6,
            "{} vs {f}",
            last.hand_force
        );
        let stiff = Hand::holding(&p, [0.5, 0.0], 1e6, 0.0);
        assert!(j.step_held(1e-2, &stiff, push).is_err());
        let nan = Hand::holding(&p, [f64::NAN, 0.0], k, 0.0);
        assert!(j.step_held(1e-2, &nan, push).is_err());
        assert_eq!(j.deflection(), d, "a refused step changes nothing");
    }

    #[test]
    fn unstable_parameters_are_refused() {
        let p = JoystickParams {
            max_step: 0.1,
            ..Default::default()
        };
        assert!(Joystick::new(p).is_err());
        assert!(JoystickParams {
            mass: 0.0,
            ..Default::default()
        }
        .validate()
        .is_err());
    }

    #[test]
    fn the_map_has_a_dead_zone_keeps_direction_and_reaches_the_limits() {
        let m = JoystickMap::default();
        assert_eq!(m.command([0.03, 0.02]).unwrap(), [0.0, 0.0]);
        assert_eq!(m.command([1.0, 0.0]).unwrap(), [1.0, 0.0]);
        assert_eq!(m.command([-1.0, 0.0]).unwrap(), [-0.6, 0.0]);
        assert_eq!(m.command([0.0, 1.0]).unwrap(), [0.0, 1.0]);
        let c = m.command([0.3, 0.3]).unwrap();
        assert!((c[0] - c[1]).abs() < 1e-12 && c[0] > 0.0);
        let sq = JoystickMap { exponent: 2.0, ..m };
        assert!(sq.command([0.5, 0.0]).unwrap()[0] < m.command([0.5, 0.0]).unwrap()[0]);
        assert!(m.command([f64::NAN, 0.0]).is_err());
        assert!(JoystickMap {
            dead_zone: 1.0,
            ..m
        }
        .validate()
        .is_err());
    }
}
