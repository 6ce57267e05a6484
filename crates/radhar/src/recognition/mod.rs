//! Bayesian plan recognition (paper section II): which local plan the driver means.
//!
//! Plans are the paths of the collision engine cut where they collide; each keeps its
//! collision-free time. At every tick
//!
//! p_post(i | u, H) = η · p_user(u | i, H) · p_prior(i | H),
//!
//! where the [`UserModel`] gives the likelihood of the joystick signal u under each
//! plan and the [`TransitionPrior`] carries the previous posterior over to the new
//! plans: plans that resemble each other inherit probability, with a small chance
//! of switching to any plan. The [`PlanFilter`] works in log space and never
//! divides by zero or returns NaN: when every plan is blocked or every likelihood
//! underflows it says so ([`FilterStatus`]) and starts again from its prior.
//!
//! ```
//! use radhar::paths::PathSet;
//! use radhar::recognition::{PlanFilter, TransitionPrior, UserModel};
//! let paths = PathSet::paper_200();
//! let mut f = PlanFilter::new(&paths, UserModel::default(), TransitionPrior::default()).unwrap();
//! let free = vec![4.0f32; paths.len()];
//! // Full forward, no turn, for a second: the straight forward plans win.
//! for _ in 0..10 {
//!     f.update([1.0, 0.0], &free, 0.1).unwrap();
//! }
//! let best = paths.paths()[f.most_likely()];
//! assert!(best.v > 0.5 && best.omega.abs() < 0.1);
//! ```

mod filter;
mod model;
pub mod score;
mod spread;

pub use filter::{FilterStatus, PlanFilter};
pub use model::{plan_commands, Spasm, TransitionPrior, UserModel, UserModelKind};

/// Errors of recognition input; each says what to fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecognitionError {
    /// The joystick signal is NaN, infinite or outside [−1, 1].
    #[error("joystick ({0}, {1}) must be finite and within [-1, 1]")]
    BadJoystick(f64, f64),
    /// The free times do not match the plans.
    #[error("got {got} collision-free times for {want} plans")]
    LengthMismatch {
        /// Times given.
        got: usize,
        /// Plans of the filter.
        want: usize,
    },
    /// A collision-free time is NaN, infinite or negative.
    #[error("collision-free time {value} s of plan {index} must be finite and ≥ 0")]
    BadFreeTime {
        /// The plan.
        index: usize,
        /// Its time [s].
        value: f32,
    },
    /// The tick is not a positive, finite duration.
    #[error("dt {0} s must be positive and finite")]
    BadDt(f64),
    /// A model parameter is out of range.
    #[error("{what} = {value} is out of range: {why}")]
    BadParameter {
        /// Which parameter.
        what: &'static str,
        /// Its value.
        value: f64,
        /// The valid range.
        why: &'static str,
    },
    /// A tabulated user model does not fit the plans.
    #[error("user model table: {0}")]
    BadTable(String),
    /// What a recognition score was given does not fit together
    /// ([`score::score`]).
    #[error("recognition score: {0}")]
    BadScore(String),
}
