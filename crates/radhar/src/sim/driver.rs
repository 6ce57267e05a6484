//! Driver models: a goal-directed driver who sees what a driver in that seat can see,
//! picks the local plan it means to drive, and moves the joystick with its hand;
//! impairments of the RADHAR user groups are parameter sets on top.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::control::{Hand, JoystickParams};
use crate::geometry::Pose2;
use crate::params::{check, non_negative, positive, up_to, within, Checked};
use crate::paths::PathSet;

use super::chair::wrap;
use super::scenario::{Direction, Goal};
pub use super::signal_map::{Adaptation, SignalMap};

// The navigation field has a file of its own; its old path stays.
pub use super::navigation::NavigationField;

/// A driver's abilities and habits. Every field is a parameter; the named groups
/// ([`DriverParams::group`]) set several at once.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DriverParams {
    /// Name of the parameter set, for reports.
    pub name: String,
    /// Decisions per second: how often the driver re-picks its plan [Hz].
    pub decision_rate: f64,
    /// Delay from perceiving to moving the hand [s].
    pub reaction_time: f64,
    /// Can look back over the shoulder (sees 360°); otherwise sees ±`fov`/2 ahead.
    pub look_back: bool,
    /// Field of view when not looking back [rad].
    pub fov: f64,
    /// Obstacles are noticed only within ±`attention`/2 of straight ahead [rad]
    /// (cognitive problems narrow it; 2π = everything seen).
    pub attention: f64,
    /// How far the driver looks [m].
    pub sight: f64,
    /// Takes no notice of people in the path.
    pub ignores_people: bool,
    /// Room the driver leaves around people [m].
    pub people_margin: f64,
    /// Rate of attention lapses [1/s]; during one the hand stays where it is.
    pub lapse_rate: f64,
    /// Duration of a lapse [s].
    pub lapse_duration: f64,
    /// Time the driver wants free ahead of the chair before it slows [s]; starters
    /// underestimate it (late braking).
    pub safety_time: f64,
    /// How much better [score, ≈ m of progress] another plan must be before the
    /// driver gives up the plan they mean: intentions persist.
    pub persistence: f64,
    /// Standard deviation of the aim on the joystick [deflection, 1].
    pub aim_noise: f64,
    /// Hand natural frequency [rad/s].
    pub hand_omega: f64,
    /// Hand damping ratio [1] (below 1: overshoot).
    pub hand_zeta: f64,
    /// Tremor amplitude [deflection, 1].
    pub tremor_amplitude: f64,
    /// Tremor frequency [Hz] (essential tremor: 4–8 Hz).
    pub tremor_hz: f64,
    /// Rate of spasms [1/s]: sudden involuntary pushes of the hand.
    pub spasm_rate: f64,
    /// Strength of a spasm [deflection, 1].
    pub spasm_amplitude: f64,
    /// Duration of a spasm [s].
    pub spasm_duration: f64,
    /// Largest deflection the hand reaches [1] (reduced range of motion).
    pub joystick_range: f64,
    /// Largest left-turn deflection [1] (0: cannot turn left). The driver means no
    /// plan that turns left faster than its hand can steer; below [`WEAK_LEFT`] it
    /// also goes round to the right when its way lies well to its left.
    pub max_left: f64,
    /// Times the driver lets the left arm hang outside the chair: [t0, t1] [s].
    pub arm_out: Vec<[f64; 2]>,
    /// On a haptic stick: the hand's stiffness about where it aims [N/m at the tip],
    /// how little a guidance force moves it.
    pub hand_stiffness: f64,
    /// The hand's damping on the stick [N·s/m at the tip].
    pub hand_damping: f64,
    /// How far the driver goes along with a guidance force it does not fight [1]: it
    /// moves its aim by this share of how far the force pushes the stick (0: it
    /// yields only as its grip gives).
    pub compliance: f64,
    /// When the stick is pushed further than this from where the driver aims
    /// [deflection, 1], the driver disagrees with the guidance and fights it.
    pub fight_deflection: f64,
    /// Factor on the hand's stiffness while it fights (co-contraction) [1].
    pub fight_gain: f64,
    /// How the driver loses track of where the chair is while it drives where it
    /// cannot look (backwards, not looking back): the standard deviation its belief
    /// of the position [m] and heading [rad] drifts by, per √m driven unseen. Where
    /// it sees its way again, the belief comes back with a time constant of 1 s.
    pub blind_drift: f64,
    /// How long the driver pushes while the assistance holds the chair still before
    /// it gives up that way [s]: it then takes the curve it meant (and those within
    /// 0.2 1/m of it, the same way round) as refused for `refusal_memory`; after
    /// three refusals it backs off the other way for 2.5 s, as a stuck driver does.
    pub held_patience: f64,
    /// How long a refused curve stays refused [s].
    pub refusal_memory: f64,
    /// Glances per second at the visual-guidance screen [Hz].
    pub screen_rate: f64,
    /// Error of reading lengths off the screen [1]: standard deviation of the log of
    /// read / shown, drawn per glance.
    pub screen_noise: f64,
    /// The signal map between the hand and the joystick signal
    /// ([`SignalMap`]: gain, rotation, offset, radial dead zone, quantisation, in
    /// that order); the defaults leave the deflection as it is. Offset added to the
    /// signal [deflection, 1] (forward, turn).
    pub signal_offset: [f64; 2],
    /// Factor on each axis of the hand's deflection [1] (negative: a reversed axis).
    pub signal_gain: [f64; 2],
    /// Rotation of the deflection [rad] (> 0: a forward push turns left).
    pub signal_rotation: f64,
    /// Radius of the signal's dead zone [deflection, 1]; outside it the signal is
    /// stretched back to the full range.
    pub signal_dead_zone: f64,
    /// Quantisation step of the signal [deflection, 1] (0: none).
    pub signal_step: f64,
    /// Whether the driver adapts to the signal map: its hand learns the map's
    /// inverse from what the chair does ([`Adaptation`]). Nothing to learn with the
    /// identity map.
    pub adapts: bool,
    /// Time constant of that learning [s]. Not fitted to people: tracking with
    /// rotated visual feedback, people bring their error down gradually over the
    /// exposure (Abeele & Bock 2001), adapting to spatial perturbations within a
    /// short time (Foulkes & Miall 2000), and reaching studies report adaptation to a
    /// rotation over tens of trials of about a second. The default, 1 s, stands for
    /// the fast part: a driver sees the chair veer within a reaction time and pushes
    /// beside the stick within the first seconds (2 s was too slow for the doorway's
    /// 10° driver to get through before it hit the post).
    pub adaptation_time: f64,
}

impl Default for DriverParams {
    fn default() -> Self {
        Self {
            name: "expert".into(),
            decision_rate: 10.0,
            reaction_time: 0.2,
            look_back: true,
            fov: 200f64.to_radians(),
            attention: std::f64::consts::TAU,
            sight: 8.0,
            ignores_people: false,
            people_margin: 0.3,
            lapse_rate: 0.0,
            lapse_duration: 1.0,
            safety_time: 1.5,
            persistence: 0.05,
            aim_noise: 0.02,
            hand_omega: 12.0,
            hand_zeta: 0.9,
            tremor_amplitude: 0.0,
            tremor_hz: 5.0,
            spasm_rate: 0.0,
            spasm_amplitude: 0.0,
            spasm_duration: 0.4,
            joystick_range: 1.0,
            max_left: 1.0,
            arm_out: Vec::new(),
            // Arm endpoint stiffness holding a posture is a few hundred N/m
            // (Mussa-Ivaldi, Hogan & Bizzi 1985); a relaxed grip on a small stick is
            // taken at the low end.
            hand_stiffness: 200.0,
            hand_damping: 2.0,
            compliance: 0.5,
            fight_deflection: 0.25,
            // Co-contraction raises arm stiffness two- to several-fold (Gomi & Osu
            // 1998).
            fight_gain: 3.0,
            // Not from a study: chosen so that 2 m driven backwards unseen leaves
            // about ±7 cm, the order of the elevator's 10 cm on each side.
            blind_drift: 0.05,
            // Not from a study: a second and a half of pushing against a chair that
            // will not go, then another way for a few seconds.
            held_patience: 1.5,
            refusal_memory: 4.0,
            screen_rate: 1.0,
            screen_noise: 0.2,
            signal_offset: [0.0, 0.0],
            signal_gain: [1.0, 1.0],
            signal_rotation: 0.0,
            signal_dead_zone: 0.0,
            signal_step: 0.0,
            adapts: true,
            // Not fitted (see the field's doc): the fast part of adaptation, a
            // second; full adaptation in studies takes tens of trials.
            adaptation_time: 1.0,
        }
    }
}

/// The named driver groups, after the RADHAR user groups and cases.
pub const DRIVER_GROUPS: [&str; 9] = [
    "expert",
    "starter",
    "tremor",
    "spastic",
    "reduced_range",
    "no_left_turn",
    "ignores_people",
    "inattentive",
    "no_look_back",
];

impl DriverParams {
    /// Checks every field against what a driver model can mean (units as in the
    /// fields' docs). The upper bounds are generous for people and keep the model's
    /// steps sound: the hand's natural frequency is at most 100 rad/s (its explicit
    /// steps are checked against the tick by the episode), rates at most 100 per s,
    /// durations and times at most an hour. The hand's impedance on a haptic stick
    /// is checked with the stick ([`crate::control::Hand::validate`]).
    pub fn validate(&self) -> Checked {
        let tau = std::f64::consts::TAU;
        up_to("decision_rate", self.decision_rate, 1000.0, "Hz")?;
        within("reaction_time", self.reaction_time, 0.0, 10.0, "s")?;
        up_to("fov", self.fov, tau, "rad")?;
        up_to("attention", self.attention, tau, "rad")?;
        up_to("sight", self.sight, 1000.0, "m")?;
        within("people_margin", self.people_margin, 0.0, 10.0, "m")?;
        within("lapse_rate", self.lapse_rate, 0.0, 100.0, "1/s")?;
        within("lapse_duration", self.lapse_duration, 0.0, 3600.0, "s")?;
        within("safety_time", self.safety_time, 0.0, 3600.0, "s")?;
        non_negative("persistence", self.persistence)?;
        within("aim_noise", self.aim_noise, 0.0, 10.0, "")?;
        up_to("hand_omega", self.hand_omega, 100.0, "rad/s")?;
        within("hand_zeta", self.hand_zeta, 0.0, 100.0, "")?;
        within("tremor_amplitude", self.tremor_amplitude, 0.0, 10.0, "")?;
        within("tremor_hz", self.tremor_hz, 0.0, 1000.0, "Hz")?;
        within("spasm_rate", self.spasm_rate, 0.0, 100.0, "1/s")?;
        within("spasm_amplitude", self.spasm_amplitude, 0.0, 10.0, "")?;
        up_to("spasm_duration", self.spasm_duration, 3600.0, "s")?;
        up_to("joystick_range", self.joystick_range, 1.0, "")?;
        within("max_left", self.max_left, 0.0, 1.0, "")?;
        for (k, w) in self.arm_out.iter().enumerate() {
            check(
                !w[0].is_nan() && !w[1].is_nan() && w[0] <= w[1],
                &format!("arm_out[{k}]"),
                format!("[{}, {}]", w[0], w[1]),
                "must be a window [t0, t1] of times [s] with t0 ≤ t1",
            )?;
        }
        non_negative("hand_stiffness", self.hand_stiffness)?;
        non_negative("hand_damping", self.hand_damping)?;
        within("compliance", self.compliance, 0.0, 1.0, "")?;
        non_negative("fight_deflection", self.fight_deflection)?;
        check(
            self.fight_gain.is_finite() && self.fight_gain >= 1.0,
            "fight_gain",
            self.fight_gain,
            "must be finite and ≥ 1",
        )?;
        non_negative("blind_drift", self.blind_drift)?;
        positive("held_patience", self.held_patience)?;
        non_negative("refusal_memory", self.refusal_memory)?;
        up_to("screen_rate", self.screen_rate, 1000.0, "Hz")?;
        within("screen_noise", self.screen_noise, 0.0, 10.0, "")?;
        for k in 0..2 {
            within(
                &format!("signal_offset[{k}]"),
                self.signal_offset[k],
                -1.0,
                1.0,
                "",
            )?;
            within(
                &format!("signal_gain[{k}]"),
                self.signal_gain[k],
                -10.0,
                10.0,
                "",
            )?;
        }
        let pi = std::f64::consts::PI;
        within("signal_rotation", self.signal_rotation, -pi, pi, "rad")?;
        within("signal_dead_zone", self.signal_dead_zone, 0.0, 0.9, "")?;
        within("signal_step", self.signal_step, 0.0, 1.0, "")?;
        up_to("adaptation_time", self.adaptation_time, 3600.0, "s")
    }

    /// The signal map between its hand and the joystick.
    pub fn signal_map(&self) -> SignalMap {
        SignalMap::of(self)
    }

    /// Whether its left turns are weak (`max_left` below [`WEAK_LEFT`]).
    pub fn weak_left(&self) -> bool {
        self.max_left < WEAK_LEFT
    }

    /// The parameter set of a named group ([`DRIVER_GROUPS`]), `None` if unknown.
    pub fn group(name: &str) -> Option<Self> {
        let d = Self::default();
        let p = match name {
            "expert" => d,
            // Never drove a powered chair: overshoot, late braking, noisy aim, slow.
            "starter" => Self {
                reaction_time: 0.45,
                safety_time: 0.8,
                aim_noise: 0.12,
                hand_omega: 8.0,
                hand_zeta: 0.35,
                ..d
            },
            "tremor" => Self {
                tremor_amplitude: 0.25,
                tremor_hz: 5.0,
                ..d
            },
            // Spasticity raises muscle tone: a stiffer hand on the stick.
            "spastic" => Self {
                hand_stiffness: 400.0,
                spasm_rate: 0.4,
                spasm_amplitude: 0.7,
                hand_omega: 18.0,
                hand_zeta: 0.5,
                aim_noise: 0.06,
                ..d
            },
            "reduced_range" => Self {
                joystick_range: 0.5,
                ..d
            },
            // As in RADHAR's case study of a driver who cannot steer to the left: a
            // quarter of the left deflection at most (with none at all, a greedy
            // driver wedges itself at the first door on its left).
            "no_left_turn" => Self {
                max_left: 0.25,
                ..d
            },
            "ignores_people" => Self {
                ignores_people: true,
                ..d
            },
            "inattentive" => Self {
                attention: 90f64.to_radians(),
                lapse_rate: 0.1,
                lapse_duration: 1.5,
                ..d
            },
            "no_look_back" => Self {
                look_back: false,
                ..d
            },
            _ => return None,
        };
        Some(Self {
            name: name.into(),
            ..p
        })
    }

    /// Whether the arm hangs out at time `t` [s].
    pub fn arm_out_at(&self, t: f64) -> bool {
        self.arm_out.iter().any(|w| t >= w[0] && t <= w[1])
    }
}

/// What the driver knows when it decides.
pub struct DriverView<'a> {
    /// Time [s].
    pub t: f64,
    /// The chair's pose [m, m, rad] (the driver knows where it is).
    pub pose: Pose2,
    /// The goal it drives to.
    pub goal: &'a Goal,
    /// Its way to the goal.
    pub field: &'a NavigationField,
    /// The path set.
    pub paths: &'a PathSet,
    /// Collision-free time of each path as the driver sees the scene [s].
    pub free_time: &'a [f32],
    /// The chair's largest forward and backward speed and turn rate [m/s, m/s, rad/s].
    pub limits: [f64; 3],
}

/// How far ahead the driver judges a plan's progress [s].
const LOOK: f64 = 1.5;
/// A heading this far to the left [rad] a driver who cannot turn left still takes
/// as nearly right (a curve of the way, a wobble), rather than going round.
const NO_LEFT_SLACK: f64 = 0.3;
/// Largest left deflection [1] below which a driver's left turns are weak: it goes
/// round to the right, and backs off when wedged.
pub const WEAK_LEFT: f64 = 0.5;
/// Refusals in a row after which a held driver backs off.
const REFUSALS_BEFORE_BACKING_OFF: usize = 3;
/// Curves within this of a refused one [1/m] count as refused too.
const REFUSED_CURVATURE: f64 = 0.2;
/// Time without getting 10 cm nearer the goal after which a driver feels stuck [s].
const STUCK_TIME: f64 = 3.0;
/// How long a stuck driver backs off before trying its way again [s].
const BACK_OFF_TIME: f64 = 2.5;

/// The goal-directed driver model with its hand.
#[derive(Debug, Clone)]
pub struct DriverModel {
    /// Its parameters.
    pub params: DriverParams,
    rng: ChaCha8Rng,
    next_decision: f64,
    pending: Vec<(f64, [f64; 2], i32)>,
    target: [f64; 2],
    plan: i32,
    hand: [f64; 2],
    hand_vel: [f64; 2],
    tremor_phase: [f64; 2],
    lapse_until: f64,
    spasm_until: f64,
    spasm_dir: [f64; 2],
    /// Each path's pose after the look-ahead time, from the origin (cached).
    ahead: Vec<Pose2>,
    /// Nearest it has come to the goal [m of way], when [s], and which goal.
    best_way: (f64, f64, [f64; 3]),
    /// Backing off until this time [s] (stuck), and which way (+1 forward, −1 back).
    back_off_until: f64,
    back_off_dir: f64,
    /// The way it last meant to drive (+1 forward, −1 back).
    going: f64,
    /// It disagrees with the haptic guidance and fights it.
    fighting: bool,
    /// Error of where it believes the chair is: [x [m], y [m], θ [rad]], world frame.
    belief: [f64; 3],
    /// Since when the assistance has held the chair against its push [s].
    held_since: Option<f64>,
    /// Plans whose curves it takes as refused, and until when [s].
    refused: Vec<(i32, f64)>,
    /// The inverse of the signal map it has learned; `None` when it does not adapt
    /// or the map is the identity.
    adaptation: Option<Adaptation>,
}

impl DriverModel {
    /// A driver with its own random stream.
    pub fn new(params: DriverParams, rng: ChaCha8Rng) -> Self {
        let mut rng = rng;
        let adaptation = (params.adapts && !params.signal_map().is_identity())
            .then(|| Adaptation::new(params.adaptation_time));
        let tremor_phase = [
            rng.random::<f64>() * std::f64::consts::TAU,
            rng.random::<f64>() * std::f64::consts::TAU,
        ];
        Self {
            params,
            rng,
            next_decision: 0.0,
            pending: Vec::new(),
            target: [0.0; 2],
            plan: -1,
            hand: [0.0; 2],
            hand_vel: [0.0; 2],
            tremor_phase,
            lapse_until: -1.0,
            spasm_until: -1.0,
            spasm_dir: [0.0; 2],
            ahead: Vec::new(),
            best_way: (f64::INFINITY, 0.0, [f64::NAN; 3]),
            back_off_until: -1.0,
            back_off_dir: -1.0,
            going: 1.0,
            fighting: false,
            belief: [0.0; 3],
            held_since: None,
            refused: Vec::new(),
            adaptation,
        }
    }

    /// Learns the signal map from its hand's deflection `hand` [1] and the signal the
    /// chair answered with, `signal` [1], over `dt` [s] (no-op when it does not adapt).
    /// Called only on ticks where the chair does what the signal says: where the
    /// assistance changed the command or pushed the stick, it would learn the
    /// assistance.
    pub fn observe(&mut self, hand: [f64; 2], signal: [f64; 2], dt: f64) {
        if let Some(a) = self.adaptation.as_mut() {
            a.observe(hand, signal, dt);
        }
    }

    /// What it has learned of its signal map so far, `None` when it does not adapt.
    pub fn adaptation(&self) -> Option<&Adaptation> {
        self.adaptation.as_ref()
    }

    /// Whether a decision is due at `t` [s] (then call [`DriverModel::decide`]).
    pub fn decision_due(&self, t: f64) -> bool {
        t + 1e-9 >= self.next_decision
    }

    /// Picks the plan the driver means from its view; it reaches the hand after the
    /// reaction time.
    pub fn decide(&mut self, view: &DriverView<'_>) {
        self.next_decision = view.t + 1.0 / self.params.decision_rate;
        if view.t < self.lapse_until {
            return;
        }
        if self.params.lapse_rate > 0.0
            && self.rng.random::<f64>() < self.params.lapse_rate / self.params.decision_rate
        {
            self.lapse_until = view.t + self.params.lapse_duration;
            return;
        }
        self.watch_progress(view);
        let (k, cmd) = self.choose(view);
        if cmd[0].abs() > 0.05 {
            self.going = cmd[0].signum();
        }
        let noise = self.params.aim_noise;
        let n: [f64; 2] = [
            StandardNormal.sample(&mut self.rng),
            StandardNormal.sample(&mut self.rng),
        ];
        let [vf, vb, wm] = view.limits;
        let fwd = if cmd[0] >= 0.0 {
            cmd[0] / vf
        } else {
            cmd[0] / vb
        };
        let target = [
            (fwd + noise * n[0]).clamp(-1.0, 1.0),
            (cmd[1] / wm + noise * n[1]).clamp(-1.0, 1.0),
        ];
        self.pending
            .push((view.t + self.params.reaction_time, target, k));
    }

    /// Whether it is backing off, stuck (for logs and tests).
    pub fn backing_off(&self, t: f64) -> bool {
        t < self.back_off_until
    }

    /// A driver whose left turns are weak ([`DriverParams::weak_left`]) and has not come nearer the
    /// goal for [`STUCK_TIME`] backs off for [`BACK_OFF_TIME`]: its one-step choice
    /// of plans can wedge the chair where no plan makes progress (facing a door post
    /// with its way to the left). Other drivers do not: a starter creeping up to a
    /// table would be thrown off by it.
    fn watch_progress(&mut self, view: &DriverView<'_>) {
        if !self.params.weak_left() {
            return;
        }
        let g = view.goal.pose;
        let goal = [g.x, g.y, g.theta];
        let way = view.field.cost([view.pose.x, view.pose.y]);
        let (best, since, of) = self.best_way;
        if of != goal || way < best - 0.1 {
            self.best_way = (way, view.t, goal);
        } else if view.t - since > STUCK_TIME && view.t >= self.back_off_until {
            self.back_off_until = view.t + BACK_OFF_TIME;
            // Back off the other way than it was trying to go.
            self.back_off_dir = -self.going;
            // Give the way ahead a new chance after backing off.
            self.best_way = (way, view.t + BACK_OFF_TIME, goal);
        }
    }

    /// The plan the driver currently means (index into the path set; −1 none yet).
    pub fn intended_plan(&self) -> i32 {
        self.plan
    }

    /// Moves the hand for `dt` [s] at time `t` [s]; returns the joystick deflection
    /// [forward, turn] in [−1, 1] (turn > 0 = left).
    pub fn hand(&mut self, t: f64, dt: f64) -> [f64; 2] {
        let p = &self.params;
        while let Some(&(due, target, plan)) = self.pending.first() {
            if due > t + 1e-9 {
                break;
            }
            self.target = target;
            self.plan = plan;
            self.pending.remove(0);
        }
        if t >= self.lapse_until || self.lapse_until < 0.0 {
            let (w, z) = (p.hand_omega, p.hand_zeta);
            // The hand goes to the pre-image of the signal it aims at.
            let target = match &self.adaptation {
                Some(a) => a.hand_for(self.target),
                None => self.target,
            };
            #[allow(clippy::needless_range_loop)] // both axes of four arrays
            for a in 0..2 {
                let acc = w * w * (target[a] - self.hand[a]) - 2.0 * z * w * self.hand_vel[a];
                self.hand_vel[a] += acc * dt;
                self.hand[a] += self.hand_vel[a] * dt;
            }
        }
        if p.spasm_rate > 0.0
            && t >= self.spasm_until
            && self.rng.random::<f64>() < p.spasm_rate * dt
        {
            self.spasm_until = t + p.spasm_duration;
            let a = self.rng.random::<f64>() * std::f64::consts::TAU;
            self.spasm_dir = [a.cos(), a.sin()];
        }
        let mut out = self.hand;
        if t < self.spasm_until {
            // A push that rises and falls over the spasm.
            let u = 1.0 - (self.spasm_until - t) / p.spasm_duration;
            let s = p.spasm_amplitude * (std::f64::consts::PI * u).sin();
            out[0] += s * self.spasm_dir[0];
            out[1] += s * self.spasm_dir[1];
        }
        if p.tremor_amplitude > 0.0 {
            let w = std::f64::consts::TAU * p.tremor_hz * t;
            out[0] += p.tremor_amplitude * (w + self.tremor_phase[0]).sin();
            out[1] += p.tremor_amplitude * (w + self.tremor_phase[1]).sin();
        }
        self.within_reach(out)
    }

    /// `aim` [deflection, 1] cut to where the hand can reach.
    fn within_reach(&self, aim: [f64; 2]) -> [f64; 2] {
        let p = &self.params;
        let mut out = aim;
        let mag = out[0].hypot(out[1]);
        let lim = p.joystick_range.min(1.0);
        if mag > lim {
            out = [out[0] * lim / mag, out[1] * lim / mag];
        }
        out[1] = out[1].min(p.max_left);
        [out[0].clamp(-1.0, 1.0), out[1].clamp(-1.0, 1.0)]
    }

    /// The hand on a haptic stick at deflection `at` [1] that the motor pushes with
    /// `motor` [N], when it aims at `aim` [1] (from [`DriverModel::hand`]). Pushed
    /// further than `fight_deflection` from its aim, the driver fights: its grip
    /// stiffens by `fight_gain` and it holds its aim. Otherwise it goes along with
    /// the force by `compliance`.
    pub fn hold(
        &mut self,
        aim: [f64; 2],
        at: [f64; 2],
        motor: [f64; 2],
        stick: &JoystickParams,
    ) -> Hand {
        let p = &self.params;
        self.fighting = (at[0] - aim[0]).hypot(at[1] - aim[1]) > p.fight_deflection;
        let (k, follow) = if self.fighting {
            (p.hand_stiffness * p.fight_gain, 0.0)
        } else {
            (p.hand_stiffness, p.compliance)
        };
        // How far the force alone moves the stick against both springs [1].
        let give = (stick.stiffness + k) * stick.travel;
        let aim = self.within_reach([
            aim[0] + follow * motor[0] / give,
            aim[1] + follow * motor[1] / give,
        ]);
        Hand::holding(stick, aim, k, p.hand_damping)
    }

    /// Follows the chair's motion at `v` [m/s] over `dt` [s]: driving where it cannot
    /// look, its belief of the pose drifts ([`DriverParams::blind_drift`]).
    pub fn track(&mut self, v: f64, dt: f64) {
        let blind = !self.params.look_back && v < -0.01;
        if blind && self.params.blind_drift > 0.0 {
            let s = self.params.blind_drift * (v.abs() * dt).sqrt();
            for e in &mut self.belief {
                let n: f64 = StandardNormal.sample(&mut self.rng);
                *e += s * n;
            }
        } else if self.belief != [0.0; 3] {
            let k = (-dt).exp();
            self.belief.iter_mut().for_each(|e| *e *= k);
        }
    }

    /// Where it believes the chair is, at the true pose `pose`.
    pub fn believed(&self, pose: Pose2) -> Pose2 {
        Pose2 {
            x: pose.x + self.belief[0],
            y: pose.y + self.belief[1],
            theta: wrap(pose.theta + self.belief[2]),
        }
    }

    /// Feels whether the assistance holds the chair still against its push at `t`
    /// [s]; held for `held_patience`, it gives up the curve it means (see
    /// [`DriverParams::held_patience`]).
    pub fn feel_held(&mut self, t: f64, held: bool) {
        if !held {
            self.held_since = None;
            return;
        }
        let since = *self.held_since.get_or_insert(t);
        if t - since >= self.params.held_patience && self.plan >= 0 {
            self.refused.retain(|&(_, until)| until > t);
            self.refused
                .push((self.plan, t + self.params.refusal_memory));
            if self.refused.len() >= REFUSALS_BEFORE_BACKING_OFF {
                // Way after way refused: back off the other way, then try again.
                self.back_off_until = t + BACK_OFF_TIME;
                self.back_off_dir = -self.going;
                self.refused.clear();
            }
            self.held_since = Some(t);
            // Decide again now rather than push on.
            self.next_decision = t;
        }
    }

    /// Whether it is fighting the haptic guidance.
    pub fn fighting(&self) -> bool {
        self.fighting
    }

    /// Whether the curve of (v [m/s], ω [rad/s]) is one the assistance refused.
    fn refuses(&self, view: &DriverView<'_>, v: f64, w: f64) -> bool {
        self.refused.iter().any(|&(k, until)| {
            if until <= view.t {
                return false;
            }
            let r = view.paths.paths()[k as usize];
            if (r.v == 0.0) != (v == 0.0) || r.v * v < 0.0 {
                return false;
            }
            if v == 0.0 {
                r.omega * w > 0.0
            } else {
                (r.omega / r.v - w / v).abs() < REFUSED_CURVATURE
            }
        })
    }

    /// Scores every path and returns the best: (index, command [m/s, rad/s]).
    fn choose(&mut self, view: &DriverView<'_>) -> (i32, [f64; 2]) {
        let pose = view.pose;
        let goal = view.goal;
        let here = view.field.cost([pose.x, pose.y]);
        let d_goal = (goal.pose.x - pose.x).hypot(goal.pose.y - pose.y);
        let near = (1.0 - d_goal / 2.0).clamp(0.0, 1.0);
        let backward = goal.direction == Direction::Backward && d_goal < 3.5;
        let forward_only = goal.direction == Direction::Forward;
        let safety = self.params.safety_time;
        // The turn rate its hand can reach to the left [rad/s]; beyond it, the
        // driver does not mean to turn left, and goes round to the right instead.
        let left_reach = self.params.max_left * view.limits[2];
        let no_left = self.params.weak_left();
        let backing_off = self.backing_off(view.t);
        if self.ahead.len() != view.paths.len() {
            self.ahead = view
                .paths
                .paths()
                .iter()
                .map(|p| Pose2::after_arc(p.v, p.omega, LOOK))
                .collect();
        }
        let mut best = (f64::NEG_INFINITY, -1i32, [0.0, 0.0]);
        let mut held_score = None;
        for (k, path) in view.paths.paths().iter().enumerate() {
            let (v, w) = (path.v, path.omega);
            if (backward && v > 0.0) || (forward_only && v < 0.0 && !backing_off) {
                continue;
            }
            if w > left_reach + 0.05 {
                // A driver does not mean a left turn their hand cannot make.
                continue;
            }
            if backing_off && v * self.back_off_dir < 0.0 {
                continue;
            }
            if self.refuses(view, v, w) {
                continue;
            }
            let tf = view.free_time[k] as f64;
            let end = if tf >= LOOK {
                pose.compose(&self.ahead[k])
            } else {
                pose.compose(&Pose2::after_arc(v, w, tf))
            };
            let c = view.field.cost([end.x, end.y]);
            let progress = if c.is_finite() && here.is_finite() {
                here - c
            } else {
                let d1 = (goal.pose.x - end.x).hypot(goal.pose.y - end.y);
                d_goal - d1
            };
            let short = (safety.min(path.horizon) - tf).max(0.0);
            let mut s = progress - 2.0 * short - 0.05 * w.abs();
            if backing_off {
                // Room to turn matters now, not the way: back out where it is free.
                s = tf.min(LOOK) * v.abs() - 2.0 * short - 0.05 * w.abs();
            } else if v < 0.0 && !backward {
                s -= 0.3;
            }
            if tf <= 0.0 {
                s -= 100.0;
            }
            // The heading term only lowers the score: skip it when the rest cannot win
            // (the plan held so far is always scored in full, for the persistence).
            let held = k as i32 == self.plan;
            if s <= best.0 && !held {
                continue;
            }
            // The heading it wants: along its way (backward: facing away), then the
            // goal's heading when near.
            let way = view.field.descent([end.x, end.y]).map(|a| {
                if backward {
                    a + std::f64::consts::PI
                } else {
                    a
                }
            });
            let want = match way {
                Some(a) if near < 1.0 => a + wrap(goal.pose.theta - a) * near,
                _ => goal.pose.theta,
            };
            let heading_err = if goal.tolerance[1] >= std::f64::consts::PI && near > 0.5 {
                0.0
            } else {
                let d = wrap(end.theta - want);
                if no_left && d < -NO_LEFT_SLACK {
                    // It can only turn right: the heading to its left is almost a
                    // full turn away (the long way round is how it gets there).
                    std::f64::consts::TAU + d
                } else {
                    d.abs()
                }
            };
            s -= 0.35 * heading_err;
            if held {
                held_score = Some((s, [v, w]));
            }
            if s > best.0 {
                best = (s, k as i32, [v, w]);
            }
        }
        let (top, mut k, mut cmd) = best;
        // A driver keeps the plan they mean unless another is clearly better.
        if let Some((s, c)) = held_score {
            if s >= top - self.params.persistence {
                (k, cmd) = (self.plan, c);
            }
        }
        // Arrived: stop.
        if d_goal < goal.tolerance[0] * 0.5
            && (goal.tolerance[1] >= std::f64::consts::PI
                || wrap(pose.theta - goal.pose.theta).abs() < goal.tolerance[1] * 0.5)
        {
            cmd = [0.0, 0.0];
        }
        (k, cmd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_group_is_named_and_distinct() {
        let all: Vec<DriverParams> = DRIVER_GROUPS
            .iter()
            .map(|g| DriverParams::group(g).unwrap())
            .collect();
        for (a, g) in all.iter().zip(DRIVER_GROUPS) {
            assert_eq!(a.name, g);
        }
        for i in 1..all.len() {
            let mut x = all[i].clone();
            x.name = "expert".into();
            assert_ne!(x, all[0], "{} differs from the expert", DRIVER_GROUPS[i]);
        }
        assert!(DriverParams::group("wizard").is_none());
    }

    #[test]
    fn a_hand_that_cannot_turn_left_stays_within_its_reach() {
        let p = DriverParams::group("no_left_turn").unwrap();
        let reach = p.max_left;
        assert!(
            reach < WEAK_LEFT,
            "the group's left turns are weak: {reach}"
        );
        let mut d = DriverModel::new(p, rand::SeedableRng::seed_from_u64(3));
        d.target = [0.5, 1.0];
        let mut most = 0.0f64;
        for k in 0..200 {
            let u = d.hand(k as f64 * 0.01, 0.01);
            assert!(u[1] <= reach);
            most = most.max(u[1]);
        }
        assert!(
            most > 0.9 * reach,
            "it still pushes left as far as it can: {most}"
        );
    }

    /// Worst error [deflection, 1] of the signal its hand makes for the signals it
    /// wants: lengths 0.3 and 0.5, 16 directions.
    fn miss(d: &DriverModel) -> f64 {
        let map = d.params.signal_map();
        let a = d.adaptation.as_ref().unwrap();
        let mut worst = 0.0f64;
        for r in [0.3, 0.5] {
            for k in 0..16 {
                let t = k as f64 * std::f64::consts::TAU / 16.0;
                let want = [r * t.cos(), r * t.sin()];
                let got = map.apply(a.hand_for(want));
                worst = worst.max((got[0] - want[0]).hypot(got[1] - want[1]));
            }
        }
        worst
    }

    #[test]
    fn the_hand_learns_the_inverse_of_its_signal_map_within_seconds() {
        let rotated = DriverParams {
            signal_rotation: 10f64.to_radians(),
            ..DriverParams::default()
        };
        let weak = DriverParams {
            signal_gain: [0.7, 0.7],
            signal_offset: [0.05, -0.05],
            signal_dead_zone: 0.1,
            ..DriverParams::default()
        };
        for p in [rotated, weak] {
            let tau = p.adaptation_time;
            let map = p.signal_map();
            let mut d = DriverModel::new(p, rand::SeedableRng::seed_from_u64(2));
            let start = miss(&d);
            assert!(start > 0.08, "the map matters: {start}");
            let dt = 0.01;
            let mut early = f64::NAN;
            // Targets in every direction (golden angle) at three lengths, 0.5 s each.
            for k in 0..(10.0 / dt) as usize {
                if k % 50 == 0 {
                    let n = (k / 50) as f64;
                    let a = n * 2.399_963;
                    let r = [0.3, 0.5, 0.7][(k / 50) % 3];
                    d.target = [r * a.cos(), r * a.sin()];
                }
                let h = d.hand(k as f64 * dt, dt);
                d.observe(h, map.apply(h), dt);
                if k + 1 == (0.25 * tau / dt) as usize {
                    early = miss(&d);
                }
            }
            let end = miss(&d);
            // Learnt over seconds, not at once; after 10 s of pushing every way (10
            // time constants of the default) it pushes the pre-image of what it wants
            // to within 0.02.
            assert!(early > 0.4 * start, "{early} of {start} after τ/4");
            assert!(end < 0.02, "{end} of {start} after 10 s");
        }
        // The identity map: nothing to learn, no adaptation at all.
        let d = DriverModel::new(DriverParams::default(), rand::SeedableRng::seed_from_u64(2));
        assert!(d.adaptation().is_none());
    }

    #[test]
    fn backing_up_unseen_the_belief_drifts_and_comes_back_when_seen() {
        let pose = Pose2::new(1.0, 2.0, 0.5);
        let blind = DriverParams::group("no_look_back").unwrap();
        let mut d = DriverModel::new(blind, rand::SeedableRng::seed_from_u64(5));
        let mut looks =
            DriverModel::new(DriverParams::default(), rand::SeedableRng::seed_from_u64(5));
        // 2 m backwards at 0.5 m/s.
        for _ in 0..400 {
            d.track(-0.5, 0.01);
            looks.track(-0.5, 0.01);
        }
        assert_eq!(looks.believed(pose), pose, "a driver who looks back knows");
        let off = |m: &DriverModel| {
            let b = m.believed(pose);
            (b.x - pose.x).hypot(b.y - pose.y)
        };
        let drift = off(&d);
        assert!(drift > 0.005 && drift < 0.3, "{drift}");
        // Forward, seeing its way: the belief comes back (time constant 1 s).
        for _ in 0..300 {
            d.track(0.5, 0.01);
        }
        assert!(off(&d) < 0.06 * drift, "{} of {drift}", off(&d));
    }

    #[test]
    fn a_hand_goes_along_with_a_gentle_pull_and_fights_a_strong_push() {
        let stick = JoystickParams::default();
        let mk = |compliance: f64| {
            let p = DriverParams {
                compliance,
                ..DriverParams::default()
            };
            DriverModel::new(p, rand::SeedableRng::seed_from_u64(1))
        };
        let aim = [0.5, 0.0];
        let pull = [0.0, 1.0];
        // Near its aim: the grip is the relaxed one and the aim moves with the pull by
        // the compliance's share of what the pull alone does to the stick.
        let (mut stiff, mut soft) = (mk(0.0), mk(1.0));
        let a = stiff.hold(aim, [0.5, 0.05], pull, &stick);
        let b = soft.hold(aim, [0.5, 0.05], pull, &stick);
        assert!(!stiff.fighting() && !soft.fighting());
        assert_eq!(a.aim, aim);
        assert_eq!(a.stiffness, DriverParams::default().hand_stiffness);
        let give = 1.0 / ((stick.stiffness + a.stiffness) * stick.travel);
        assert!((b.aim[1] - give).abs() < 1e-12, "{:?}", b.aim);
        // Pushed far off its aim: it co-contracts and holds its aim.
        let c = soft.hold(aim, [0.5, 0.4], pull, &stick);
        assert!(soft.fighting());
        assert_eq!(c.aim, aim);
        assert_eq!(
            c.stiffness,
            a.stiffness * DriverParams::default().fight_gain
        );
        // A hand that cannot turn left does not follow a pull to the left beyond its reach.
        let mut weak = DriverModel::new(
            DriverParams {
                compliance: 1.0,
                ..DriverParams::group("no_left_turn").unwrap()
            },
            rand::SeedableRng::seed_from_u64(1),
        );
        let d = weak.hold([0.5, 0.25], [0.5, 0.3], [0.0, 3.0], &stick);
        assert!(d.aim[1] <= 0.25 + 1e-12, "{:?}", d.aim);
    }
}
