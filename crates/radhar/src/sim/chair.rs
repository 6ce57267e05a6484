//! The front-wheel-drive powered wheelchair: limits, motor response and exact
//! integration of its motion.

use crate::geometry::Pose2;
use crate::params::{up_to, within, Checked};

/// Limits and motor response of the chair.
///
/// Defaults: the paper's velocity range (|v| ≤ 1 m/s, |ω| ≤ 1 rad/s; 3.6 km/h is a
/// typical indoor setting, most chairs are programmable to 6 km/h); accelerations
/// and the motor time constant are typical of programmable powered-chair
/// controllers (accelerations of 0.5–1 m/s², braking up to about 1.5 m/s²). They
/// are settable: fit them to the chair you simulate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ChairParams {
    /// Largest forward speed [m/s].
    pub v_max: f64,
    /// Largest backward speed [m/s] (positive number).
    pub v_reverse_max: f64,
    /// Largest turn rate [rad/s].
    pub omega_max: f64,
    /// Largest speed-up [m/s²].
    pub accel: f64,
    /// Largest braking deceleration [m/s²].
    pub decel: f64,
    /// Largest angular acceleration [rad/s²].
    pub alpha: f64,
    /// First-order time constant of the motors' response to a command [s].
    pub motor_tau: f64,
}

impl Default for ChairParams {
    fn default() -> Self {
        Self {
            v_max: 1.0,
            v_reverse_max: 0.6,
            omega_max: 1.0,
            accel: 0.8,
            decel: 1.2,
            alpha: 2.0,
            motor_tau: 0.15,
        }
    }
}

impl ChairParams {
    /// Checks every field: speeds in (0, 10] m/s and rad/s, accelerations in
    /// (0, 100] m/s² and rad/s², the motor time constant in [0, 10] s (0: the motors
    /// follow at once). Beyond those no powered chair drives, and a reversed range
    /// (a negative top speed) would make the clamp of a command meaningless.
    pub fn validate(&self) -> Checked {
        up_to("v_max", self.v_max, 10.0, "m/s")?;
        up_to("v_reverse_max", self.v_reverse_max, 10.0, "m/s")?;
        up_to("omega_max", self.omega_max, 10.0, "rad/s")?;
        up_to("accel", self.accel, 100.0, "m/s²")?;
        up_to("decel", self.decel, 100.0, "m/s²")?;
        up_to("alpha", self.alpha, 100.0, "rad/s²")?;
        within("motor_tau", self.motor_tau, 0.0, 10.0, "s")
    }

    /// Where the chair goes when it holds `command` (v [m/s], ω [rad/s]) from speed
    /// `v0` [m/s] and turn rate `w0` [rad/s], stepped as the simulator steps it
    /// ([`ChairState::advance`], ticks of `dt` [s]): its pose [m, m, rad] in the
    /// robot frame it started in, after each of `ticks` (ascending tick counts), into
    /// `out` (replaced). What a calibration fit compares a log's motion with.
    pub fn response(
        &self,
        command: [f64; 2],
        v0: f64,
        w0: f64,
        dt: f64,
        ticks: &[usize],
        out: &mut Vec<Pose2>,
    ) {
        out.clear();
        let mut s = ChairState {
            v: v0,
            omega: w0,
            ..ChairState::default()
        };
        let mut n = 0;
        for &k in ticks {
            while n < k {
                s.advance(self, command[0], command[1], dt);
                n += 1;
            }
            out.push(s.pose);
        }
    }

    /// Distance [m] to stop from speed `v` [m/s] at full braking.
    pub fn stopping_distance(&self, v: f64) -> f64 {
        v * v / (2.0 * self.decel) + v.abs() * self.motor_tau
    }
}

/// The chair's true state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChairState {
    /// Pose of the drive-axle midpoint in the world [m, m, rad].
    pub pose: Pose2,
    /// Forward speed [m/s].
    pub v: f64,
    /// Turn rate [rad/s].
    pub omega: f64,
    /// Acceleration over the last tick [m/s²].
    pub accel: f64,
}

impl ChairState {
    /// Advances by `dt` [s] under command (`v_cmd` [m/s], `omega_cmd` [rad/s]): the
    /// motors follow the (clamped) command with a first-order response bounded by the
    /// acceleration limits; the new velocities are then held over the tick and the
    /// pose integrated exactly (a circular arc). A non-finite command is a bug of the
    /// caller; it is treated as a stop command.
    pub fn advance(&mut self, p: &ChairParams, v_cmd: f64, omega_cmd: f64, dt: f64) {
        let (v_cmd, omega_cmd) = if v_cmd.is_finite() && omega_cmd.is_finite() {
            (v_cmd, omega_cmd)
        } else {
            (0.0, 0.0)
        };
        let vt = v_cmd.clamp(-p.v_reverse_max, p.v_max);
        let wt = omega_cmd.clamp(-p.omega_max, p.omega_max);
        let k = 1.0 - (-dt / p.motor_tau.max(1e-9)).exp();
        let dv = (vt - self.v) * k;
        // Speeding up (away from 0) uses accel; slowing down uses decel.
        let lim = if (self.v + dv).abs() > self.v.abs() {
            p.accel
        } else {
            p.decel
        } * dt;
        let dv = dv.clamp(-lim, lim);
        let dw = ((wt - self.omega) * k).clamp(-p.alpha * dt, p.alpha * dt);
        let v_old = self.v;
        self.v += dv;
        self.omega += dw;
        self.accel = (self.v - v_old) / dt;
        let step = Pose2::after_arc(self.v, self.omega, dt);
        self.pose = self.pose.compose(&step);
        self.pose.theta = wrap(self.pose.theta);
    }
}

/// An angle wrapped into (−π, π] [rad].
pub fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a - t * ((a + std::f64::consts::PI) / t).floor();
    if w <= -std::f64::consts::PI {
        w + t
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn follows_a_command_within_limits() {
        let p = ChairParams::default();
        let mut s = ChairState::default();
        for _ in 0..500 {
            let before = s.v;
            s.advance(&p, 2.0, 0.0, 0.01);
            assert!(s.v - before <= p.accel * 0.01 + 1e-12);
        }
        assert!((s.v - p.v_max).abs() < 1e-6, "clamped to v_max");
        assert!(s.pose.y.abs() < 1e-12 && s.pose.x > 3.0);
        s.advance(&p, f64::NAN, 0.0, 0.01);
        assert!(s.v < p.v_max, "NaN brakes");
    }

    #[test]
    fn response_is_the_stepped_chair() {
        let p = ChairParams::default();
        let mut out = Vec::new();
        p.response([0.8, 0.3], 0.2, 0.0, 0.01, &[10, 50], &mut out);
        let mut s = ChairState {
            v: 0.2,
            ..ChairState::default()
        };
        for k in 1..=50 {
            s.advance(&p, 0.8, 0.3, 0.01);
            if k == 10 {
                assert_eq!(out[0], s.pose);
            }
        }
        assert_eq!(out[1], s.pose);
    }

    #[test]
    fn turning_on_the_spot_stays_put() {
        let p = ChairParams::default();
        let mut s = ChairState::default();
        for _ in 0..300 {
            s.advance(&p, 0.0, 1.0, 0.01);
        }
        assert!(s.pose.x.abs() < 1e-12 && s.pose.y.abs() < 1e-12);
        assert!(s.omega > 0.99);
        assert!((wrap(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
    }
}
