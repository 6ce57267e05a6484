//! One decision tick of the assistance, on an episode's latest scans: the work a
//! chair's computer does every haptic cycle.
//!
//! Local grid from the scans (in the robot frame of the odometry now), the
//! collision check of every path, the plan filter's update with the joystick, the
//! safety limiter on the driver's command and the haptic guidance force at the
//! joystick's deflection. The simulator's own work (ray casting the scans, moving
//! people) is not part of it. Used by `radhar bench tick`.

use crate::collision::QueryScratch;
use crate::control::{ControlError, HapticGuidance, JoystickMap, Limited, SafetyLimiter};
use crate::grid::Occupancy;
use crate::recognition::{FilterStatus, PlanFilter, RecognitionError};

use super::episode::Episode;
use super::sensors::LocalGridBuilder;

/// What a decision tick produced.
#[derive(Debug, Clone)]
pub struct Decision {
    /// Collision-free time of every path [s].
    pub free_time: Vec<f32>,
    /// The filter's status after its update.
    pub recognition: FilterStatus,
    /// The command the safety limiter let through.
    pub limited: Limited,
    /// The haptic motor force at the deflection [N].
    pub force: [f64; 2],
}

/// Errors of a decision tick.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecisionError {
    /// The recognition refused its input.
    #[error("recognition: {0}")]
    Recognition(#[from] RecognitionError),
    /// Shared control refused its input.
    #[error("control: {0}")]
    Control(#[from] ControlError),
}

/// The assistance's state between ticks, with its working memory.
#[derive(Debug, Clone)]
pub struct DecisionTick {
    /// The plan filter.
    pub filter: PlanFilter,
    /// The safety limiter.
    pub limiter: SafetyLimiter,
    /// The haptic guidance.
    pub guidance: HapticGuidance,
    /// Deflection → command.
    pub map: JoystickMap,
    grid: LocalGridBuilder,
    occ: Occupancy,
    scratch: QueryScratch,
    out: Decision,
}

impl DecisionTick {
    /// A decision tick for `episode`'s table, with these components.
    pub fn new(
        episode: &Episode,
        filter: PlanFilter,
        limiter: SafetyLimiter,
        guidance: HapticGuidance,
        map: JoystickMap,
    ) -> Self {
        let spec = *episode.table().spec();
        let n = episode.table().len();
        Self {
            filter,
            limiter,
            guidance,
            map,
            grid: LocalGridBuilder::new(spec),
            occ: Occupancy::empty(&spec),
            scratch: QueryScratch::default(),
            out: Decision {
                free_time: vec![0.0; n],
                recognition: FilterStatus::Updated,
                limited: Limited {
                    command: [0.0, 0.0],
                    path: None,
                    free: 0.0,
                    reason: crate::control::LimitReason::Blocked,
                },
                force: [0.0, 0.0],
            },
        }
    }

    /// One tick on the episode's latest scans with the joystick `deflection` [1],
    /// `dt` [s] after the last.
    pub fn run(
        &mut self,
        episode: &Episode,
        deflection: [f64; 2],
        dt: f64,
    ) -> Result<&Decision, DecisionError> {
        let table = episode.table();
        self.grid.build(
            episode.odometry(),
            episode
                .scanners()
                .iter()
                .filter(|s| s.has_scan)
                .map(|s| s.scan.cloud()),
            &mut self.occ,
        );
        table
            .query(&self.occ, 0, &mut self.scratch, &mut self.out.free_time)
            .expect("the grid and the output fit the table");
        self.out.recognition = self.filter.update(deflection, &self.out.free_time, dt)?;
        let asked = self.map.command(deflection)?;
        self.out.limited = self
            .limiter
            .limit(asked, table.paths(), &self.out.free_time)?;
        let reach = table.footprints()[0].radius();
        let enc = self
            .guidance
            .encode(table.paths(), &self.out.free_time, &self.map, reach)?;
        self.out.force = self.guidance.force(deflection, &enc).force;
        Ok(&self.out)
    }
}
