//! The assistance: scans → local grid (with memory) → collision check → recognition →
//! shared control, one pipeline with one real-time entry.
//!
//! [`Assistance::update`] is what a chair's computer runs every cycle: it takes the
//! scans (points with their mounts and stamps), the odometry pose, the tracked people
//! and the joystick, and gives the executed command, the haptic force, the recognised
//! plan, the visual-guidance screen and the limiter's reason. The simulator's episode
//! runs the same stages one by one ([`Assistance::perceive`],
//! [`Assistance::guidance_force`], [`Assistance::decide`]) because its haptic stick
//! moves between the force and the command; `radhar bench tick` times `update`.
//!
//! The stages, in their fixed order, each a file of its own:
//!
//! 1. perception: the local grid from the current scans and the [`memory`] of recent
//!    ones, the walking people as timed cells ([`prediction`]), every path's
//!    collision-free time;
//! 2. haptic guidance ([`crate::control::haptic`]) at the stick's deflection;
//! 3. recognition ([`crate::recognition::PlanFilter`]) and plan assistance (the blend
//!    toward the recognised plan);
//! 4. the safety limiter with intent-preserving deflection
//!    ([`crate::control::deflection`]), or the braking safe state on stale or invalid
//!    input.
//!
//! Adding a component: its settings go into [`AssistConfig`], its state into
//! [`Assistance`], and its call into the stage where it belongs (one line in
//! [`Assistance::decide`] or [`Assistance::perceive`]).

mod config;
pub mod escape;
pub mod memory;
pub mod prediction;

pub use config::{PlanAssist, Policy, Prediction, Screen, DEFAULT_AUTONOMY, POLICY_COMPONENTS};
pub use escape::Escape;
pub use memory::{Memory, ScanMemory};

use std::sync::Arc;

use crate::collision::{CollisionTable, QueryScratch};
use crate::control::{
    visual, Deflection, DeflectionState, HapticGuidance, JoystickMap, LimitReason, Limited,
    SafetyLimiter,
};
use crate::geometry::{Point, Pose2};
use crate::grid::{Cloud, LocalGridBuilder, Occupancy, TimedCell};
use crate::recognition::{FilterStatus, PlanFilter};

/// Errors of the assistance; each names what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AssistError {
    /// A setting is out of range (other than a parameter of its own: the plan
    /// filter's models against the paths).
    #[error("assistance configuration: {0}")]
    Config(String),
    /// A parameter is out of range: its path, value and what is allowed.
    #[error("assistance configuration: {0}")]
    Param(#[from] crate::params::ParamError),
    /// An input is NaN, infinite or out of range; the chair brakes.
    #[error("invalid input: {0}")]
    BadInput(String),
    /// Time went backwards; the chair brakes.
    #[error("time went backwards: {now} s after {last} s")]
    TimeBackwards {
        /// This update's time [s].
        now: f64,
        /// The last update's [s].
        last: f64,
    },
}

/// The settings of the assistance.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AssistConfig {
    /// Which components run.
    pub policy: Policy,
    /// The chair's limits (v_max [m/s], v_reverse_max [m/s], ω_max [rad/s]).
    pub limits: [f64; 3],
    /// Perception is stale when a scanner has not delivered for this long [s].
    pub stale_after: f64,
    /// The safety limiter.
    pub limiter: SafetyLimiter,
    /// The deflection the limiter steers with.
    pub deflection: Deflection,
    /// The release from contact, where the limiter blocks every way.
    pub escape: Escape,
    /// Plan assistance: the user model, the prior and the level of autonomy.
    pub assist: PlanAssist,
    /// The level of autonomy of this driver [1] (from `assist`).
    pub autonomy: f64,
    /// The haptic guidance.
    pub haptic: HapticGuidance,
    /// The visual-guidance screen.
    pub screen: Screen,
    /// The walking people as timed obstacles.
    pub prediction: Prediction,
    /// The local map's memory.
    pub memory: Memory,
}

impl Default for AssistConfig {
    fn default() -> Self {
        Self {
            policy: Policy::SAFETY_LIMITER,
            limits: [1.0, 0.6, 1.0],
            stale_after: 0.5,
            limiter: SafetyLimiter::default(),
            deflection: Deflection::default(),
            escape: Escape::default(),
            assist: PlanAssist::default(),
            autonomy: DEFAULT_AUTONOMY,
            haptic: HapticGuidance::default(),
            screen: Screen::default(),
            prediction: Prediction::default(),
            memory: Memory::default(),
        }
    }
}

/// The beams of a scan, for clearing the memory where they reach.
#[derive(Debug, Clone, Copy)]
pub struct ScanBeams<'a> {
    /// The scanner's pose in the robot frame [m, m, rad].
    pub mount: Pose2,
    /// Heading of the first beam in the scanner frame [rad].
    pub angle_min: f64,
    /// Angle between beams [rad].
    pub increment: f64,
    /// Longest range [m].
    pub range_max: f64,
    /// Range per beam [m], infinite where no return.
    pub ranges: &'a [f32],
}

/// One scanner's latest scan.
#[derive(Debug, Clone, Copy)]
pub struct ScanView<'a> {
    /// When it was taken [s].
    pub t: f64,
    /// Its returns in the robot frame of then, with the odometry pose then.
    pub cloud: Cloud<'a>,
    /// Its beams (`None`: the memory is not cleared by this scan).
    pub beams: Option<ScanBeams<'a>>,
}

/// A person the chair's tracker follows, in the robot frame now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedPerson {
    /// Position [m].
    pub pos: Point,
    /// Velocity [m/s].
    pub vel: [f64; 2],
    /// Radius of their disc [m].
    pub radius: f64,
}

/// What perception takes: the time, the odometry pose and the scans.
#[derive(Debug, Clone, Copy)]
pub struct Perception<'a> {
    /// Time now [s].
    pub t: f64,
    /// The odometry pose now [m, m, rad] (the frame of the scans' poses).
    pub odom: Pose2,
    /// The chair's measured velocity now (v [m/s], ω [rad/s]), from its wheels.
    pub velocity: [f64; 2],
    /// Each scanner's latest scan (`None`: none yet).
    pub scans: &'a [Option<ScanView<'a>>],
    /// The tracked people.
    pub people: &'a [TrackedPerson],
    /// The table's footprint for the driver's posture now.
    pub footprint: usize,
}

/// What the decision stage gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decided {
    /// The executed command (v [m/s], ω [rad/s]).
    pub command: [f64; 2],
    /// What the limiter did (`None`: no limiter ran).
    pub limit: Option<Limited>,
    /// Why the assistance holds the chair ("" when it does not): `blocked`,
    /// `stale perception`, `invalid joystick signal`, `invalid command`.
    pub why: &'static str,
    /// The assistance began holding the chair against the joystick this tick.
    pub began_stop: bool,
    /// The recognition's most likely plan, when it updated.
    pub recognised: Option<usize>,
    /// What the recognition's update said, when it ran (`None`: no filter, or it
    /// refused its input).
    pub recognition: Option<FilterStatus>,
}

/// The state of an [`Assistance::update`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The command is the assistance's on fresh input.
    Assisting,
    /// Braking to a stop: stale perception, or the command was refused.
    Braking,
    /// The input was refused; the chair brakes.
    InvalidInput,
}

/// What [`Assistance::update`] takes.
#[derive(Debug, Clone, Copy)]
pub struct AssistInput<'a> {
    /// Perception's input.
    pub perception: Perception<'a>,
    /// The joystick deflection [forward, turn] in [−1, 1].
    pub joystick: [f64; 2],
}

/// What [`Assistance::update`] gives. Reused between updates.
#[derive(Debug, Clone, Default)]
pub struct AssistOutput {
    /// The executed command (v [m/s], ω [rad/s]).
    pub command: [f64; 2],
    /// The haptic motor force [N] (forward, turn).
    pub force: [f64; 2],
    /// Every path's collision-free time [s].
    pub free_time: Vec<f32>,
    /// The recognised plan (index into the path set), if the recognition runs.
    pub plan: Option<usize>,
    /// The visual-guidance screen: free reach per direction [m] (empty without
    /// `visual`).
    pub screen: Vec<f64>,
    /// What the limiter did.
    pub limit: Option<LimitReason>,
    /// Why the chair is held or braked ("" when not).
    pub why: String,
    /// The error of a refused input ("" when none).
    pub error: String,
}

/// The assistance pipeline and its state between cycles.
#[derive(Debug, Clone)]
pub struct Assistance {
    config: AssistConfig,
    table: Arc<CollisionTable>,
    map: JoystickMap,
    radii: Vec<f64>,
    grid: LocalGridBuilder,
    occ: Occupancy,
    scratch: QueryScratch,
    memory: ScanMemory,
    timed: Vec<TimedCell>,
    free_time: Vec<f32>,
    filter: Option<PlanFilter>,
    encoding: Vec<([f64; 2], f64)>,
    encoded: bool,
    deflecting: DeflectionState,
    /// The haptic pull's own hysteresis (the stick leads, the limiter follows).
    guiding: DeflectionState,
    stale: bool,
    stopped: bool,
    footprint: usize,
    velocity: [f64; 2],
    /// The odometry pose of the last perception [m, m, rad].
    odom: Pose2,
    /// The release from contact's points, grid and free times.
    escaping: escape::EscapeScratch,
    escape_occ: Occupancy,
    escape_free: Vec<f32>,
    /// The path of the last cycle's release from contact, while the chair is on it.
    escaped: Option<usize>,
    last_t: Option<f64>,
}

impl AssistConfig {
    /// Checks every setting, each error under its field's path (`limiter.decel`,
    /// `assist.levels.expert`); the plan filter's models against `paths`.
    pub fn validate(&self, paths: &crate::paths::PathSet) -> crate::params::Checked {
        self.validate_settings()?;
        self.assist
            .validate_models(paths)
            .map_err(|e| e.within("assist"))
    }

    /// Checks every setting that needs no path set (all but the plan filter's
    /// models), each in its own struct, each error under its field's path: what an
    /// episode's configuration checks of its assistance before it has a table.
    /// `stale_after` in (0, 3600] s.
    pub fn validate_settings(&self) -> crate::params::Checked {
        use crate::params::{positive, up_to, within};
        self.limiter.validate().map_err(|e| e.within("limiter"))?;
        self.deflection
            .validate()
            .map_err(|e| e.within("deflection"))?;
        self.haptic.validate().map_err(|e| e.within("haptic"))?;
        self.escape.validate().map_err(|e| e.within("escape"))?;
        self.memory.validate().map_err(|e| e.within("memory"))?;
        for (what, v) in ["v_max", "v_reverse_max", "omega_max"]
            .iter()
            .zip(self.limits)
        {
            positive(what, v).map_err(|e| e.within("limits"))?;
        }
        up_to("stale_after", self.stale_after, 3600.0, "s")?;
        // The levels before the one they give this driver.
        self.assist
            .validate_levels()
            .map_err(|e| e.within("assist"))?;
        within("autonomy", self.autonomy, 0.0, 1.0, "")?;
        self.screen.validate().map_err(|e| e.within("screen"))?;
        self.prediction
            .validate()
            .map_err(|e| e.within("prediction"))
    }
}

impl Assistance {
    /// The assistance with `config`, checking plans with `table`.
    pub fn new(table: Arc<CollisionTable>, config: AssistConfig) -> Result<Self, AssistError> {
        config.validate(table.paths())?;
        let [v, vr, w] = config.limits;
        let filter = if config.policy.plan_assist {
            Some(config.assist.filter(table.paths())?)
        } else {
            None
        };
        let spec = *table.spec();
        let n = table.len();
        Ok(Self {
            map: JoystickMap {
                dead_zone: 0.0,
                exponent: 1.0,
                v_max: v,
                v_reverse_max: vr,
                omega_max: w,
            },
            radii: table.footprints().iter().map(|f| f.radius()).collect(),
            grid: LocalGridBuilder::new(spec),
            occ: Occupancy::empty(&spec),
            scratch: QueryScratch::default(),
            memory: ScanMemory::new(config.memory),
            timed: Vec::new(),
            free_time: vec![0.0; n],
            filter,
            encoding: Vec::with_capacity(n),
            encoded: false,
            deflecting: DeflectionState::default(),
            guiding: DeflectionState::default(),
            stale: false,
            stopped: false,
            footprint: 0,
            velocity: [0.0; 2],
            odom: Pose2::new(0.0, 0.0, 0.0),
            escaping: escape::EscapeScratch::default(),
            escape_occ: Occupancy::empty(&spec),
            escape_free: vec![0.0; n],
            escaped: None,
            last_t: None,
            config,
            table,
        })
    }

    /// Switches the components from the next cycle on. The plan filter starts afresh
    /// when `plan_assist` comes on.
    pub fn set_policy(&mut self, policy: Policy) -> Result<(), AssistError> {
        if policy.plan_assist && self.filter.is_none() {
            self.filter = Some(self.config.assist.filter(self.table.paths())?);
        } else if !policy.plan_assist {
            self.filter = None;
        }
        if !policy.limits() {
            self.stopped = false;
        }
        self.config.policy = policy;
        Ok(())
    }

    /// Starts afresh (a new drive): forgets the memory, the recognition's
    /// posterior, the deflection's side, the hold and the last cycle's time.
    pub fn reset(&mut self) {
        self.memory.clear();
        if let Some(f) = self.filter.as_mut() {
            f.reset();
        }
        self.deflecting = DeflectionState::default();
        self.guiding = DeflectionState::default();
        self.stale = false;
        self.stopped = false;
        self.escaped = None;
        self.last_t = None;
    }

    /// The settings.
    pub fn config(&self) -> &AssistConfig {
        &self.config
    }

    /// The collision table.
    pub fn table(&self) -> &Arc<CollisionTable> {
        &self.table
    }

    /// Every path's collision-free time after the last perception [s].
    pub fn free_time(&self) -> &[f32] {
        &self.free_time
    }

    /// The local grid of the last perception.
    pub fn grid(&self) -> &Occupancy {
        &self.occ
    }

    /// The remembered points.
    pub fn memory(&self) -> &ScanMemory {
        &self.memory
    }

    /// The people's timed cells of the last perception.
    pub fn timed(&self) -> &[TimedCell] {
        &self.timed
    }

    /// Whether perception was stale at the last cycle.
    pub fn stale(&self) -> bool {
        self.stale
    }

    /// The plan filter of `plan_assist`.
    pub fn filter(&self) -> Option<&PlanFilter> {
        self.filter.as_ref()
    }

    /// Stage 1: [`Assistance::build_grid`], then [`Assistance::check_paths`].
    /// Returns whether perception is stale (a scanner silent for `stale_after`).
    pub fn perceive(&mut self, p: &Perception<'_>) -> bool {
        self.build_grid(p);
        self.check_paths()
    }

    /// Stage 1a: the local grid from the scans and the memory, and the people's
    /// timed cells (under any policy but `none`); notes whether perception is stale.
    pub fn build_grid(&mut self, p: &Perception<'_>) {
        let c = &self.config;
        self.stale = p
            .scans
            .iter()
            .any(|s| s.is_none_or(|s| p.t - s.t > c.stale_after))
            && p.t > c.stale_after;
        self.memory.update(p.t, p.odom, p.scans, p.people);
        let remembered = self.memory.is_on().then(|| self.memory.cloud());
        self.grid.build(
            p.odom,
            p.scans.iter().flatten().map(|s| s.cloud).chain(remembered),
            &mut self.occ,
        );
        if self.config.policy != Policy::NONE {
            let [v, vr, _] = self.config.limits;
            let body = self.radii.iter().copied().fold(0.0, f64::max);
            prediction::mark_people(
                &self.config.prediction,
                self.table.spec(),
                p.people,
                v.max(vr),
                body,
                &mut self.timed,
            );
            self.occ
                .set_timed(&self.timed)
                .expect("cells of the grid's own spec, ordered windows");
        } else if !self.timed.is_empty() {
            // The policy was switched off: no prediction left over from it.
            self.timed.clear();
            self.occ
                .set_timed(&[])
                .expect("no cells, no windows to refuse");
        }
        self.footprint = p.footprint.min(self.radii.len() - 1);
        self.velocity = p.velocity;
        self.odom = p.odom;
    }

    /// Stage 1b: every path's collision-free time on the grid, with the footprint of
    /// the posture given to [`Assistance::build_grid`]. Returns whether perception is
    /// stale.
    pub fn check_paths(&mut self) -> bool {
        self.table
            .query(
                &self.occ,
                self.footprint,
                &mut self.scratch,
                &mut self.free_time,
            )
            .expect("the grid and the output fit the table");
        self.encoded = false;
        self.stale
    }

    /// Stage 2: the haptic motor force at the stick's `deflection` [N] (0 without
    /// `haptic`, and with stale perception: never on old data).
    pub fn guidance_force(&mut self, deflection: [f64; 2]) -> [f64; 2] {
        if !self.config.policy.haptic || self.stale {
            return [0.0; 2];
        }
        if !self.encoded {
            let reach = self.radii[self.footprint];
            self.encoded = self
                .config
                .haptic
                .encode_into(
                    self.table.paths(),
                    &self.free_time,
                    &self.map,
                    reach,
                    &mut self.encoding,
                )
                .is_ok();
            if !self.encoded {
                return [0.0; 2];
            }
        }
        let force = self.config.haptic.force(deflection, &self.encoding).force;
        let target = self.deflected_stick(deflection);
        self.config.haptic.follow_force(force, deflection, target)
    }

    /// Where the stick would be to command the deflection's choice for the stick at
    /// `deflection` [1] (None where it is not deflected): the haptic pull's target.
    fn deflected_stick(&mut self, deflection: [f64; 2]) -> Option<[f64; 2]> {
        if self.config.haptic.follow <= 0.0 || self.config.deflection.reach <= 0.0 {
            return None;
        }
        let asked = self.map.command(deflection).ok()?;
        let posterior = match &self.filter {
            Some(f) if self.config.autonomy > 0.0 => f.posterior(),
            _ => &[][..],
        };
        let l = self
            .config
            .deflection
            .limit(
                &self.config.limiter,
                asked,
                self.table.paths(),
                &self.free_time,
                self.config.limits,
                posterior,
                &mut self.guiding,
            )
            .ok()?;
        if l.reason != LimitReason::Deflected {
            return None;
        }
        // The map is linear (no dead zone, exponent 1): invert it axis by axis.
        let [v, vr, w] = self.config.limits;
        let [cv, cw] = l.command;
        let fwd = if cv >= 0.0 { cv / v } else { cv / vr };
        Some([fwd.clamp(-1.0, 1.0), (cw / w).clamp(-1.0, 1.0)])
    }

    /// Stages 3 and 4: the recognition's update with the `joystick` deflection [1]
    /// `dt` [s] after the last, plan assistance's blend of the driver's `command`
    /// (v [m/s], ω [rad/s]), and the limiter with its deflection; with stale
    /// perception or a broken joystick signal (`bad_joystick`), a stop.
    pub fn decide(
        &mut self,
        joystick: [f64; 2],
        command: [f64; 2],
        bad_joystick: bool,
        dt: f64,
    ) -> Decided {
        let mut command = command;
        let mut recognised = None;
        let mut recognition = None;
        if let Some(f) = self.filter.as_mut() {
            recognition = f.update(joystick, &self.free_time, dt).ok();
            // Blend toward the recognised plan by how sure the recognition is.
            if recognition == Some(FilterStatus::Updated) {
                let k = f.most_likely();
                recognised = Some(k);
                let p = f.posterior()[k];
                let plan = self.table.paths().paths()[k];
                let [v, vr, w_max] = self.config.limits;
                let target = [plan.v.clamp(-vr, v), plan.omega.clamp(-w_max, w_max)];
                let w = self.config.autonomy * p;
                command = [
                    (1.0 - w) * command[0] + w * target[0],
                    (1.0 - w) * command[1] + w * target[1],
                ];
            }
        }
        let mut out = Decided {
            command,
            limit: None,
            why: "",
            began_stop: false,
            recognised,
            recognition,
        };
        if self.config.policy.limits() || bad_joystick {
            // Never on old or invalid data: a broken joystick signal or stale
            // perception brakes (the chair's own braking limits take it to a stop);
            // otherwise only what can stop in time.
            // Only the cycle right after an escape may go on along it.
            let escaped = self.escaped.take();
            let (limited, why) = if bad_joystick {
                ([0.0, 0.0], "invalid joystick signal")
            } else if self.stale {
                ([0.0, 0.0], "stale perception")
            } else {
                // The recognition leans the deflection only where it may act on the
                // command (autonomy 0 is advice only: the limiter's own choice).
                let posterior = match &self.filter {
                    Some(f) if self.config.autonomy > 0.0 => f.posterior(),
                    _ => &[][..],
                };
                match self.config.deflection.limit(
                    &self.config.limiter,
                    command,
                    self.table.paths(),
                    &self.free_time,
                    self.config.limits,
                    posterior,
                    &mut self.deflecting,
                ) {
                    Ok(l) => {
                        let mut l = self.along_current(l);
                        // The escape checks a start from rest: a chair still
                        // braking first stops (its motors would carry it past the
                        // length checked).
                        let [mv, mw] = self.velocity;
                        let at_rest = mv.abs() < 0.02 && mw.abs() < 0.05;
                        // A chair already leaving along the escape's curve may go on
                        // along it: the check then covers its stopping distance from
                        // the speed it has.
                        let along = escaped.filter(|_| !at_rest).and_then(|k| {
                            let p = self.table.paths().paths()[k];
                            escape::Moving::on(&p, self.velocity, &self.config.escape)
                                .map(|speed| escape::Moving { path: k, speed })
                        });
                        if l.reason == LimitReason::Blocked
                            && (at_rest || along.is_some())
                            && self.config.escape.is_on()
                        {
                            l = self.escape(command, along).unwrap_or(l);
                        }
                        self.escaped = match l.reason {
                            LimitReason::Escaped => l.path,
                            _ => None,
                        };
                        out.limit = Some(l);
                        (
                            l.command,
                            if l.reason == LimitReason::Blocked {
                                "blocked"
                            } else {
                                ""
                            },
                        )
                    }
                    Err(_) => ([0.0, 0.0], "invalid command"),
                }
            };
            let stopping =
                !why.is_empty() && (bad_joystick || command[0] != 0.0 || command[1] != 0.0);
            out.began_stop = stopping && !self.stopped;
            self.stopped = stopping;
            out.why = why;
            out.command = limited;
        }
        out
    }

    /// A chair told to reverse its direction of travel (or to stop) cannot leave the
    /// curve it is on at once: it first brakes along that curve (its motors lag
    /// behind the command), so when it could not stop within the current curve's
    /// free length at the speed it has (the limiter on the measured velocity), it
    /// slows along that curve instead; otherwise `l` stands. Changes of curve in the
    /// same direction of travel are left to the limiter's margin.
    fn along_current(&self, l: Limited) -> Limited {
        let [v, _] = self.velocity;
        if v.abs() < 0.02 || l.command[0] * v > 0.0 {
            return l;
        }
        match self
            .config
            .limiter
            .limit(self.velocity, self.table.paths(), &self.free_time)
        {
            Ok(cur) if cur.reason != LimitReason::Free => cur,
            _ => l,
        }
    }

    /// The release from contact ([`escape`]) for the blocked command `asked`
    /// (v [m/s], ω [rad/s]): the points each scanner's latest scan shows near the
    /// footprint, the table on the grid without their cells, and the curves tried
    /// against the points. Remembered points stay in the grid: they carry the
    /// odometry's drift, which the escape's millimetres cannot allow for (a chair
    /// whose contact only the memory holds stays held). None when the memory is off
    /// (it holds the latest scans), no point is near, or no curve passes.
    fn escape(&mut self, asked: [f64; 2], along: Option<escape::Moving>) -> Option<Limited> {
        let fp = &self.table.footprints()[self.footprint];
        let clouds = self.memory.latest();
        self.escaping
            .gather(&self.config.escape, fp, self.odom, clouds);
        if self.escaping.points.is_empty() {
            return None;
        }
        // The grid without the contact points' cells (the people's timed cells stay):
        // each point's cell, and its neighbour where it lies within 0.1 mm of a side
        // (the grid builder rounds in f32).
        let spec = *self.table.spec();
        let near = &mut self.escaping.cells;
        near.clear();
        for q in &self.escaping.points {
            for dx in [-1e-4, 0.0, 1e-4] {
                for dy in [-1e-4, 0.0, 1e-4] {
                    near.extend(spec.cell_of([q[0] + dx, q[1] + dy]));
                }
            }
        }
        near.sort_unstable();
        near.dedup();
        let cells = self.escape_occ.cells_mut();
        cells.clear();
        cells.extend(
            self.occ
                .cells()
                .iter()
                .copied()
                .filter(|c| near.binary_search(c).is_err()),
        );
        self.escape_occ.set_timed(self.occ.timed()).ok()?;
        self.table
            .query(
                &self.escape_occ,
                self.footprint,
                &mut self.scratch,
                &mut self.escape_free,
            )
            .ok()?;
        escape::Attempt {
            esc: &self.config.escape,
            limiter: &self.config.limiter,
            paths: self.table.paths(),
            free_time: &self.escape_free,
            footprint: fp,
            limits: self.config.limits,
            resolution: spec.resolution,
            along,
        }
        .run(asked, &mut self.escaping)
    }

    /// One whole cycle: perception, the haptic force at the joystick's deflection,
    /// recognition and control. Refuses non-finite or out-of-range input and time
    /// going backwards with a named error, and then brakes (a zero command); stale
    /// perception brakes too. Allocates nothing once warm, but for the error text and,
    /// under `visual`, the screen.
    pub fn update(&mut self, input: &AssistInput<'_>, out: &mut AssistOutput) -> Status {
        out.error.clear();
        out.why.clear();
        match self.check(input) {
            Ok(dt) => {
                let p = &input.perception;
                self.last_t = Some(p.t);
                self.perceive(p);
                out.force = self.guidance_force(input.joystick);
                let asked = self
                    .map
                    .command(input.joystick)
                    .expect("a finite deflection in [−1, 1]");
                let d = self.decide(input.joystick, asked, false, dt);
                out.command = d.command;
                out.plan = self.filter.as_ref().map(|f| f.most_likely());
                out.limit = d.limit.map(|l| l.reason);
                out.why.push_str(d.why);
                out.free_time.clear();
                out.free_time.extend_from_slice(&self.free_time);
                out.screen.clear();
                if self.config.policy.visual {
                    if let Ok(s) = visual::sector_lengths(
                        self.table.paths(),
                        &self.free_time,
                        self.config.screen.sectors,
                    ) {
                        out.screen = s;
                    }
                }
                if self.stale || d.why == "invalid command" {
                    Status::Braking
                } else {
                    Status::Assisting
                }
            }
            Err(e) => {
                out.error = e.to_string();
                out.command = [0.0, 0.0];
                out.force = [0.0, 0.0];
                out.limit = None;
                out.why.push_str("invalid input");
                self.stopped = true;
                Status::InvalidInput
            }
        }
    }

    /// Checks a cycle's input; returns the time since the last cycle [s].
    fn check(&self, input: &AssistInput<'_>) -> Result<f64, AssistError> {
        let p = &input.perception;
        let bad = |what: String| Err(AssistError::BadInput(what));
        if !p.t.is_finite() {
            return bad(format!("time {}", p.t));
        }
        if let Some(last) = self.last_t {
            if p.t < last {
                return Err(AssistError::TimeBackwards { now: p.t, last });
            }
        }
        let o = p.odom;
        if ![o.x, o.y, o.theta].iter().all(|x| x.is_finite()) {
            return bad(format!("odometry pose ({}, {}, {})", o.x, o.y, o.theta));
        }
        if !p.velocity.iter().all(|x| x.is_finite()) {
            return bad(format!("velocity {:?}", p.velocity));
        }
        if !input
            .joystick
            .iter()
            .all(|x| x.is_finite() && x.abs() <= 1.0)
        {
            return bad(format!(
                "joystick {:?} must be finite and in [−1, 1]",
                input.joystick
            ));
        }
        if p.footprint >= self.radii.len() {
            return bad(format!(
                "footprint {} of a table with {}",
                p.footprint,
                self.radii.len()
            ));
        }
        for (k, s) in p.scans.iter().enumerate() {
            let Some(s) = s else { continue };
            let c = &s.cloud;
            if !(s.t.is_finite() && s.t <= p.t) {
                return bad(format!("scan {k}: time {} (now {})", s.t, p.t));
            }
            if c.xs.len() != c.ys.len() {
                return bad(format!(
                    "scan {k}: {} x and {} y coordinates",
                    c.xs.len(),
                    c.ys.len()
                ));
            }
            if ![c.pose.x, c.pose.y, c.pose.theta]
                .iter()
                .all(|x| x.is_finite())
            {
                return bad(format!("scan {k}: pose not finite"));
            }
            if let Some(i) =
                c.xs.iter()
                    .zip(c.ys)
                    .position(|(x, y)| !(x.is_finite() && y.is_finite()))
            {
                return bad(format!("scan {k}: point {i} not finite"));
            }
            if let Some(b) = &s.beams {
                if let Some(i) = b.ranges.iter().position(|r| r.is_nan() || *r < 0.0) {
                    return bad(format!("scan {k}: range {i} is {}", b.ranges[i]));
                }
                if !(b.increment.is_finite() && b.angle_min.is_finite() && b.range_max.is_finite())
                {
                    return bad(format!("scan {k}: beam geometry not finite"));
                }
            }
        }
        for (k, q) in p.people.iter().enumerate() {
            if ![q.pos[0], q.pos[1], q.vel[0], q.vel[1], q.radius]
                .iter()
                .all(|x| x.is_finite())
                || q.radius < 0.0
            {
                return bad(format!("person {k}: not finite, or a negative radius"));
            }
        }
        Ok(self.last_t.map_or(0.0, |l| p.t - l))
    }
}
