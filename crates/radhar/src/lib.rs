//! radhar: semi-autonomous wheelchair navigation after the RADHAR framework (KU Leuven).
//!
//! The core is pure Rust, deterministic and free of Python. Its stages follow the
//! paper's data flow, each usable on its own:
//!
//! * [`geometry`]: poses, polygons and robot footprints;
//! * [`grid`]: the robot-centred local grid and world maps (ROS map_server);
//! * [`paths`]: sets of circular (v, ω, Δt) paths;
//! * [`params`]: the typed error of a parameter out of range, with its path;
//! * [`collision`]: the lookup table that gives every path's collision-free time.
//! * [`recognition`]: the Bayesian filter of the plan the driver means;
//! * [`control`]: shared control: the haptic joystick, deflection and the safety limiter;
//! * [`assist`]: the assistance pipeline (scans → grid → check → recognition →
//!   control) with its real-time `update(input, output)`;
//! * [`sim`]: the simulator: worlds, sensors, people, drivers and episodes.
//!
//! Units are SI everywhere (m, s, rad, m/s, rad/s). The robot frame has x forward,
//! y left, and its origin at the point that follows the path (the drive-axle midpoint
//! of a front-wheel-drive chair).
//!
//! ```
//! use radhar::{collision::{CollisionTable, QueryScratch}, geometry::Footprint,
//!              grid::{GridSpec, Occupancy}, paths::PathSet};
//! let paths = PathSet::grid(5, 8, 1.0, 1.0, 4.0).unwrap();
//! let spec = GridSpec::centred(0.05, 9.8, 7.0).unwrap();
//! let table = CollisionTable::build(&paths, &[Footprint::wheelchair()], &spec).unwrap();
//! // A wall 1 m ahead of the chair.
//! let wall: Vec<[f64; 2]> = (0..60).map(|k| [1.3, -1.5 + 0.05 * k as f64]).collect();
//! let occ = Occupancy::from_points(&spec, &wall).unwrap();
//! let mut scratch = QueryScratch::default();
//! let mut free_time = vec![0.0f32; paths.len()];
//! table.query(&occ, 0, &mut scratch, &mut free_time).unwrap();
//! assert!(free_time.iter().any(|&t| t < 4.0));
//! ```
#![warn(missing_docs)]

pub mod assist;
pub mod collision;
pub mod control;
pub mod geometry;
pub mod grid;
pub mod kernel;
pub mod limits;
pub mod params;
pub mod paths;
pub mod recognition;
pub mod sim;
