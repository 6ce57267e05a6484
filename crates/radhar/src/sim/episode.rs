//! Closed-loop episodes: a scenario stepped with a driver and a control input at a
//! fixed tick, deterministic given the seed.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::assist::{
    AssistConfig, Assistance, Escape, Memory, Perception, ScanBeams, ScanView, TrackedPerson,
};
pub use crate::assist::{
    PlanAssist, Policy, Prediction, Screen, DEFAULT_AUTONOMY, POLICY_COMPONENTS,
};
use crate::collision::{CollisionTable, QueryScratch};
use crate::control::{visual, Deflection, HapticGuidance, Joystick, JoystickParams, SafetyLimiter};
use crate::geometry::{Footprint, Point, Pose2};
use crate::grid::{Occupancy, TimedCell};
use crate::params::{check, within, Checked, ParamError};
use crate::recognition::score::{Tally, DEFAULT_DELTA};
use crate::recognition::{plan_commands, FilterStatus, PlanFilter};

use super::chair::{wrap, ChairParams, ChairState};
use super::driver::{DriverModel, DriverParams, DriverView};
use super::navigation::NavigationField;
use super::people::Person;
use super::scenario::{Direction, Scenario, Success};
use super::sensors::{Cloud, LocalGridBuilder, Odometry, OdometryParams, Scanner, ScannerParams};
use super::signal_map::SignalMap;
use super::world::World;
use super::SimError;

/// Settings of an episode.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EpisodeConfig {
    /// Control ticks per second [Hz].
    pub tick_hz: f64,
    /// Seed of every random source.
    pub seed: u64,
    /// The chair.
    pub chair: ChairParams,
    /// Its laser scanners (each at its own rate).
    pub scanners: Vec<ScannerParams>,
    /// Odometry noise.
    pub odometry: OdometryParams,
    /// Perception is stale when a scanner has not delivered for this long [s].
    pub stale_after: f64,
    /// Stop at the first collision; otherwise count collisions and go on.
    pub stop_on_collision: bool,
    /// Resolution of the rasterised world [m].
    pub world_resolution: f64,
    /// The driver.
    pub driver: DriverParams,
    /// Resolution of the driver's navigation field [m].
    pub nav_resolution: f64,
    /// Clearance the driver's way keeps from obstacles [m].
    pub nav_clearance: f64,
    /// The shared-control policy between the joystick and the motors.
    pub policy: Policy,
    /// The safety limiter's parameters (policies `safety_limiter` and `plan_assist`).
    pub limiter: SafetyLimiter,
    /// The deflection the limiter steers with when the curve asked for is blocked.
    pub deflection: Deflection,
    /// The release from contact where the limiter blocks every way.
    pub escape: Escape,
    /// The local map's memory of obstacle points out of the scanners' sight.
    pub memory: Memory,
    /// Plan-based assistance (policy `plan_assist`).
    pub assist: PlanAssist,
    /// The haptic stick (policy `haptic`).
    pub joystick: JoystickParams,
    /// The haptic guidance's force (policy `haptic`).
    pub haptic: HapticGuidance,
    /// The visual-guidance screen (policy `visual`).
    pub screen: Screen,
    /// The people around the chair as timed obstacles (every policy but `none`).
    pub prediction: Prediction,
    /// Rate at which a plan filter that does not act scores the recognition of the
    /// driver's plan under any policy [Hz] (0: off; then only `plan_assist`'s own
    /// filter is scored). It uses `assist`'s user model and prior.
    pub score_recognition_hz: f64,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            tick_hz: 100.0,
            seed: 0,
            chair: ChairParams::default(),
            scanners: ScannerParams::radhar_three(),
            odometry: OdometryParams::default(),
            stale_after: 0.5,
            stop_on_collision: true,
            world_resolution: 0.02,
            driver: DriverParams::default(),
            nav_resolution: 0.05,
            nav_clearance: 0.3,
            policy: Policy::NONE,
            limiter: SafetyLimiter::default(),
            deflection: Deflection::default(),
            escape: Escape::default(),
            memory: Memory::default(),
            assist: PlanAssist::default(),
            joystick: JoystickParams::default(),
            haptic: HapticGuidance::default(),
            screen: Screen::default(),
            prediction: Prediction::default(),
            score_recognition_hz: 0.0,
        }
    }
}

/// The state of an episode after a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Going on.
    Running,
    /// The success condition is met.
    Succeeded,
    /// The time limit passed.
    TimedOut,
    /// Stopped at the first collision.
    Collided,
    /// The input was refused (NaN, infinite or out of range) and nothing was integrated.
    InvalidInput,
    /// The episode had already ended; nothing was done.
    Finished,
}

impl Status {
    /// Name, as in logs.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Running => "running",
            Status::Succeeded => "succeeded",
            Status::TimedOut => "timed_out",
            Status::Collided => "collided",
            Status::InvalidInput => "invalid_input",
            Status::Finished => "finished",
        }
    }

    /// Whether the episode is over.
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            Status::Succeeded | Status::TimedOut | Status::Collided | Status::Finished
        )
    }
}

/// The driver's posture, as the chair observes it (RADHAR watches it with a Kinect).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Posture {
    /// Sitting in the chair.
    Upright,
    /// Left arm hanging outside the chair.
    ArmOutLeft,
}

impl Posture {
    /// Name, as in logs.
    pub fn as_str(self) -> &'static str {
        match self {
            Posture::Upright => "upright",
            Posture::ArmOutLeft => "arm_out_left",
        }
    }
}

/// What the caller gives each tick; all optional.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInput {
    /// Joystick deflection [forward, turn] in [−1, 1] from outside (a person, a
    /// Python driver, a learner); `None` lets the episode's driver model move it.
    pub joystick: Option<[f64; 2]>,
    /// The executed command (v [m/s], ω [rad/s]) chosen by a control policy; `None`
    /// drives the joystick's command directly.
    pub command: Option<[f64; 2]>,
    /// The plan an outside driver means (index into the path set), so that the
    /// recognition is scored against it; ignored without `joystick` (the driver
    /// model says its own). `None` with `joystick`: the update is counted as
    /// unscored ([`Metrics::recognition_unscored`]).
    pub meant_plan: Option<usize>,
}

/// A contact of the chair's true footprint with the world or a person.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Contact {
    /// Time [s].
    pub t: f64,
    /// Where [m, world frame].
    pub at: Point,
    /// The chair's speed then [m/s].
    pub speed: f64,
    /// What was hit: `world` or the person's name.
    pub with: String,
}

/// An episode event.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Event {
    /// Time [s].
    pub t: f64,
    /// `contact`, `goal`, `succeeded`, `timed_out`, `stale_perception`, `perception_back`,
    /// `assistance_stop` (the policy started holding the chair against the joystick;
    /// `detail` says why).
    pub kind: &'static str,
    /// Where [m, world].
    pub at: Point,
    /// Chair speed [m/s].
    pub speed: f64,
    /// Details (what was hit, which goal).
    pub detail: String,
}

/// What a tick produced. Reused between ticks: allocates nothing once warm.
///
/// As a record (the Python binding's dict, an episode log's tick) its fields are
/// [`crate::sim::TICK_FIELDS`], where `guidance_force` is named `force`.
#[derive(Debug, Clone, Default)]
pub struct StepOutput {
    /// Time at the end of the tick [s].
    pub t: f64,
    /// True pose [m, m, rad].
    pub pose: Pose2,
    /// Odometry estimate [m, m, rad].
    pub odom: Pose2,
    /// Speed and turn rate [m/s, rad/s].
    pub velocity: [f64; 2],
    /// Joystick deflection [forward, turn], [−1, 1].
    pub joystick: [f64; 2],
    /// The joystick's command [m/s, rad/s].
    pub user_command: [f64; 2],
    /// Where the driver's hand aims the stick [forward, turn], [−1, 1]: the
    /// deflection itself unless a haptic motor pushes it.
    pub aim: [f64; 2],
    /// The driver's hand force on the stick [N] (mean over the tick).
    pub hand_force: f64,
    /// The haptic guidance's motor force [N] (forward, turn); 0 without `haptic`.
    pub guidance_force: [f64; 2],
    /// The executed command [m/s, rad/s].
    pub command: [f64; 2],
    /// The plan the driver model means (index into the path set; −1 none, or when
    /// the joystick came from outside).
    pub intended_plan: i32,
    /// Observed posture.
    pub posture: Option<Posture>,
    /// Collision-free time of every path on the scan-built local grid [s], with the
    /// observed posture's footprint, at the start of the tick; with a policy, the
    /// walking people at their predicted positions count too ([`Prediction`]).
    pub free_time: Vec<f32>,
    /// Occupied cells of that local grid.
    pub occupied_cells: usize,
    /// Bit k set when scanner k delivered a scan this tick.
    pub scans: u32,
    /// Some scanner has not delivered for longer than the stale limit.
    pub perception_stale: bool,
    /// Clearance of the true footprint to the world and people [m].
    pub clearance: f64,
    /// Index of the goal being driven to.
    pub goal: usize,
    /// Events of this tick.
    pub events: Vec<Event>,
}

/// Wall-clock time [s] spent in each phase of [`Episode::step`], summed over the ticks
/// stepped since [`Episode::set_profiling`] switched it on (restarts included), for
/// finding where a tick's time goes. Off by default: then nothing is timed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, Default)]
pub struct PhaseTimes {
    /// Ticks timed.
    pub ticks: u64,
    /// The scanners: ray casts against the world and the people, noise, dropout [s].
    pub scanners: f64,
    /// The local grid from the scans, and the people's predicted cells under a
    /// policy [s].
    pub local_grid: f64,
    /// The collision check of every path on the local grid [s].
    pub query: f64,
    /// The driver model (what it sees, its decisions, its hand) and the shared
    /// control [s].
    pub driver_and_control: f64,
    /// The chair's motion, odometry, people, contacts, metrics and goals [s].
    pub motion: f64,
}

/// A stopwatch over consecutive phases of a tick.
struct Laps(std::time::Instant);

impl Laps {
    /// Seconds since the last lap (or the start), and starts the next.
    fn lap(&mut self) -> f64 {
        let now = std::time::Instant::now();
        let s = (now - self.0).as_secs_f64();
        self.0 = now;
        s
    }
}

/// Metrics of a whole episode.
#[derive(Debug, Clone, PartialEq, serde::Serialize, Default)]
pub struct Metrics {
    /// The success condition was met.
    pub success: bool,
    /// Time to success [s], if it succeeded.
    pub completion_time: Option<f64>,
    /// Simulated time [s].
    pub duration: f64,
    /// Number of collisions (contacts that began).
    pub collisions: u32,
    /// Time of the first collision [s].
    pub first_collision: Option<f64>,
    /// Least clearance of the true footprint [m].
    pub min_clearance: f64,
    /// Distance driven by the drive-axle midpoint [m].
    pub path_length: f64,
    /// Root-mean-square jerk of the forward motion [m/s³].
    pub jerk_rms: f64,
    /// Goals reached.
    pub goals_reached: usize,
    /// The driver's effort: mean hand force on the joystick [N] (the force that
    /// holds the deflection against the centring spring, plus what it takes against
    /// a haptic motor).
    pub effort: f64,
    /// Mean haptic guidance force [N].
    pub guidance_force: f64,
    /// Mean distance between the command the driver aims at and the executed one
    /// [1], each axis as a share of the chair's limit.
    pub disagreement: f64,
    /// Times the assistance began to intervene: to change the command by more than
    /// [`INTERVENTION`] or to push the stick harder than [`INTERVENTION`] × its
    /// largest force.
    pub interventions: u32,
    /// Time spent intervening [s].
    pub intervention_time: f64,
    /// Mean strength of the interventions [1]: the larger of the command's change and
    /// the guidance force as a share of its largest, over the ticks intervening.
    pub intervention_strength: f64,
    /// Share of recognition updates on which the plan the driver means is strictly
    /// the most probable [1] (ties count against it), of the scoring filter when
    /// `score_recognition_hz` is set, else of `plan_assist`'s own. All the
    /// `recognition_` scores are [`crate::recognition::score`]'s (the rule of
    /// `radhar.recognition.score`), against the driver model's meant plan or the one
    /// an outside driver says it means ([`StepInput::meant_plan`]), over the updates
    /// that had one and were not blocked; `None` when nothing recognises or no update
    /// was scored.
    pub recognition_top1: Option<f64>,
    /// Mean posterior probability of the plan the driver means [1].
    pub recognition_mass: Option<f64>,
    /// Share of updates whose most probable plan (strictly) commands within δ =
    /// [`crate::recognition::score::DEFAULT_DELTA`] of the meant plan [1], commands as
    /// deflections normalised by the chair's limits.
    pub recognition_top1_within: Option<f64>,
    /// Mean posterior mass of the plans commanding within δ of the meant plan [1].
    pub recognition_mass_within: Option<f64>,
    /// Mean expected command error [1, deflection]: the posterior-weighted
    /// normalised distance of each plan's command to the meant plan's.
    pub recognition_command_error: Option<f64>,
    /// Updates scored [1] (with a meant plan, not blocked); `None` when nothing
    /// recognises.
    pub recognition_ticks: Option<u64>,
    /// Updates with a meant plan on which every plan was blocked [1]: counted apart,
    /// in no score.
    pub recognition_blocked: Option<u64>,
    /// Updates with no meant plan [1]: an outside driver that did not say what it
    /// means (or before the driver model's first decision). Not scored.
    pub recognition_unscored: Option<u64>,
}

/// Threshold of an intervention [1] (see [`Metrics::interventions`]).
pub const INTERVENTION: f64 = 0.05;
/// The executed command is the joystick's, for the driver's learning of its signal
/// map, when they differ by less than this [1, shares of the chair's limits summed]:
/// a driver does not see the limiter's smallest trims.
const UNCHANGED: f64 = 1e-3;

/// Sums behind the per-tick means of [`Metrics`].
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    ticks: u64,
    effort: f64,
    force: f64,
    disagreement: f64,
    intervening: bool,
    intervention_ticks: u64,
    strength: f64,
}

/// The recognition's scores: the one scorer's tally, and the updates it could not
/// score.
#[derive(Debug, Clone)]
struct RecognitionSums {
    tally: Tally,
    unscored: u64,
}

impl RecognitionSums {
    /// Scores one update that said `status`, with `posterior`, against the plan
    /// meant (`meant`: −1 for none): a blocked update is counted apart, one
    /// without a meant plan as unscored.
    fn score(&mut self, status: FilterStatus, posterior: &[f64], meant: i32) {
        match (usize::try_from(meant), status) {
            (Err(_), _) => self.unscored += 1,
            (Ok(_), FilterStatus::AllBlocked) => self.tally.add_blocked(),
            (Ok(k), _) => self.tally.add(posterior, k),
        }
    }
}

/// A scenario stepped with a driver at a fixed tick.
///
/// ```no_run
/// use std::sync::Arc;
/// use radhar::sim::{Episode, EpisodeConfig, Scenario, StepInput, StepOutput};
/// let s = Scenario::load("scenarios/doorway.yaml".as_ref()).unwrap();
/// let table = Arc::new(Episode::default_table().unwrap());
/// let mut ep = Episode::new(&s, EpisodeConfig::default(), table).unwrap();
/// let mut out = StepOutput::default();
/// while !ep.step(&StepInput::default(), &mut out).is_terminal() {}
/// println!("{:?}", ep.metrics());
/// ```
pub struct Episode {
    scenario: Scenario,
    config: EpisodeConfig,
    world: Arc<World>,
    table: Arc<CollisionTable>,
    footprints: Vec<Footprint>,
    pieces: Vec<Vec<Vec<Point>>>,
    outlines: Vec<Vec<Point>>,
    chair: ChairState,
    odom: Odometry,
    scanners: Vec<Scanner>,
    people: Vec<Person>,
    driver: DriverModel,
    /// Between the driver model's hand and the joystick signal.
    signal_map: SignalMap,
    /// The way to each goal, built when first needed; shared with restarts, which
    /// have the same world, goals and settings.
    fields: Vec<Option<Arc<NavigationField>>>,
    /// The assistance: perception, guidance, recognition and control.
    assistance: Assistance,
    /// The walking people, in the robot frame, as a perfect tracker gives them.
    tracked: Vec<TrackedPerson>,
    /// The scoring filter, which does not act, and its period [ticks].
    scorer: Option<(PlanFilter, u64)>,
    goal: usize,
    tick: u64,
    dt: f64,
    rng_scan: ChaCha8Rng,
    rng_odom: ChaCha8Rng,
    rng_screen: ChaCha8Rng,
    scratch: QueryScratch,
    eye_grid: LocalGridBuilder,
    eye_occ: Occupancy,
    eye_xs: Vec<f32>,
    eye_ys: Vec<f32>,
    eye_dirs: Vec<Point>,
    eye_hits: Vec<f64>,
    driver_free: Vec<f32>,
    status: Status,
    in_contact: bool,
    stale: bool,
    metrics: Metrics,
    sums: Sums,
    /// The recognition's scores (reported while a filter runs or once one scored).
    recognition: RecognitionSums,
    jerk_sum: f64,
    prev_accel: f64,
    /// Phase times, while profiling is on.
    profile: Option<PhaseTimes>,
    /// The haptic stick.
    stick: Joystick,
    /// The screen as last drawn [m per sector] and read [s per path].
    screen: Vec<f64>,
    screen_free: Vec<f32>,
    next_glance: f64,
    /// (t [s], x [m], y [m], θ [rad]) every [`TRAJECTORY_PERIOD`].
    trajectory: Vec<[f64; 4]>,
}

/// The period at which an episode keeps its trajectory [s].
pub const TRAJECTORY_PERIOD: f64 = 0.1;

impl Episode {
    /// The paper's 1000 paths, the default chair upright and with the left arm out,
    /// on the paper's 2 cm local grid: the table episodes use by default (built in
    /// about a quarter of a second; share it between episodes).
    pub fn default_table() -> Result<CollisionTable, SimError> {
        Self::table_for(&super::ChairPreset::default_chair())
    }

    /// The table episodes of the chair `preset` use: the paper's 1000 paths, the
    /// chair's footprints upright and with the left arm out, on the paper's 2 cm
    /// local grid.
    pub fn table_for(preset: &super::ChairPreset) -> Result<CollisionTable, SimError> {
        Ok(CollisionTable::build(
            &crate::paths::PathSet::paper_1000(),
            &preset.footprints,
            &crate::grid::GridSpec::paper(),
        )?)
    }

    /// An episode of `scenario` with `config`, checking plans with `table` (footprint
    /// 0 upright, footprint 1, if any, with the arm out). Rasterises the world.
    pub fn new(
        scenario: &Scenario,
        config: EpisodeConfig,
        table: Arc<CollisionTable>,
    ) -> Result<Self, SimError> {
        // Before the world is rasterised at `world_resolution`.
        config.validate()?;
        let world = Arc::new(World::from_scenario(scenario, config.world_resolution)?);
        Self::with_world(scenario, config, table, world)
    }

    /// As [`Episode::new`] on an already rasterised world (shared between episodes).
    pub fn with_world(
        scenario: &Scenario,
        config: EpisodeConfig,
        table: Arc<CollisionTable>,
        world: Arc<World>,
    ) -> Result<Self, SimError> {
        let fields = vec![None; scenario.goals.len()];
        Self::assemble(scenario, config, table, world, fields)
    }

    /// [`Episode::with_world`] with the navigation fields already built (`None`
    /// where not yet) for this scenario's goals, world and settings.
    fn assemble(
        scenario: &Scenario,
        config: EpisodeConfig,
        table: Arc<CollisionTable>,
        world: Arc<World>,
        fields: Vec<Option<Arc<NavigationField>>>,
    ) -> Result<Self, SimError> {
        debug_assert_eq!(fields.len(), scenario.goals.len());
        config.validate()?;
        // What needs the table: the recognition's models against its paths (checked
        // whether or not a filter runs).
        config
            .assist
            .validate_models(table.paths())
            .map_err(|e| e.within("assist"))?;
        let assistance = Assistance::new(table.clone(), config.assistance()).map_err(sim_config)?;
        let r = config.score_recognition_hz;
        let scorer = if r > 0.0 {
            let f = config.assist.filter(table.paths()).map_err(sim_config)?;
            Some((f, ((config.tick_hz / r).round() as u64).max(1)))
        } else {
            None
        };
        let lim = config.chair;
        let commands = plan_commands(table.paths(), [lim.v_max, lim.v_reverse_max, lim.omega_max]);
        let recognition = RecognitionSums {
            tally: Tally::new(Some(commands), DEFAULT_DELTA)
                .map_err(|e| SimError::Config(e.to_string()))?
                .without_per_tick(),
            unscored: 0,
        };
        let footprints = table.footprints().to_vec();
        let pieces = footprints.iter().map(Footprint::convex_pieces).collect();
        let outlines = footprints
            .iter()
            .map(|f| World::outline(f, 2.0 * config.world_resolution))
            .collect();
        let spec = *table.spec();
        let seed = config.seed;
        let stream = |k: u64| {
            let mut r = ChaCha8Rng::seed_from_u64(seed);
            r.set_stream(k);
            r
        };
        let start = scenario.start;
        let n = table.len();
        let stick = Joystick::new(config.joystick)
            .map_err(|e| SimError::Config(format!("joystick.{e}")))?;
        let nav_check = config.nav_resolution;
        let mut ep = Self {
            stick,
            screen: Vec::new(),
            screen_free: vec![0.0; n],
            next_glance: 0.0,
            trajectory: vec![[0.0, start.x, start.y, start.theta]],
            sums: Sums::default(),
            recognition,
            scanners: config.scanners.iter().cloned().map(Scanner::new).collect(),
            people: scenario.people.iter().map(Person::new).collect(),
            driver: DriverModel::new(config.driver.clone(), stream(3)),
            signal_map: config.driver.signal_map(),
            fields,
            assistance,
            tracked: Vec::new(),
            scorer,
            goal: 0,
            tick: 0,
            dt: 1.0 / config.tick_hz,
            rng_scan: stream(1),
            rng_odom: stream(2),
            rng_screen: stream(4),
            scratch: QueryScratch::default(),
            eye_grid: LocalGridBuilder::new(spec),
            eye_occ: Occupancy::empty(&spec),
            eye_xs: Vec::new(),
            eye_ys: Vec::new(),
            eye_dirs: Vec::new(),
            eye_hits: Vec::new(),
            driver_free: vec![0.0; n],
            status: Status::Running,
            in_contact: false,
            stale: false,
            metrics: Metrics {
                min_clearance: f64::INFINITY,
                ..Metrics::default()
            },
            jerk_sum: 0.0,
            prev_accel: 0.0,
            profile: None,
            chair: ChairState {
                pose: start,
                ..ChairState::default()
            },
            odom: Odometry { pose: start },
            scenario: scenario.clone(),
            config,
            world,
            table,
            footprints,
            pieces,
            outlines,
        };
        // Every goal's field has the same grid (the world's extent at
        // `nav_resolution`): the first one built shows that it fits.
        ep.field(0).map_err(|e| {
            ParamError::new(
                "nav_resolution",
                nav_check,
                format!("must give a grid that covers the world ({e})"),
            )
        })?;
        Ok(ep)
    }

    /// Switches the shared-control policy from the next tick on (a person trying
    /// the assistances while driving). The plan filter starts afresh when
    /// `plan_assist` comes on; the haptic stick keeps its state.
    pub fn set_policy(&mut self, policy: Policy) -> Result<(), SimError> {
        self.assistance.set_policy(policy).map_err(sim_config)?;
        self.config.policy = policy;
        Ok(())
    }

    /// A fresh episode of the same scenario, configuration, table and world. It
    /// shares the navigation fields built so far (they depend on nothing else) and
    /// carries the phase times on while profiling.
    pub fn restarted(&self) -> Self {
        let mut ep = Self::assemble(
            &self.scenario,
            self.config.clone(),
            self.table.clone(),
            self.world.clone(),
            self.fields.clone(),
        )
        .expect("the settings were valid when this episode was made");
        ep.profile = self.profile;
        ep
    }

    /// Switches the timing of each phase of a tick on (from zero) or off; see
    /// [`PhaseTimes`]. A restart carries the sums on.
    pub fn set_profiling(&mut self, on: bool) {
        self.profile = on.then(PhaseTimes::default);
    }

    /// The phase times summed since profiling was switched on; `None` when off.
    pub fn phase_times(&self) -> Option<PhaseTimes> {
        self.profile
    }

    /// Adds the time since the last lap to one phase, when profiling.
    #[inline]
    fn lap(&mut self, laps: &mut Option<Laps>, phase: fn(&mut PhaseTimes) -> &mut f64) {
        if let (Some(l), Some(p)) = (laps.as_mut(), self.profile.as_mut()) {
            *phase(p) += l.lap();
        }
    }

    /// Builds the way to goal `k` if not yet built; an error when its grid does not
    /// fit (checked for goal 0 when the episode is made; the others share its grid).
    fn field(&mut self, k: usize) -> Result<(), crate::grid::GridError> {
        if self.fields[k].is_none() {
            let g = self.scenario.goals[k].pose;
            self.fields[k] = Some(Arc::new(NavigationField::new(
                &self.world,
                [g.x, g.y],
                self.config.nav_resolution,
                self.config.nav_clearance,
            )?));
        }
        Ok(())
    }

    /// [`Episode::field`] for a goal after the first, whose grid is goal 0's.
    fn next_field(&mut self, k: usize) {
        self.field(k)
            .expect("every goal's field has goal 0's grid, built when the episode was made");
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The configuration.
    pub fn config(&self) -> &EpisodeConfig {
        &self.config
    }

    /// The rasterised world.
    pub fn world(&self) -> &Arc<World> {
        &self.world
    }

    /// The collision table plans are checked with.
    pub fn table(&self) -> &Arc<CollisionTable> {
        &self.table
    }

    /// The chair's true state.
    pub fn chair(&self) -> &ChairState {
        &self.chair
    }

    /// The posterior over the paths [1] of the plan filter that acts on the chair
    /// (plan assistance's, updated in every tick's [`Episode::step`]); None when no
    /// policy with `plan_assist` runs. What a display of the recognition shows, rather
    /// than a second filter of its own.
    pub fn acting_posterior(&self) -> Option<&[f64]> {
        self.assistance.filter().map(|f| f.posterior())
    }

    /// The people.
    pub fn people(&self) -> &[Person] {
        &self.people
    }

    /// The scanners and their latest scans.
    pub fn scanners(&self) -> &[Scanner] {
        &self.scanners
    }

    /// The driver model (its learned inverse of the signal map, its plan).
    pub fn driver(&self) -> &DriverModel {
        &self.driver
    }

    /// Collision-free time of each path as the driver last saw the scene [s].
    pub fn driver_free_time(&self) -> &[f32] {
        &self.driver_free
    }

    /// The odometry's pose estimate now [m, m, rad] (the frame the scans are kept in).
    pub fn odometry(&self) -> crate::geometry::Pose2 {
        self.odom.pose
    }

    /// The occupied cells of the scan-built local grid of the last tick.
    pub fn local_grid(&self) -> &Occupancy {
        self.assistance.grid()
    }

    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.tick as f64 * self.dt
    }

    /// The plan whose command is nearest to `command` (v [m/s], ω [rad/s]), in the
    /// recognition's command space (deflections normalised by the chair's limits,
    /// [`crate::recognition::score`]): the meant plan of an outside driver that says
    /// the command it means. `None` for a non-finite command.
    pub fn nearest_plan(&self, command: [f64; 2]) -> Option<usize> {
        let lim = &self.config.chair;
        let fwd = if command[0] >= 0.0 {
            command[0] / lim.v_max
        } else {
            command[0] / lim.v_reverse_max
        };
        let c = [
            fwd.clamp(-1.0, 1.0),
            (command[1] / lim.omega_max).clamp(-1.0, 1.0),
        ];
        crate::recognition::score::nearest(self.recognition.tally.commands()?, c)
    }

    /// Status after the last tick.
    pub fn status(&self) -> Status {
        self.status
    }

    /// Metrics so far.
    pub fn metrics(&self) -> Metrics {
        let mut m = self.metrics.clone();
        m.duration = self.time();
        m.jerk_rms = if self.tick > 1 {
            (self.jerk_sum / (self.tick - 1) as f64).sqrt()
        } else {
            0.0
        };
        let s = &self.sums;
        let mean = |x: f64, n: u64| if n > 0 { x / n as f64 } else { 0.0 };
        m.effort = mean(s.effort, s.ticks);
        m.guidance_force = mean(s.force, s.ticks);
        m.disagreement = mean(s.disagreement, s.ticks);
        m.intervention_time = s.intervention_ticks as f64 * self.dt;
        m.intervention_strength = mean(s.strength, s.intervention_ticks);
        let r = &self.recognition;
        let touched = r.tally.ticks() + r.tally.blocked_ticks() > 0 || r.unscored > 0;
        if self.assistance.filter().is_some() || self.scorer.is_some() || touched {
            if let Some(sc) = r.tally.finish() {
                m.recognition_top1 = Some(sc.top1);
                m.recognition_mass = Some(sc.true_plan_mass);
                m.recognition_top1_within = sc.top1_within;
                m.recognition_mass_within = sc.mass_within;
                m.recognition_command_error = sc.command_error;
            }
            m.recognition_ticks = Some(r.tally.ticks() as u64);
            m.recognition_blocked = Some(r.tally.blocked_ticks() as u64);
            m.recognition_unscored = Some(r.unscored);
        }
        m
    }

    /// One control tick of `1 / tick_hz` seconds: sense, build the local grid, check
    /// every plan, let the driver act, drive, detect contacts, score.
    pub fn step(&mut self, input: &StepInput, out: &mut StepOutput) -> Status {
        out.events.clear();
        if self.status.is_terminal() {
            return Status::Finished;
        }
        let lim = self.config.chair;
        let lim = &lim;
        let valid = |u: &Option<[f64; 2]>, bound: [f64; 2]| {
            u.is_none_or(|u| {
                u.iter()
                    .zip(bound)
                    .all(|(x, b)| x.is_finite() && x.abs() <= b + 1e-9)
            })
        };
        // A broken joystick signal under a policy does not stop the clock: the
        // assistance brakes the chair and says why. Without one it is refused.
        let bad_joystick = !valid(&input.joystick, [1.0, 1.0]);
        if (bad_joystick && self.config.policy == Policy::NONE)
            || !valid(
                &input.command,
                [lim.v_max.max(lim.v_reverse_max), lim.omega_max],
            )
            || input.meant_plan.is_some_and(|k| k >= self.table.len())
        {
            return Status::InvalidInput;
        }
        let outside = if bad_joystick {
            Some([0.0, 0.0])
        } else {
            input.joystick
        };
        let t = self.time();
        let pose = self.chair.pose;
        let posture = if self.config.driver.arm_out_at(t) && self.footprints.len() > 1 {
            Posture::ArmOutLeft
        } else {
            Posture::Upright
        };
        let fp = match posture {
            Posture::Upright => 0,
            Posture::ArmOutLeft => 1,
        };

        let mut laps = self
            .profile
            .is_some()
            .then(|| Laps(std::time::Instant::now()));
        // Sense.
        out.scans = 0;
        for (k, s) in self.scanners.iter_mut().enumerate() {
            if s.update(
                t,
                pose,
                self.odom.pose,
                &self.world,
                &self.people,
                &mut self.rng_scan,
            ) {
                out.scans |= 1 << k;
            }
        }
        self.lap(&mut laps, |p| &mut p.scanners);
        // The assistance's perception: the local grid from the scans (and the
        // memory of older ones), the walking people as timed cells, every plan
        // checked on it.
        let keep_beams = self.config.memory.seconds > 0.0;
        let mut views: [Option<ScanView<'_>>; 32] = [None; 32];
        scan_views(&self.scanners, keep_beams, &mut views);
        if self.config.policy != Policy::NONE || keep_beams {
            track_people(pose, &self.people, &mut self.tracked);
        } else {
            self.tracked.clear();
        }
        let perception = Perception {
            t,
            odom: self.odom.pose,
            velocity: [self.chair.v, self.chair.omega],
            scans: &views[..self.scanners.len()],
            people: &self.tracked,
            footprint: fp,
        };
        self.assistance.build_grid(&perception);
        let stale = self.assistance.stale();
        if stale != self.stale {
            self.stale = stale;
            out.events.push(Event {
                t,
                kind: if stale {
                    "stale_perception"
                } else {
                    "perception_back"
                },
                at: [pose.x, pose.y],
                speed: self.chair.v,
                detail: String::new(),
            });
        }
        self.lap(&mut laps, |p| &mut p.local_grid);
        self.assistance.check_paths();
        out.free_time.resize(self.table.len(), 0.0);
        out.free_time.copy_from_slice(self.assistance.free_time());
        self.lap(&mut laps, |p| &mut p.query);

        // The driver.
        let aim = match outside {
            Some(u) => u,
            None => {
                if self.driver.decision_due(t) {
                    if self.config.policy.visual {
                        self.read_screen(t, &out.free_time);
                    }
                    self.driver_sees(fp);
                    let goal = self.goal;
                    self.next_field(goal);
                    let view = DriverView {
                        t,
                        pose: self.driver.believed(pose),
                        goal: &self.scenario.goals[goal],
                        field: self.fields[goal].as_deref().expect("built"),
                        paths: self.table.paths(),
                        free_time: &self.driver_free,
                        limits: [lim.v_max, lim.v_reverse_max, lim.omega_max],
                    };
                    self.driver.decide(&view);
                }
                self.driver.hand(t, self.dt)
            }
        };
        // The haptic stick: the guidance's motor pushes it, the driver's hand holds
        // it. Never on old data: with stale perception the motor lets go.
        let at = match outside {
            Some(u) => u,
            None => self.stick.deflection(),
        };
        let mut motor = self.assistance.guidance_force(at);
        // The stick's deflection under the hand, and the signal the chair reads from
        // it through the driver's signal map (a joystick from outside is the signal).
        let (stick, hand_force) = if self.config.policy.haptic && outside.is_none() {
            let hand = self
                .driver
                .hold(aim, self.stick.deflection(), motor, &self.config.joystick);
            let step = self
                .stick
                .step_held(self.dt, &hand, motor)
                .expect("hand and motor checked when the episode was made");
            motor = step.motor;
            (self.stick.deflection(), step.hand_force)
        } else {
            let f = self.config.joystick.holding_force(aim);
            (aim, f[0].hypot(f[1]))
        };
        let signal = |u: [f64; 2]| {
            if outside.is_none() {
                self.signal_map.apply(u)
            } else {
                u
            }
        };
        let joystick = signal(stick);
        let to_command = |u: [f64; 2]| {
            [
                if u[0] >= 0.0 {
                    u[0] * lim.v_max
                } else {
                    u[0] * lim.v_reverse_max
                },
                u[1] * lim.omega_max,
            ]
        };
        let user = to_command(joystick);
        // What its aim makes through the map: the distortion is no intervention.
        let meant = to_command(signal(aim));
        let mut command = input.command.unwrap_or(user);
        // The plan meant: the driver model's, or what an outside driver says.
        let meant_plan = match (outside, input.meant_plan) {
            (None, _) => self.driver.intended_plan(),
            (Some(_), Some(k)) => k as i32,
            (Some(_), None) => -1,
        };
        if let Some((f, every)) = self.scorer.as_mut() {
            if self.tick.is_multiple_of(*every) {
                let dt = *every as f64 * self.dt;
                if let Ok(st) = f.update(joystick, &out.free_time, dt) {
                    self.recognition.score(st, f.posterior(), meant_plan);
                }
            }
        }
        let decided = self
            .assistance
            .decide(joystick, command, bad_joystick, self.dt);
        if let (Some(st), Some(f), true) = (
            decided.recognition,
            self.assistance.filter(),
            self.scorer.is_none(),
        ) {
            self.recognition.score(st, f.posterior(), meant_plan);
        }
        if decided.began_stop {
            out.events.push(Event {
                t,
                kind: "assistance_stop",
                at: [pose.x, pose.y],
                speed: self.chair.v,
                detail: decided.why.to_string(),
            });
        }
        command = decided.command;
        if outside.is_none() {
            // The driver sees the chair do what the signal says where the
            // assistance left the command alone and the stick unpushed, and learns
            // its map there: elsewhere it would learn the assistance.
            let unchanged = ((command[0] - user[0]) / lim.v_max).abs()
                + ((command[1] - user[1]) / lim.omega_max).abs()
                < UNCHANGED;
            if unchanged && motor == [0.0, 0.0] {
                self.driver.observe(stick, joystick, self.dt);
            }
        }

        self.account(meant, command, hand_force, motor);
        self.driver.track(self.chair.v, self.dt);
        if outside.is_none() {
            // The driver feels the chair held still against its push.
            let share = |c: [f64; 2]| (c[0] / lim.v_max).hypot(c[1] / lim.omega_max);
            let held = self.config.policy.limits()
                && share(meant) > 0.1
                && share(command) < 0.02
                && self.chair.v.abs() < 0.02;
            self.driver.feel_held(t, held);
        }

        self.lap(&mut laps, |p| &mut p.driver_and_control);
        // Drive.
        let chair_params = self.config.chair;
        self.chair
            .advance(&chair_params, command[0], command[1], self.dt);
        self.odom.advance(
            &self.config.odometry,
            self.chair.v,
            self.chair.omega,
            self.dt,
            &mut self.rng_odom,
        );
        let now = self.chair.pose;
        let body = &self.footprints[fp];
        for p in &mut self.people {
            let r = p.radius + 0.02;
            p.step(t, self.dt, [now.x, now.y], |q| {
                body.distance(now.inverse_transform(q)) < r
            });
        }
        self.tick += 1;
        let t1 = self.time();

        // Contacts of the true footprint.
        let (clearance, contact) = self.contact(fp, now);
        if let Some(c) = &contact {
            if !self.in_contact {
                self.metrics.collisions += 1;
                self.metrics.first_collision.get_or_insert(t1);
                out.events.push(Event {
                    t: t1,
                    kind: "contact",
                    at: c.at,
                    speed: c.speed,
                    detail: c.with.clone(),
                });
            }
        }
        self.in_contact = contact.is_some();
        let m = &mut self.metrics;
        m.min_clearance = m.min_clearance.min(clearance);
        m.path_length += (now.x - pose.x).hypot(now.y - pose.y);
        if self.tick > 1 {
            let j = (self.chair.accel - self.prev_accel) / self.dt;
            self.jerk_sum += j * j;
        }
        self.prev_accel = self.chair.accel;

        // Goals and the end.
        self.status = Status::Running;
        let g = &self.scenario.goals[self.goal];
        let d = (now.x - g.pose.x).hypot(now.y - g.pose.y);
        let heading_ok = g.tolerance[1] >= std::f64::consts::PI
            || wrap(now.theta - g.pose.theta).abs() <= g.tolerance[1];
        let direction_ok = match g.direction {
            Direction::Any => true,
            Direction::Forward => self.chair.v >= -1e-3,
            Direction::Backward => self.chair.v <= 1e-3,
        };
        if d <= g.tolerance[0] && heading_ok && direction_ok {
            out.events.push(Event {
                t: t1,
                kind: "goal",
                at: [now.x, now.y],
                speed: self.chair.v,
                detail: if g.name.is_empty() {
                    format!("goal {}", self.goal)
                } else {
                    g.name.clone()
                },
            });
            self.metrics.goals_reached += 1;
            let done = match self.scenario.success {
                Success::FirstGoal => true,
                Success::AllGoals => self.goal + 1 == self.scenario.goals.len(),
            };
            if done {
                self.metrics.success = true;
                self.metrics.completion_time = Some(t1);
                self.status = Status::Succeeded;
            } else {
                self.goal += 1;
                let k = self.goal;
                self.next_field(k);
            }
        }
        if self.status == Status::Running {
            if contact.is_some() && self.config.stop_on_collision {
                self.status = Status::Collided;
            } else if t1 >= self.scenario.time_limit - 1e-9 {
                self.status = Status::TimedOut;
            }
        }
        if matches!(self.status, Status::Succeeded | Status::TimedOut) {
            out.events.push(Event {
                t: t1,
                kind: self.status.as_str(),
                at: [now.x, now.y],
                speed: self.chair.v,
                detail: String::new(),
            });
        }

        out.t = t1;
        out.pose = now;
        out.odom = self.odom.pose;
        out.velocity = [self.chair.v, self.chair.omega];
        out.joystick = joystick;
        out.user_command = user;
        out.aim = aim;
        out.hand_force = hand_force;
        out.guidance_force = motor;
        out.command = command;
        out.intended_plan = meant_plan;
        out.posture = Some(posture);
        out.occupied_cells = self.assistance.grid().cells().len();
        out.perception_stale = self.stale;
        out.clearance = clearance;
        out.goal = self.goal;
        let every = ((TRAJECTORY_PERIOD * self.config.tick_hz).round() as u64).max(1);
        if self.tick.is_multiple_of(every) || self.status.is_terminal() {
            self.trajectory.push([t1, now.x, now.y, now.theta]);
        }
        self.lap(&mut laps, |p| &mut p.motion);
        if let Some(p) = self.profile.as_mut() {
            p.ticks += 1;
        }
        self.status
    }

    /// Adds a tick to the per-tick means: what the driver meant and what was executed
    /// [m/s, rad/s], its hand force and the guidance force [N].
    fn account(&mut self, meant: [f64; 2], executed: [f64; 2], hand: f64, motor: [f64; 2]) {
        let lim = &self.config.chair;
        let dv = (meant[0] - executed[0]) / lim.v_max.max(lim.v_reverse_max);
        let dw = (meant[1] - executed[1]) / lim.omega_max;
        let change = dv.hypot(dw);
        let force = motor[0].hypot(motor[1]);
        let push = if self.config.haptic.max_force > 0.0 {
            force / self.config.haptic.max_force
        } else {
            0.0
        };
        let s = &mut self.sums;
        s.ticks += 1;
        s.effort += hand;
        s.force += force;
        s.disagreement += change;
        let intervening = change > INTERVENTION || push > INTERVENTION;
        if intervening {
            if !s.intervening {
                self.metrics.interventions += 1;
            }
            s.intervention_ticks += 1;
            s.strength += change.max(push);
        }
        s.intervening = intervening;
    }

    /// The settings the episode's assistance runs with.
    pub fn assist_config(&self) -> &AssistConfig {
        self.assistance.config()
    }

    /// Each scanner's latest scan as the assistance takes it (with its beams, for
    /// the memory), into `views`; returns how many scanners there are.
    pub fn scan_views<'a>(&'a self, views: &mut [Option<ScanView<'a>>; 32]) -> usize {
        scan_views(&self.scanners, true, views);
        self.scanners.len()
    }

    /// The people as a perfect tracker gives them, in the robot frame of the true
    /// pose now.
    pub fn tracked_people(&self) -> Vec<TrackedPerson> {
        let mut out = Vec::new();
        track_people(self.chair.pose, &self.people, &mut out);
        out
    }

    /// The timed cells of the people's predicted positions on the last tick's local
    /// grid (empty under policy `none`).
    pub fn predicted_cells(&self) -> &[TimedCell] {
        self.assistance.timed()
    }

    /// The trajectory of the true pose: (t [s], x [m], y [m], θ [rad]) every
    /// [`TRAJECTORY_PERIOD`] from the start, and at the end.
    pub fn trajectory(&self) -> &[[f64; 4]] {
        &self.trajectory
    }

    /// The driver glances at the screen when due: the free reach the chair's
    /// perception `free_time` [s] shows, read with an error per glance, turned back
    /// into each plan's free time ([`visual::shown_free_time`]).
    fn read_screen(&mut self, t: f64, free_time: &[f32]) {
        if t + 1e-9 < self.next_glance {
            return;
        }
        self.next_glance = t + 1.0 / self.config.driver.screen_rate;
        let sc = self.config.screen;
        let n: f64 = StandardNormal.sample(&mut self.rng_screen);
        let scale = (self.config.driver.screen_noise * n).exp();
        let shown =
            visual::sector_lengths(self.table.paths(), free_time, sc.sectors).and_then(|lengths| {
                self.screen = lengths;
                visual::shown_free_time(
                    self.table.paths(),
                    &self.screen,
                    scale,
                    sc.step,
                    &mut self.screen_free,
                )
            });
        if shown.is_err() {
            // Nothing on the screen: the driver has its own eyes only.
            self.screen_free.iter_mut().for_each(|x| *x = f32::INFINITY);
        }
    }

    /// The driver's own view: rays from its head over what it can see, against the
    /// world and (unless it ignores them) the people, as a local grid; then the plans
    /// checked on it.
    fn driver_sees(&mut self, fp: usize) {
        let p = &self.config.driver;
        let pose = self.chair.pose;
        // The head, in the robot frame: above the seat, behind the drive axle [m].
        let local_head = [-0.25f64, 0.0];
        let head = pose.transform(local_head);
        let half = if p.look_back {
            std::f64::consts::PI
        } else {
            p.fov / 2.0
        };
        let attend = (p.attention / 2.0).min(half);
        let rays = ((2.0 * attend).to_degrees() / 2.0).ceil() as usize + 1;
        self.eye_xs.clear();
        self.eye_ys.clear();
        let angle = |k: usize| -attend + 2.0 * attend * k as f64 / (rays - 1) as f64;
        self.eye_dirs.clear();
        self.eye_dirs.extend((0..rays).map(|k| {
            let (s, c) = (pose.theta + angle(k)).sin_cos();
            [c, s]
        }));
        self.eye_hits.resize(rays, 0.0);
        self.world
            .raycast_many(head, &self.eye_dirs, p.sight, &mut self.eye_hits);
        for (k, (dir, &hit)) in self.eye_dirs.iter().zip(&self.eye_hits).enumerate() {
            let mut r = hit;
            if !p.ignores_people {
                for person in &self.people {
                    r = r.min(person.raycast_grown(head, *dir, p.people_margin));
                }
            }
            if r.is_finite() {
                // In the robot frame: the head, then the ray's heading relative to it.
                let (sa, ca) = angle(k).sin_cos();
                self.eye_xs.push((local_head[0] + r * ca) as f32);
                self.eye_ys.push((local_head[1] + r * sa) as f32);
            }
        }
        let cloud = Cloud {
            pose,
            xs: &self.eye_xs,
            ys: &self.eye_ys,
        };
        self.eye_grid.build(pose, [cloud], &mut self.eye_occ);
        self.table
            .query(&self.eye_occ, fp, &mut self.scratch, &mut self.driver_free)
            .expect("the grid and the output fit the table");
        if self.config.policy.visual {
            // What it sees, and what the screen shows of where it cannot look.
            for (f, &shown) in self.driver_free.iter_mut().zip(&self.screen_free) {
                *f = f.min(shown);
            }
        }
    }

    /// Clearance [m] of the true footprint to the world and the people, and the
    /// contact, if any.
    fn contact(&self, fp: usize, pose: Pose2) -> (f64, Option<Contact>) {
        let f = &self.footprints[fp];
        let (mut clearance, touch) =
            self.world
                .clearance_and_touch(&self.outlines[fp], &self.pieces[fp], pose);
        let speed = self.chair.v.abs();
        let t = self.time();
        let mut contact = touch.map(|w| Contact {
            t,
            at: w.at,
            speed,
            with: "world".into(),
        });
        for p in &self.people {
            let gap = f.distance(pose.inverse_transform(p.pos)) - p.radius;
            clearance = clearance.min(gap.max(0.0));
            if gap < 0.0 && contact.is_none() {
                contact = Some(Contact {
                    t,
                    at: p.pos,
                    speed,
                    with: if p.name().is_empty() {
                        "person".into()
                    } else {
                        p.name().into()
                    },
                });
            }
        }
        (clearance, contact)
    }
}

impl EpisodeConfig {
    /// Puts the chair `chair` in, with the recognition's full-deflection limits
    /// made its own ([`PlanAssist::set_limits`]): the joystick drives the chair
    /// through its limits, so a plan's predicted deflection must use them.
    pub fn set_chair(&mut self, chair: ChairParams) {
        self.chair = chair;
        self.assist
            .set_limits([chair.v_max, chair.v_reverse_max, chair.omega_max]);
    }

    /// The assistance this configuration runs: its policy and settings, the chair's
    /// limits, and the level of autonomy of its driver.
    pub fn assistance(&self) -> AssistConfig {
        let lim = self.chair;
        AssistConfig {
            policy: self.policy,
            limits: [lim.v_max, lim.v_reverse_max, lim.omega_max],
            stale_after: self.stale_after,
            limiter: self.limiter,
            deflection: self.deflection,
            escape: self.escape,
            assist: self.assist.clone(),
            autonomy: self.assist.autonomy_for(&self.driver.name),
            haptic: self.haptic,
            screen: self.screen,
            prediction: self.prediction,
            memory: self.memory,
        }
    }

    /// Checks every setting that needs no collision table, each error under its
    /// path in the configuration (`chair.v_max`, `scanners[1].fov`, `driver.sight`);
    /// [`Episode::new`] adds the recognition's models against the table's paths.
    ///
    /// Bounds beyond each part's own: a tick rate in [1, 10000] Hz, a world of cells
    /// from 5 mm to 1 m and a driver's way of cells from 1 cm to 1 m (finer grids of
    /// a building take gigabytes), a clearance in [0, 5] m, at most 32 scanners,
    /// recognition scored at most every tick, and the driver's hand stepped stably
    /// at the tick (ω·Δt ≤ 1). The assistance's settings are its own
    /// ([`AssistConfig::validate_settings`]).
    pub fn validate(&self) -> Checked {
        within("tick_hz", self.tick_hz, 1.0, 10_000.0, "Hz")?;
        self.chair.validate().map_err(|e| e.within("chair"))?;
        check(
            self.scanners.len() <= 32,
            "scanners",
            format!("{} scanners", self.scanners.len()),
            "must be at most 32",
        )?;
        for (k, s) in self.scanners.iter().enumerate() {
            s.validate()
                .map_err(|e| e.within(&format!("scanners[{k}]")))?;
        }
        self.odometry.validate().map_err(|e| e.within("odometry"))?;
        within("world_resolution", self.world_resolution, 0.005, 1.0, "m")?;
        within("nav_resolution", self.nav_resolution, 0.01, 1.0, "m")?;
        within("nav_clearance", self.nav_clearance, 0.0, 5.0, "m")?;
        self.driver.validate().map_err(|e| e.within("driver"))?;
        check(
            self.driver.hand_omega <= self.tick_hz,
            "driver.hand_omega",
            self.driver.hand_omega,
            &format!(
                "must be at most tick_hz ({} Hz) [rad/s]: the hand is stepped once a tick",
                self.tick_hz
            ),
        )?;
        // The assistance's settings, each checked by its own struct under the same
        // path as here (`limiter.decel`, `assist.levels.expert`, `stale_after`); the
        // limits it takes are the chair's, checked above.
        self.assistance().validate_settings()?;
        self.joystick.validate().map_err(|e| e.within("joystick"))?;
        within(
            "score_recognition_hz",
            self.score_recognition_hz,
            0.0,
            self.tick_hz,
            "Hz (at most tick_hz)",
        )?;
        // The hand's grip, and its stiffest (fighting), must keep the stick's
        // sub-steps stable: the relaxed grip names the hand's own parameter, the
        // fighting one the gain that stiffens it.
        let d = &self.driver;
        let grip = |stiffness: f64| {
            crate::control::Hand::holding(&self.joystick, [0.0; 2], stiffness, d.hand_damping)
                .validate(&self.joystick)
        };
        let hand = |e: crate::control::ControlError| match e {
            crate::control::ControlError::BadParameter(p) if p.path == "hand damping" => {
                ParamError::new("driver.hand_damping", d.hand_damping, p.allowed)
            }
            crate::control::ControlError::BadParameter(p) => {
                ParamError::new("driver.hand_stiffness", d.hand_stiffness, p.allowed)
            }
            other => ParamError::new("driver", "", other.to_string()),
        };
        grip(d.hand_stiffness).map_err(hand)?;
        grip(d.hand_stiffness * d.fight_gain).map_err(|e| match hand(e) {
            p if p.path == "driver.hand_stiffness" => ParamError::new(
                "driver.fight_gain",
                d.fight_gain,
                format!("× hand_stiffness {} N/m {}", d.hand_stiffness, p.allowed),
            ),
            p => p,
        })
    }
}

/// An assistance setting refused, as the episode's configuration error.
fn sim_config(e: crate::assist::AssistError) -> SimError {
    match e {
        crate::assist::AssistError::Config(m) => SimError::Config(m),
        crate::assist::AssistError::Param(p) => SimError::Param(p),
        other => SimError::Config(other.to_string()),
    }
}

/// Each scanner's latest scan as the assistance takes it, into `views` (`None` where
/// a scanner has none yet); with `beams`, the beam geometry the memory clears with.
fn scan_views<'a>(scanners: &'a [Scanner], beams: bool, views: &mut [Option<ScanView<'a>>]) {
    for (v, s) in views.iter_mut().zip(scanners) {
        *v = s.has_scan.then(|| {
            let sp = &s.params;
            ScanView {
                t: s.scan.t,
                cloud: s.scan.cloud(),
                beams: beams.then(|| ScanBeams {
                    mount: sp.mount,
                    angle_min: -sp.fov / 2.0,
                    increment: sp.increment(),
                    range_max: sp.range_max,
                    ranges: &s.scan.ranges,
                }),
            }
        });
    }
}

/// The `people` in the robot frame of `pose` (a perfect tracker), into `out`.
fn track_people(pose: Pose2, people: &[Person], out: &mut Vec<TrackedPerson>) {
    out.clear();
    let (sin, cos) = (-pose.theta).sin_cos();
    out.extend(people.iter().map(|p| TrackedPerson {
        pos: pose.inverse_transform(p.pos),
        vel: [
            cos * p.vel[0] - sin * p.vel[1],
            sin * p.vel[0] + cos * p.vel[1],
        ],
        radius: p.radius,
    }));
}
