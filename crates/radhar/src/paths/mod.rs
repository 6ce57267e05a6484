//! Sets of circular local paths (v, ω, Δt) from the robot's current pose.
//!
//! A path drives constant linear velocity `v` [m/s] and angular velocity `omega`
//! [rad/s] for `horizon` Δt [s]; it is a circular arc (a straight line when ω = 0,
//! turning on the spot when v = 0).

use crate::geometry::{Point, Pose2};

/// Most paths one set may hold (path indices are 16-bit in the lookup table).
pub const MAX_PATHS: usize = u16::MAX as usize;

/// Errors of path input; each names the path and the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PathError {
    /// A velocity is NaN or infinite.
    #[error("path {index}: {field} = {value} is not finite")]
    NonFinite {
        /// Index of the path.
        index: usize,
        /// `v`, `omega` or `horizon`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// The horizon must be positive.
    #[error("path {index}: horizon = {value} s must be > 0")]
    BadHorizon {
        /// Index of the path.
        index: usize,
        /// The value given [s].
        value: f64,
    },
    /// No path given.
    #[error("the path set is empty; give at least one path")]
    Empty,
    /// Too many paths for one table.
    #[error("{count} paths exceed the limit of {MAX_PATHS}")]
    TooMany {
        /// Paths given.
        count: usize,
    },
    /// A generator parameter is out of range.
    #[error("path generator: {0}")]
    BadGenerator(String),
}

/// One circular path: constant (v, ω) for Δt.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CircularPath {
    /// Linear velocity of the robot origin [m/s], forward positive.
    pub v: f64,
    /// Angular velocity [rad/s], counter-clockwise positive.
    pub omega: f64,
    /// Duration Δt [s].
    pub horizon: f64,
}

impl CircularPath {
    /// Pose of the robot after `t` [s] on this path, in the frame of its start.
    #[inline]
    pub fn pose_at(&self, t: f64) -> Pose2 {
        Pose2::after_arc(self.v, self.omega, t)
    }

    /// Speed [m/s] of the robot-frame point `p` [m] along this path (constant in time).
    #[inline]
    pub fn point_speed(&self, p: Point) -> f64 {
        (self.v - self.omega * p[1]).hypot(self.omega * p[0])
    }

    /// Length [m] the robot origin travels in `t` [s].
    pub fn length_at(&self, t: f64) -> f64 {
        self.v.abs() * t
    }

    /// The joystick deflection [1] that commands this path, for a chair whose full
    /// deflection gives `limits` = [forward speed, backward speed, turn rate]
    /// [m/s, m/s, rad/s]: (v / forward or v / backward, ω / turn rate), not clipped.
    #[inline]
    pub fn deflection(&self, limits: [f64; 3]) -> [f64; 2] {
        let [vf, vb, wm] = limits;
        let fwd = if self.v >= 0.0 {
            self.v / vf
        } else {
            self.v / vb
        };
        [fwd, self.omega / wm]
    }
}

/// A validated, non-empty list of circular paths.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PathSet {
    paths: Vec<CircularPath>,
}

impl PathSet {
    /// Validates every path: finite v and ω, 0 < Δt < ∞.
    pub fn new(paths: Vec<CircularPath>) -> Result<Self, PathError> {
        if paths.is_empty() {
            return Err(PathError::Empty);
        }
        if paths.len() > MAX_PATHS {
            return Err(PathError::TooMany { count: paths.len() });
        }
        for (index, p) in paths.iter().enumerate() {
            for (field, value) in [("v", p.v), ("omega", p.omega), ("horizon", p.horizon)] {
                if !value.is_finite() {
                    return Err(PathError::NonFinite {
                        index,
                        field,
                        value,
                    });
                }
            }
            if p.horizon <= 0.0 {
                return Err(PathError::BadHorizon {
                    index,
                    value: p.horizon,
                });
            }
        }
        Ok(Self { paths })
    }

    /// From (v [m/s], ω [rad/s], Δt [s]) triples.
    pub fn from_triples(triples: &[[f64; 3]]) -> Result<Self, PathError> {
        Self::new(
            triples
                .iter()
                .map(|t| CircularPath {
                    v: t[0],
                    omega: t[1],
                    horizon: t[2],
                })
                .collect(),
        )
    }

    /// The grid of `nv` × `nw` pairs, v evenly over [−v_max, v_max] [m/s] and ω over
    /// [−ω_max, ω_max] [rad/s], each driven for `horizon` [s]; v-major order. With odd
    /// `nv`, v = 0 is in the grid (turning on the spot); the pair (0, 0), standing
    /// still, is left out.
    pub fn grid(
        nv: usize,
        nw: usize,
        v_max: f64,
        w_max: f64,
        horizon: f64,
    ) -> Result<Self, PathError> {
        if nv == 0 || nw == 0 {
            return Err(PathError::BadGenerator(format!(
                "nv = {nv} and nw = {nw} must be ≥ 1"
            )));
        }
        for (name, x) in [("v_max", v_max), ("w_max", w_max)] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(PathError::BadGenerator(format!(
                    "{name} = {x} must be finite and ≥ 0"
                )));
            }
        }
        // Exactly symmetric about 0 (mirror pairs (v, ω), (v, −ω) share one sweep).
        let lin = |n: usize, m: f64, k: usize| -> f64 {
            let half = |k: usize| -m + 2.0 * m * k as f64 / (n - 1) as f64;
            match n {
                1 => 0.0,
                _ if 2 * k + 1 == n => 0.0,
                _ if 2 * k + 1 > n => -half(n - 1 - k),
                _ => half(k),
            }
        };
        let mut paths = Vec::with_capacity(nv * nw);
        for a in 0..nv {
            for b in 0..nw {
                let (v, omega) = (lin(nv, v_max, a), lin(nw, w_max, b));
                if v == 0.0 && omega == 0.0 {
                    continue;
                }
                paths.push(CircularPath { v, omega, horizon });
            }
        }
        Self::new(paths)
    }

    /// The paper's set of 1000 paths: 25 speeds over |v| ≤ 1 m/s (v = 0 included, so
    /// the chair may turn on the spot) × 40 turn rates over |ω| ≤ 1 rad/s, Δt = 4 s.
    pub fn paper_1000() -> Self {
        Self::grid(25, 40, 1.0, 1.0, 4.0).expect("valid")
    }

    /// The paper's set of 200 paths (its Fig. 3): 5 speeds × 40 turn rates, Δt = 4 s.
    pub fn paper_200() -> Self {
        Self::grid(5, 40, 1.0, 1.0, 4.0).expect("valid")
    }

    /// Number of paths.
    pub fn len(&self) -> usize {
        self.paths.len()
    }

    /// Never true: a path set holds at least one path.
    pub fn is_empty(&self) -> bool {
        self.paths.is_empty()
    }

    /// The paths.
    pub fn paths(&self) -> &[CircularPath] {
        &self.paths
    }

    /// Longest horizon [s].
    pub fn max_horizon(&self) -> f64 {
        self.paths.iter().map(|p| p.horizon).fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_sets() {
        let p = PathSet::paper_1000();
        assert_eq!(p.len(), 1000);
        assert!(p.paths().iter().any(|q| q.v == 0.0 && q.omega != 0.0));
        assert!(p
            .paths()
            .iter()
            .all(|q| q.v.abs() <= 1.0 && q.omega.abs() <= 1.0 && q.horizon == 4.0));
        assert_eq!(PathSet::paper_200().len(), 200);
        // Values are exactly symmetric, so mirror pairs exist exactly.
        assert!(p.paths().iter().all(|q| p.paths().contains(&CircularPath {
            omega: -q.omega,
            ..*q
        })));
        // An odd ω count puts (0, 0) on the grid; it is left out.
        assert_eq!(PathSet::grid(3, 3, 1.0, 1.0, 1.0).unwrap().len(), 8);
    }

    #[test]
    fn bad_paths_are_named() {
        let e = PathSet::from_triples(&[[0.5, 0.0, 4.0], [f64::NAN, 0.0, 4.0]]).unwrap_err();
        assert!(matches!(
            e,
            PathError::NonFinite {
                index: 1,
                field: "v",
                ..
            }
        ));
        assert!(e.to_string().contains("path 1: v = NaN"));
        assert!(matches!(
            PathSet::from_triples(&[[0.5, 0.0, 0.0]]),
            Err(PathError::BadHorizon { index: 0, .. })
        ));
        assert!(matches!(PathSet::from_triples(&[]), Err(PathError::Empty)));
    }

    #[test]
    fn point_speed_is_rigid_motion() {
        let p = CircularPath {
            v: 1.0,
            omega: 1.0,
            horizon: 1.0,
        };
        // The ICR is at (0, 1): a point there does not move.
        assert!(p.point_speed([0.0, 1.0]).abs() < 1e-15);
        assert!((p.point_speed([0.0, 0.0]) - 1.0).abs() < 1e-15);
    }
}
