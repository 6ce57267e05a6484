//! Shared control (paper section IV): the haptic joystick, the safety limiter and
//! haptic guidance.
//!
//! * [`joystick`]: a 2-DOF haptic joystick (mass, centring spring, damper, end stops,
//!   a motor force and the driver's hand force) and the map from its deflection to a
//!   command (v, ω);
//! * [`limiter`]: the safety limiter, which lets through only commands that keep a
//!   collision-free path at least as long as the chair's stopping distance plus a
//!   margin, slowing down smoothly rather than stopping hard;
//! * [`haptic`]: haptic guidance, an adaptive impedance from the collision-free
//!   paths that a bounded hand force always overrules;
//! * [`deflection`]: intent-preserving deflection, the limiter's guarantee on the
//!   free curve nearest to the driver's command when the one asked for is blocked;
//! * [`visual`]: visual guidance, the same encoding summed up for a screen.
//!
//! The assistance pipeline that runs them in a fixed order is [`crate::assist`].

pub mod deflection;
pub mod haptic;
pub mod joystick;
pub mod limiter;
pub mod visual;

pub use deflection::{Deflection, DeflectionState};
pub use haptic::{GuidanceForce, HapticGuidance};
pub use joystick::{Hand, HeldStep, Joystick, JoystickMap, JoystickParams};
pub use limiter::{LimitReason, Limited, SafetyLimiter};

/// Errors of shared control; the control loop gets them as values, never as panics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// A parameter out of its range: its name, value and what is allowed.
    #[error(transparent)]
    BadParameter(#[from] crate::params::ParamError),
    /// A force, command or speed that is NaN or infinite.
    #[error("{what} is not finite: ({0}, {1})", .value[0], .value[1])]
    NotFinite {
        /// What it is.
        what: &'static str,
        /// Its value.
        value: [f64; 2],
    },
    /// A collision-free time that is NaN, infinite or negative.
    #[error("collision-free time of path {index} is {value}: must be finite and ≥ 0 s")]
    BadFreeTime {
        /// The path.
        index: usize,
        /// Its time [s].
        value: f32,
    },
    /// The collision-free times do not fit the path set.
    #[error("{got} collision-free times for {want} paths")]
    LengthMismatch {
        /// Times given.
        got: usize,
        /// Paths in the set.
        want: usize,
    },
}

impl ControlError {
    /// This error as a parameter error under `field` (a component's refusal of one
    /// of its parameters keeps its path; anything else is reported at `field`).
    pub fn within(self, field: &str) -> crate::params::ParamError {
        match self {
            Self::BadParameter(p) => p.within(field),
            other => crate::params::ParamError::new(field, "", other.to_string()),
        }
    }
}

/// Checks the table's collision-free times against the path set: one per path,
/// finite and ≥ 0 [s] (an invalid time is refused, never read as free or blocked).
pub(crate) fn check_free_time(
    paths: &crate::paths::PathSet,
    free_time: &[f32],
) -> Result<(), ControlError> {
    if free_time.len() != paths.len() {
        return Err(ControlError::LengthMismatch {
            got: free_time.len(),
            want: paths.len(),
        });
    }
    match free_time.iter().position(|t| !(t.is_finite() && *t >= 0.0)) {
        Some(index) => Err(ControlError::BadFreeTime {
            index,
            value: free_time[index],
        }),
        None => Ok(()),
    }
}

pub(crate) fn positive(what: &'static str, value: f64) -> Result<(), ControlError> {
    Ok(crate::params::positive(what, value)?)
}

pub(crate) fn non_negative(what: &'static str, value: f64) -> Result<(), ControlError> {
    Ok(crate::params::non_negative(what, value)?)
}
