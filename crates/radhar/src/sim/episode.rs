//! Closed-loop episodes: a scenario stepped with a driver and a control input at a
//! fixed tick, deterministic given the seed.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::collision::{CollisionTable, QueryScratch};
use crate::control::{LimitReason, SafetyLimiter};
use crate::geometry::{point_segment_distance, Footprint, Point, Pose2};
use crate::grid::Occupancy;
use crate::recognition::{FilterStatus, PlanFilter, TransitionPrior, UserModel};

use super::chair::{wrap, ChairParams, ChairState};
use super::driver::{DriverModel, DriverParams, DriverView, NavigationField};
use super::people::Person;
use super::scenario::{Direction, Scenario, Success};
use super::sensors::{Cloud, LocalGridBuilder, Odometry, OdometryParams, Scanner, ScannerParams};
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
    /// Plan-based assistance (policy `plan_assist`).
    pub assist: PlanAssist,
}

/// Plan-based assistance: the driver's command blended with the command of the plan
/// the recognition finds most probable, by `autonomy × its posterior probability`,
/// then the safety limiter.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlanAssist {
    /// Level of autonomy [1]: 0 = advice only (the driver's command), 1 = the chair
    /// drives the recognised plan when it is sure of it.
    pub autonomy: f64,
    /// The recognition's user model.
    pub user_model: UserModel,
    /// The recognition's transition prior.
    pub prior: TransitionPrior,
}

impl Default for PlanAssist {
    fn default() -> Self {
        Self {
            autonomy: 0.5,
            user_model: UserModel::default(),
            prior: TransitionPrior::default(),
        }
    }
}

/// Shared-control policies an episode can run (the shared-control issue goes on:
/// plan-based assistance and guidance are not here yet).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Policy {
    /// The joystick drives.
    #[default]
    None,
    /// The safety limiter ([`SafetyLimiter`]) on the joystick's command; with stale
    /// perception it brakes the chair to a stop.
    SafetyLimiter,
    /// Plan-based assistance ([`PlanAssist`]), then the safety limiter.
    PlanAssist,
}

impl Policy {
    /// Name, as in configurations and logs.
    pub fn as_str(self) -> &'static str {
        match self {
            Policy::None => "none",
            Policy::SafetyLimiter => "safety_limiter",
            Policy::PlanAssist => "plan_assist",
        }
    }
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
            policy: Policy::None,
            limiter: SafetyLimiter::default(),
            assist: PlanAssist::default(),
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
    /// The executed command [m/s, rad/s].
    pub command: [f64; 2],
    /// The plan the driver model means (index into the path set; −1 none, or when
    /// the joystick came from outside).
    pub intended_plan: i32,
    /// Observed posture.
    pub posture: Option<Posture>,
    /// Collision-free time of every path on the scan-built local grid [s], with the
    /// observed posture's footprint, at the start of the tick.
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
    fields: Vec<Option<NavigationField>>,
    /// The plan filter of policy `plan_assist`.
    filter: Option<PlanFilter>,
    goal: usize,
    tick: u64,
    dt: f64,
    rng_scan: ChaCha8Rng,
    rng_odom: ChaCha8Rng,
    grid: LocalGridBuilder,
    occ: Occupancy,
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
    /// The assistance is holding the chair against the joystick.
    assist_stopped: bool,
    stale: bool,
    metrics: Metrics,
    jerk_sum: f64,
    prev_accel: f64,
}

impl Episode {
    /// The paper's 1000 paths, the default chair upright and with the left arm out,
    /// on the paper's 2 cm local grid: the table episodes use by default (built in
    /// about a quarter of a second; share it between episodes).
    pub fn default_table() -> Result<CollisionTable, SimError> {
        Ok(CollisionTable::build(
            &crate::paths::PathSet::paper_1000(),
            &[
                Footprint::wheelchair(),
                Footprint::wheelchair_arm_out_left(),
            ],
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
        if !(config.tick_hz.is_finite() && config.tick_hz > 0.0) {
            return Err(SimError::Config(format!(
                "tick_hz {} must be positive",
                config.tick_hz
            )));
        }
        if config.scanners.len() > 32 {
            return Err(SimError::Config("at most 32 scanners".into()));
        }
        for s in &config.scanners {
            if !(s.rate > 0.0 && s.beams > 0 && s.range_max > s.range_min && s.fov > 0.0) {
                return Err(SimError::Config(format!(
                    "scanner {}: rate, beams, fov and range_max > range_min must be positive",
                    s.name
                )));
            }
        }
        if config.driver.decision_rate.is_nan() || config.driver.decision_rate <= 0.0 {
            return Err(SimError::Config(
                "driver.decision_rate must be positive".into(),
            ));
        }
        config
            .limiter
            .validate()
            .map_err(|e| SimError::Config(format!("limiter.{e}")))?;
        let filter = if config.policy == Policy::PlanAssist {
            if !(0.0..=1.0).contains(&config.assist.autonomy) {
                return Err(SimError::Config(format!(
                    "assist.autonomy {} must be in [0, 1]",
                    config.assist.autonomy
                )));
            }
            Some(
                PlanFilter::new(
                    table.paths(),
                    config.assist.user_model.clone(),
                    config.assist.prior.clone(),
                )
                .map_err(|e| SimError::Config(format!("assist: {e}")))?,
            )
        } else {
            None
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
        let mut ep = Self {
            scanners: config.scanners.iter().cloned().map(Scanner::new).collect(),
            people: scenario.people.iter().map(Person::new).collect(),
            driver: DriverModel::new(config.driver.clone(), stream(3)),
            fields: vec![None; scenario.goals.len()],
            filter,
            goal: 0,
            tick: 0,
            dt: 1.0 / config.tick_hz,
            rng_scan: stream(1),
            rng_odom: stream(2),
            grid: LocalGridBuilder::new(spec),
            occ: Occupancy::empty(&spec),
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
            assist_stopped: false,
            stale: false,
            metrics: Metrics {
                min_clearance: f64::INFINITY,
                ..Metrics::default()
            },
            jerk_sum: 0.0,
            prev_accel: 0.0,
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
        ep.field(0);
        Ok(ep)
    }

    /// A fresh episode of the same scenario, configuration, table and world.
    pub fn restarted(&self) -> Self {
        Self::with_world(
            &self.scenario,
            self.config.clone(),
            self.table.clone(),
            self.world.clone(),
        )
        .expect("the settings were valid when this episode was made")
    }

    fn field(&mut self, k: usize) -> &NavigationField {
        if self.fields[k].is_none() {
            let g = self.scenario.goals[k].pose;
            self.fields[k] = Some(NavigationField::new(
                &self.world,
                [g.x, g.y],
                self.config.nav_resolution,
                self.config.nav_clearance,
            ));
        }
        self.fields[k].as_ref().expect("just built")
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

    /// The people.
    pub fn people(&self) -> &[Person] {
        &self.people
    }

    /// The scanners and their latest scans.
    pub fn scanners(&self) -> &[Scanner] {
        &self.scanners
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
        &self.occ
    }

    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.tick as f64 * self.dt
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
        if !valid(&input.joystick, [1.0, 1.0])
            || !valid(
                &input.command,
                [lim.v_max.max(lim.v_reverse_max), lim.omega_max],
            )
        {
            return Status::InvalidInput;
        }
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
        let stale = self
            .scanners
            .iter()
            .any(|s| !s.has_scan || t - s.scan.t > self.config.stale_after)
            && t > self.config.stale_after;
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

        // The local grid from the scans, and every plan checked on it.
        self.grid.build(
            self.odom.pose,
            self.scanners
                .iter()
                .filter(|s| s.has_scan)
                .map(|s| s.scan.cloud()),
            &mut self.occ,
        );
        out.free_time.resize(self.table.len(), 0.0);
        self.table
            .query(&self.occ, fp, &mut self.scratch, &mut out.free_time)
            .expect("the grid and the output fit the table");

        // The driver.
        let joystick = match input.joystick {
            Some(u) => u,
            None => {
                if self.driver.decision_due(t) {
                    self.driver_sees(fp);
                    let goal = self.goal;
                    self.field(goal);
                    let view = DriverView {
                        t,
                        pose,
                        goal: &self.scenario.goals[goal],
                        field: self.fields[goal].as_ref().expect("built"),
                        paths: self.table.paths(),
                        free_time: &self.driver_free,
                        limits: [lim.v_max, lim.v_reverse_max, lim.omega_max],
                    };
                    self.driver.decide(&view);
                }
                self.driver.hand(t, self.dt)
            }
        };
        let user = [
            if joystick[0] >= 0.0 {
                joystick[0] * lim.v_max
            } else {
                joystick[0] * lim.v_reverse_max
            },
            joystick[1] * lim.omega_max,
        ];
        let mut command = input.command.unwrap_or(user);
        if let Some(f) = self.filter.as_mut() {
            // Blend toward the recognised plan by how sure the recognition is.
            let sure = match f.update(joystick, &out.free_time, self.dt) {
                Ok(FilterStatus::Updated) => {
                    let k = f.most_likely();
                    Some((k, f.posterior()[k]))
                }
                _ => None,
            };
            if let Some((k, p)) = sure {
                let plan = self.table.paths().paths()[k];
                let target = [
                    plan.v.clamp(-lim.v_reverse_max, lim.v_max),
                    plan.omega.clamp(-lim.omega_max, lim.omega_max),
                ];
                let w = self.config.assist.autonomy * p;
                command = [
                    (1.0 - w) * command[0] + w * target[0],
                    (1.0 - w) * command[1] + w * target[1],
                ];
            }
        }
        if self.config.policy != Policy::None {
            // Never on old data: stale perception brakes (the chair's own braking
            // limits take it to a stop); otherwise only what can stop in time.
            let (limited, why) = if stale {
                ([0.0, 0.0], "stale perception")
            } else {
                match self
                    .config
                    .limiter
                    .limit(command, self.table.paths(), &out.free_time)
                {
                    Ok(l) if l.reason == LimitReason::Blocked => (l.command, "blocked"),
                    Ok(l) => (l.command, ""),
                    Err(_) => ([0.0, 0.0], "invalid command"),
                }
            };
            let stopping = !why.is_empty() && (command[0] != 0.0 || command[1] != 0.0);
            if stopping && !self.assist_stopped {
                out.events.push(Event {
                    t,
                    kind: "assistance_stop",
                    at: [pose.x, pose.y],
                    speed: self.chair.v,
                    detail: why.to_string(),
                });
            }
            self.assist_stopped = stopping;
            command = limited;
        }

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
                footprint_distance(body, now.inverse_transform(q)) < r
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
                self.field(k);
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
        out.command = command;
        out.intended_plan = if input.joystick.is_some() {
            -1
        } else {
            self.driver.intended_plan()
        };
        out.posture = Some(posture);
        out.occupied_cells = self.occ.cells().len();
        out.perception_stale = self.stale;
        out.clearance = clearance;
        out.goal = self.goal;
        self.status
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
            let gap = footprint_distance(f, pose.inverse_transform(p.pos)) - p.radius;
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

/// Distance [m] from `q` (robot frame) to the footprint; 0 inside.
fn footprint_distance(f: &Footprint, q: Point) -> f64 {
    if f.contains(q) {
        return 0.0;
    }
    f.polygons()
        .iter()
        .flat_map(|p| p.edges())
        .map(|(a, b)| point_segment_distance(q, a, b))
        .fold(f64::INFINITY, f64::min)
}
