//! The signal map between a driver's hand and the joystick signal (a miscalibrated,
//! rotated or worn stick, a controller's dead zone and resolution), and the driver's
//! adaptation to it: the hand learns the map's inverse online and pushes the
//! pre-image of what it wants the chair to do, as a person whose joystick is rotated
//! learns to push beside it.
//!
//! Deflections are [forward, turn] in [−1, 1] (turn > 0 = left).

// The small matrices read best indexed.
#![allow(clippy::needless_range_loop)]

use super::driver::DriverParams;

/// The map from the hand's deflection h to the joystick signal s, in this order:
/// gain per axis, rotation (counter-clockwise in the (forward, turn) plane: a
/// positive angle turns a forward push to the left), offset, a radial dead zone
/// about the signal's zero (inside it the signal is 0; outside, the distance from its
/// rim is stretched back to the full range, so the map stays continuous), each axis
/// cut to [−1, 1], then quantised to multiples of the step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignalMap {
    /// Added to the signal [deflection, 1] (forward, turn).
    pub offset: [f64; 2],
    /// Factor on each axis of the hand's deflection [1].
    pub gain: [f64; 2],
    /// Rotation of the deflection [rad].
    pub rotation: f64,
    /// Radius of the dead zone [deflection, 1].
    pub dead_zone: f64,
    /// Quantisation step of the signal [deflection, 1] (0: none).
    pub step: f64,
    identity: bool,
}

impl SignalMap {
    /// The map a driver's parameters set.
    pub fn of(p: &DriverParams) -> Self {
        let identity = p.signal_offset == [0.0, 0.0]
            && p.signal_gain == [1.0, 1.0]
            && p.signal_rotation == 0.0
            && p.signal_dead_zone == 0.0
            && p.signal_step == 0.0;
        Self {
            offset: p.signal_offset,
            gain: p.signal_gain,
            rotation: p.signal_rotation,
            dead_zone: p.signal_dead_zone,
            step: p.signal_step,
            identity,
        }
    }

    /// Whether the map leaves every deflection as it is (the default).
    pub fn is_identity(&self) -> bool {
        self.identity
    }

    /// The joystick signal of the hand's deflection `h` [1].
    pub fn apply(&self, h: [f64; 2]) -> [f64; 2] {
        if self.identity {
            // Exactly the deflection: the default map changes no episode.
            return h;
        }
        let g = [self.gain[0] * h[0], self.gain[1] * h[1]];
        let (sn, cs) = self.rotation.sin_cos();
        let mut s = [
            cs * g[0] - sn * g[1] + self.offset[0],
            sn * g[0] + cs * g[1] + self.offset[1],
        ];
        if self.dead_zone > 0.0 {
            let r = s[0].hypot(s[1]);
            let k = if r <= self.dead_zone {
                0.0
            } else {
                (r - self.dead_zone) / ((1.0 - self.dead_zone) * r)
            };
            s = [s[0] * k, s[1] * k];
        }
        for x in &mut s {
            *x = x.clamp(-1.0, 1.0);
            if self.step > 0.0 {
                *x = ((*x / self.step).round() * self.step).clamp(-1.0, 1.0);
            }
        }
        s
    }
}

/// How long the driver's evidence of the map lasts [s]: the pairs of the last second
/// or so weigh in its estimate (an exponential window).
pub const ADAPTATION_MEMORY: f64 = 1.0;
/// Weight of the driver's current inverse against new evidence [s · deflection²]:
/// where the evidence does not say (a direction it has not pushed in lately), the
/// inverse stays as it is.
const PRIOR_WEIGHT: f64 = 0.02;
/// Below this signal [deflection, 1] the push through a dead zone fades out, so that
/// a driver who wants to stand still rests its hand near the middle.
const PUSH_THROUGH: f64 = 0.05;
/// Features of a wanted signal s: (s₀, s₁, u₀, u₁, 1), u the direction of s.
const N: usize = 5;

/// The driver's internal inverse of the signal map: the hand deflection it pushes to
/// get the signal s is h = A s + C u + b, u = s / max(|s|, 0.05) its direction (the
/// push through a radial dead zone), a 2×2 matrix each for A and C and an offset b,
/// learned online from pairs (hand deflection, observed signal). It is exact for any
/// map of gain, rotation, offset and radial dead zone; quantisation is noise to it.
///
/// The evidence is an exponentially weighted least-squares fit of h on the features
/// of s over [`ADAPTATION_MEMORY`], regularised towards the current inverse; the
/// inverse the hand uses moves towards that fit with the time constant
/// [`DriverParams::adaptation_time`], a one-rate state-space model of motor
/// adaptation. Starts at the identity (the driver expects an ordinary stick).
#[derive(Debug, Clone)]
pub struct Adaptation {
    /// [A | C | b]: row i gives hand axis i from the features.
    inverse: [[f64; N]; 2],
    /// Σ w z zᵀ over the features z [s].
    zz: [[f64; N]; N],
    /// Σ w h zᵀ [s].
    hz: [[f64; N]; 2],
    time: f64,
}

fn features(s: [f64; 2]) -> [f64; N] {
    let k = 1.0 / s[0].hypot(s[1]).max(PUSH_THROUGH);
    [s[0], s[1], s[0] * k, s[1] * k, 1.0]
}

impl Adaptation {
    /// The identity inverse, learning with time constant `time` [s].
    pub fn new(time: f64) -> Self {
        let mut inverse = [[0.0; N]; 2];
        inverse[0][0] = 1.0;
        inverse[1][1] = 1.0;
        Self {
            inverse,
            zz: [[0.0; N]; N],
            hz: [[0.0; N]; 2],
            time,
        }
    }

    /// The learned inverse [A | C | b] (rows: forward, turn of the hand; columns:
    /// s₀, s₁, u₀, u₁, 1).
    pub fn inverse(&self) -> [[f64; N]; 2] {
        self.inverse
    }

    /// The hand deflection it pushes for the signal `s` it wants [1].
    pub fn hand_for(&self, s: [f64; 2]) -> [f64; 2] {
        let z = features(s);
        let row = |r: &[f64; N]| (0..N).map(|j| r[j] * z[j]).sum::<f64>();
        [row(&self.inverse[0]), row(&self.inverse[1])]
    }

    /// Learns from the hand's deflection `h` and the signal `s` it observed, over
    /// `dt` [s]. A signal of 0 says nothing about the map (the chair did not answer:
    /// a dead zone) and is skipped. A signal at the end of its range is learnt from
    /// as any other, as a person cannot tell a cut signal from full speed (and a
    /// quantised signal rounds up to it).
    pub fn observe(&mut self, h: [f64; 2], s: [f64; 2], dt: f64) {
        if s == [0.0, 0.0] {
            return;
        }
        let decay = (-dt / ADAPTATION_MEMORY).exp();
        let z = features(s);
        for i in 0..N {
            for j in 0..N {
                self.zz[i][j] = decay * self.zz[i][j] + dt * z[i] * z[j];
            }
        }
        for i in 0..2 {
            for j in 0..N {
                self.hz[i][j] = decay * self.hz[i][j] + dt * h[i] * z[j];
            }
        }
        // The evidence: the rows x of (zz + λ·I) xᵀ = (hz + λ·inverse)ᵀ.
        let mut m = self.zz;
        for (i, row) in m.iter_mut().enumerate() {
            row[i] += PRIOR_WEIGHT;
        }
        let k = 1.0 - (-dt / self.time).exp();
        for i in 0..2 {
            let rhs: [f64; N] =
                std::array::from_fn(|j| self.hz[i][j] + PRIOR_WEIGHT * self.inverse[i][j]);
            let Some(fit) = solve_spd(&m, rhs) else {
                return;
            };
            for j in 0..N {
                self.inverse[i][j] += k * (fit[j] - self.inverse[i][j]);
            }
        }
    }
}

/// Solves m x = b for a symmetric positive definite m (Cholesky); `None` when m is
/// not positive definite.
fn solve_spd(m: &[[f64; N]; N], b: [f64; N]) -> Option<[f64; N]> {
    let mut l = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..=i {
            let s: f64 = m[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                if s.is_nan() || s <= 1e-300 {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = [0.0; N];
    for i in 0..N {
        y[i] = (b[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
    }
    let mut x = [0.0; N];
    for i in (0..N).rev() {
        x[i] = (y[i] - (i + 1..N).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(f: impl FnOnce(&mut DriverParams)) -> SignalMap {
        let mut p = DriverParams::default();
        f(&mut p);
        SignalMap::of(&p)
    }

    #[test]
    fn the_default_map_is_the_identity_bit_for_bit() {
        let m = map(|_| {});
        assert!(m.is_identity());
        for h in [[0.3, -0.7], [1.0, 1.0], [-1e-300, 0.1]] {
            assert_eq!(m.apply(h), h);
        }
    }

    #[test]
    fn each_part_of_the_map_does_what_it_says() {
        let rot = map(|p| p.signal_rotation = std::f64::consts::FRAC_PI_2);
        let s = rot.apply([0.5, 0.0]);
        assert!((s[0]).abs() < 1e-12 && (s[1] - 0.5).abs() < 1e-12, "{s:?}");
        let gain = map(|p| {
            p.signal_gain = [0.7, 2.0];
            p.signal_offset = [0.1, 0.0];
        });
        assert_eq!(gain.apply([0.5, 0.8]), [0.35 + 0.1, 1.0]);
        let dead = map(|p| p.signal_dead_zone = 0.2);
        assert_eq!(dead.apply([0.15, 0.1]), [0.0, 0.0]);
        let s = dead.apply([0.6, 0.0]);
        assert!((s[0] - 0.5).abs() < 1e-12, "{s:?}");
        let q = map(|p| p.signal_step = 0.25);
        assert_eq!(q.apply([0.3, -0.9]), [0.25, -1.0]);
    }

    #[test]
    fn solve_spd_solves() {
        let mut m = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                m[i][j] = 1.0 / (1.0 + i as f64 + j as f64);
            }
            m[i][i] += 1.0;
        }
        let b = [1.0, -2.0, 0.5, 3.0, 0.0];
        let x = solve_spd(&m, b).unwrap();
        for i in 0..N {
            let r: f64 = (0..N).map(|j| m[i][j] * x[j]).sum();
            assert!((r - b[i]).abs() < 1e-12);
        }
        assert!(solve_spd(&[[0.0; N]; N], b).is_none());
    }
}
