//! The wheelchair simulator: worlds, the chair and its sensors, people, driver
//! models and closed-loop episodes.
//!
//! The world, the chair and its sensors need only geometry and grids; the
//! [`Episode`] composes them with the collision table and a driver. Every random
//! source takes its stream from the episode's seed: runs are deterministic, bit for
//! bit. Units are SI; the world frame is the scenario's, the robot frame has x
//! forward, y left and its origin at the drive-axle midpoint.
//!
//! ```
//! use std::sync::Arc;
//! use radhar::sim::{Episode, EpisodeConfig, Scenario, StepInput, StepOutput};
//! let text = "radhar_scenario: 1\nname: open\nworld: {bounds: [-2, -2, 6, 2]}\n\
//!             start: [0, 0, 0]\ngoals: [{pose: [3, 0, 0]}]\ntime_limit: 20\n";
//! let s = Scenario::parse(text, "open.yaml".as_ref()).unwrap();
//! let table = Arc::new(radhar::collision::CollisionTable::build(
//!     &radhar::paths::PathSet::paper_200(),
//!     &[radhar::geometry::Footprint::wheelchair()],
//!     &radhar::grid::GridSpec::paper()).unwrap());
//! let mut ep = Episode::new(&s, EpisodeConfig::default(), table).unwrap();
//! let mut out = StepOutput::default();
//! while !ep.step(&StepInput::default(), &mut out).is_terminal() {}
//! assert!(ep.metrics().success);
//! ```

pub mod calibration;
pub mod chair;
pub mod driver;
pub mod episode;
pub mod navigation;
pub mod people;
pub mod presets;
pub mod scenario;
pub mod sensors;
pub mod signal_map;
pub mod tick;
pub mod world;

pub use calibration::RouteLabeller;
pub use chair::{ChairParams, ChairState};
pub use driver::{DriverModel, DriverParams, DRIVER_GROUPS};
pub use episode::{
    Contact, Episode, EpisodeConfig, Event, Metrics, PhaseTimes, PlanAssist, Policy, Posture,
    Prediction, Screen, Status, StepInput, StepOutput, DEFAULT_AUTONOMY, INTERVENTION,
    POLICY_COMPONENTS, TRAJECTORY_PERIOD,
};
pub use navigation::NavigationField;
pub use people::Person;
pub use presets::{ChairPreset, CHAIR_PRESETS};
pub use scenario::{Scenario, ScenarioError, SCENARIO_VERSION};
pub use sensors::{
    Cloud, LocalGridBuilder, Odometry, OdometryParams, Scan, Scanner, ScannerParams,
};
pub use signal_map::{Adaptation, SignalMap};
pub use tick::{tick_field, TickField, TickKind, TICK_FIELDS};
pub use world::World;

/// Errors of building a simulation; each says what to fix.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A scenario file is malformed.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The scenario's map cannot be read.
    #[error(transparent)]
    Map(#[from] crate::grid::map::MapError),
    /// The world's grid is invalid (resolution, size).
    #[error("world grid: {0}")]
    Grid(#[from] crate::grid::GridError),
    /// The collision table cannot be built.
    #[error(transparent)]
    Build(#[from] crate::collision::BuildError),
    /// A setting is out of range (other than one parameter's own range).
    #[error("episode configuration: {0}")]
    Config(String),
    /// A parameter is out of range: its path in the configuration, its value and
    /// what is allowed (`chair.v_max: -1 must be in (0, 10] m/s`).
    #[error("episode configuration: {0}")]
    Param(#[from] crate::params::ParamError),
}
