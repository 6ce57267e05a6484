"""The simulator's records as types that mypy checks: the episode configuration, the
tick record and the metrics, as :class:`typing.TypedDict`.

They describe the plain dicts that cross into and out of the core; nothing here
changes them at run time. A configuration is a set of overrides, so every key of every
configuration type is optional (``total=False``); the tick record's required fields
are those that every record has (``radhar.TICK_FIELDS``). Annotate a configuration to
have mypy check its keys and value types::

    import radhar
    from radhar.types import EpisodeConfig

    config: EpisodeConfig = {"policy": "safety_limiter", "chair": {"v_max": 0.8}}
    ep = radhar.sim.make_episode("corridor", config=config)
    tick = ep.step()                 # a StepRecord
    v, omega = tick["velocity"]      # [m/s], [rad/s]

Units are SI: m, s, rad, m/s, rad/s, N. Written by hand beside the core's structs
(``radhar::sim::EpisodeConfig``, ``radhar::sim::TICK_FIELDS``, ...);
``tests/test_types.py`` holds them to the core: the keys of each equal those of the
core's defaults (:func:`radhar.sim.default_config`) and of ``TICK_FIELDS``, the
defaults' values have the types written here, and mypy flags a wrong key or type.
"""

from __future__ import annotations

import sys
from typing import Literal, TypedDict

if sys.version_info >= (3, 11):
    from typing import NotRequired
else:
    from typing_extensions import NotRequired

__all__ = [
    "AssistConfig",
    "ChairParams",
    "DeflectionParams",
    "DriverParams",
    "EpisodeConfig",
    "EscapeParams",
    "Event",
    "HapticGuidanceParams",
    "JoystickMapParams",
    "JoystickParams",
    "MemoryParams",
    "Metrics",
    "MountPose",
    "OdometryParams",
    "ParametricUserModel",
    "PlanAssistParams",
    "Posture",
    "PredictionParams",
    "SafetyLimiterParams",
    "Scan",
    "ScannerParams",
    "ScreenParams",
    "Spasm",
    "Status",
    "StepRecord",
    "TableUserModel",
    "Tick",
    "TransitionPrior",
    "UserModel",
    "UserModelKind",
]

# --- the configuration (every key optional: the core fills in its defaults) --------


class ChairParams(TypedDict, total=False):
    """The chair's limits and response (``radhar::sim::ChairParams``)."""

    v_max: float  #: top speed forward [m/s]
    v_reverse_max: float  #: top speed backward [m/s]
    omega_max: float  #: top turn rate [rad/s]
    accel: float  #: linear acceleration [m/s²]
    decel: float  #: linear braking [m/s²]
    alpha: float  #: angular acceleration [rad/s²]
    motor_tau: float  #: the motors' time constant [s]


class MountPose(TypedDict, total=False):
    """Where a scanner sits in the robot frame."""

    x: float  #: [m]
    y: float  #: [m]
    theta: float  #: [rad]


class ScannerParams(TypedDict, total=False):
    """One laser scanner (``radhar::sim::ScannerParams``)."""

    name: str
    mount: MountPose
    fov: float  #: field of view [rad]
    beams: int
    range_min: float  #: [m]
    range_max: float  #: [m]
    rate: float  #: scans per second [Hz]
    phase: float  #: time of the first scan [s]
    sigma: float  #: range noise [m]
    sigma_per_m: float  #: range noise per metre of range [1]
    dropout: float  #: probability that a beam returns nothing [1]
    fails_at: float | None  #: the scanner stops delivering at this time [s]; None: never


class OdometryParams(TypedDict, total=False):
    """Odometry noise (``radhar::sim::OdometryParams``)."""

    sigma_v: float  #: relative noise of the speed [1]
    sigma_omega: float  #: relative noise of the turn rate [1]
    sigma_omega_abs: float  #: absolute noise of the turn rate [rad/s]


class DriverParams(TypedDict, total=False):
    """A driver model (``radhar::sim::DriverParams``; the groups:
    :func:`radhar.sim.driver_params`)."""

    name: str
    decision_rate: float  #: [Hz]
    reaction_time: float  #: [s]
    look_back: bool
    fov: float  #: [rad]
    attention: float  #: [rad]
    sight: float  #: [m]
    ignores_people: bool
    people_margin: float  #: [m]
    lapse_rate: float  #: [1/s]
    lapse_duration: float  #: [s]
    safety_time: float  #: [s]
    persistence: float  #: [≈ m of progress]
    aim_noise: float  #: [1]
    hand_omega: float  #: [rad/s]
    hand_zeta: float  #: [1]
    tremor_amplitude: float  #: [1]
    tremor_hz: float  #: [Hz]
    spasm_rate: float  #: [1/s]
    spasm_amplitude: float  #: [1]
    spasm_duration: float  #: [s]
    joystick_range: float  #: [1]
    max_left: float  #: [1]
    arm_out: list[list[float]]  #: windows [t0, t1] [s] with the left arm out
    hand_stiffness: float  #: [N/m at the tip]
    hand_damping: float  #: [N·s/m at the tip]
    compliance: float  #: [1]
    fight_deflection: float  #: [1]
    fight_gain: float  #: [1]
    blind_drift: float
    held_patience: float  #: [s]
    refusal_memory: float  #: [s]
    screen_rate: float  #: [Hz]
    screen_noise: float  #: [1]
    signal_offset: list[float]  #: added to the joystick signal [1] (forward, turn)
    signal_gain: list[float]  #: on each axis of the hand's deflection [1]
    signal_rotation: float  #: of the deflection [rad] (> 0: a forward push turns left)
    signal_dead_zone: float  #: radius, radial [1]
    signal_step: float  #: quantisation of the signal [1] (0: none)
    adapts: bool  #: the hand learns the signal map's inverse
    adaptation_time: float  #: time constant of that learning [s]


class SafetyLimiterParams(TypedDict, total=False):
    """The safety limiter (``radhar::control::SafetyLimiter``; :class:`radhar.SafetyLimiter`)."""

    decel: float  #: braking [m/s²]
    angular_decel: float  #: angular braking [rad/s²]
    reaction: float  #: [s]
    margin: float  #: [m]
    angular_margin: float  #: [rad]


class DeflectionParams(TypedDict, total=False):
    """The limiter's deflection (``radhar::control::Deflection``)."""

    reach: float  #: [m]
    turn_weight: float  #: [1]
    hysteresis: float  #: [1, a squared share]
    posterior_weight: float  #: [1]


class EscapeParams(TypedDict, total=False):
    """The release from contact (``radhar::assist::Escape``)."""

    speed: float  #: [m/s]
    rate: float  #: [rad/s]
    keep: float  #: [m]
    slack: float  #: [m]
    closest: float  #: [m]
    step: float  #: [m]
    band: float  #: [m]
    candidates: int  #: paths tried per cycle


class MemoryParams(TypedDict, total=False):
    """The local map's memory (``radhar::assist::Memory``)."""

    seconds: float  #: [s]
    distance: float  #: [m]
    max_points: int
    tolerance: float  #: [m]
    people_margin: float  #: [m]
    guard: float  #: [m]


class ParametricUserModel(TypedDict, total=False):
    """The parametric user model: Gaussian deflections about each plan's command."""

    sigma: list[float]  #: (forward, turn) [1]
    delay: float  #: [s]
    v_max: float  #: [m/s]
    v_reverse_max: float  #: [m/s]
    omega_max: float  #: [rad/s]


class TableUserModel(TypedDict, total=False):
    """A tabulated user model (fitted by :mod:`radhar.learn`)."""

    bins: list[float]
    mean: list[list[float]]  #: (forward, turn) per bin [1]
    std: list[list[float]]  #: (forward, turn) per bin [1]
    delay: float  #: [s]


class UserModelKind(TypedDict, total=False):
    """One of its keys: ``parametric`` or ``table``."""

    parametric: ParametricUserModel
    table: TableUserModel


class Spasm(TypedDict):
    """A user model's hidden spasm state (``radhar::recognition::Spasm``): spasms start
    at ``onset_rate`` and last an exponentially distributed time of mean ``duration``.
    Both keys are required."""

    onset_rate: float  #: [1/s], finite and >= 0
    duration: float  #: [s], positive and finite


class UserModel(TypedDict, total=False):
    """A user model (``radhar::recognition::UserModel``; :class:`radhar.PlanFilter`).

    ``spasm`` is left out unless set (the core's default has none, and writes none
    back): without it the filter has no spasm state."""

    kind: UserModelKind
    outlier: float  #: [1]
    spasm: NotRequired[Spasm]


class TransitionPrior(TypedDict, total=False):
    """The plan transition prior (``radhar::recognition::TransitionPrior``)."""

    width: list[float]  #: (forward, turn) [1]
    switch_rate: float  #: [1/s]
    free_scale: float  #: [s]
    limits: list[float]  #: v_max [m/s], v_reverse_max [m/s], omega_max [rad/s]


class PlanAssistParams(TypedDict, total=False):
    """Plan assistance (``radhar::sim::PlanAssist``)."""

    autonomy: float | None  #: [1]; None: the driver group's level
    levels: dict[str, float]  #: level of autonomy per driver group [1]
    user_model: UserModel
    prior: TransitionPrior


class JoystickParams(TypedDict, total=False):
    """The haptic stick (``radhar::control::JoystickParams``; :class:`radhar.Joystick`)."""

    mass: float  #: [kg]
    stiffness: float  #: [N/m]
    damping: float  #: [N·s/m]
    travel: float  #: [m]
    motor_limit: float  #: [N]
    max_step: float  #: [s]


class JoystickMapParams(TypedDict, total=False):
    """Deflection to command (``radhar::control::JoystickMap``; :class:`radhar.JoystickMap`)."""

    dead_zone: float  #: [1]
    exponent: float  #: [1]
    v_max: float  #: [m/s]
    v_reverse_max: float  #: [m/s]
    omega_max: float  #: [rad/s]


class HapticGuidanceParams(TypedDict, total=False):
    """Haptic guidance (``radhar::control::HapticGuidance``; :class:`radhar.HapticGuidance`)."""

    free_length: float  #: [m]
    spread: float  #: [1]
    resist: float  #: [N]
    bend: float  #: [N per unit of freedom per unit deflection]
    max_force: float  #: [N]
    follow: float  #: [N per unit deflection]


class ScreenParams(TypedDict, total=False):
    """The visual-guidance screen (``radhar::assist::Screen``)."""

    sectors: int
    step: float  #: [s]


class PredictionParams(TypedDict, total=False):
    """People as timed obstacles (``radhar::assist::Prediction``)."""

    horizon: float  #: [s]
    window: float  #: [s]
    margin: float  #: [m]
    spacing: float  #: [m]


class EpisodeConfig(TypedDict, total=False):
    """An episode's configuration (``radhar::sim::EpisodeConfig``; the defaults:
    :func:`radhar.sim.default_config`). ``policy`` is a policy's name
    (:func:`radhar.parse_policy`, e.g. ``"haptic+safety_limiter"``)."""

    tick_hz: float  #: [Hz]
    seed: int
    chair: ChairParams
    scanners: list[ScannerParams]
    odometry: OdometryParams
    stale_after: float  #: [s]
    stop_on_collision: bool
    world_resolution: float  #: [m]
    driver: DriverParams
    nav_resolution: float  #: [m]
    nav_clearance: float  #: [m]
    policy: str
    limiter: SafetyLimiterParams
    deflection: DeflectionParams
    escape: EscapeParams
    memory: MemoryParams
    assist: PlanAssistParams
    joystick: JoystickParams
    haptic: HapticGuidanceParams
    screen: ScreenParams
    prediction: PredictionParams
    score_recognition_hz: float  #: [Hz]


class AssistConfig(TypedDict, total=False):
    """The settings of :class:`radhar.Assistance` (``radhar::assist::AssistConfig``)."""

    policy: str
    limits: list[float]  #: v_max [m/s], v_reverse_max [m/s], omega_max [rad/s]
    stale_after: float  #: [s]
    limiter: SafetyLimiterParams
    deflection: DeflectionParams
    escape: EscapeParams
    assist: PlanAssistParams
    autonomy: float  #: [1]
    haptic: HapticGuidanceParams
    screen: ScreenParams
    prediction: PredictionParams
    memory: MemoryParams


# --- the tick record (``radhar.TICK_FIELDS``) ---------------------------------------

#: A step's status (``radhar::sim::Status``).
Status = Literal["running", "succeeded", "timed_out", "collided", "invalid_input", "finished"]
#: The driver's posture (``radhar::sim::Posture``).
Posture = Literal["upright", "arm_out_left"]


class Scan(TypedDict):
    """A scan taken this tick."""

    name: str
    t: float  #: [s]
    mount: list[float]  #: x [m], y [m], theta [rad]
    angle_min: float  #: [rad]
    angle_increment: float  #: [rad]
    range_max: float  #: [m]
    ranges: list[float]  #: [m]


class _TickRequired(TypedDict):
    t: float
    pose: list[float]
    odom: list[float]
    velocity: list[float]
    joystick: list[float]
    user_command: list[float]
    command: list[float]
    intended_plan: int
    status: Status
    posture: Posture
    people: list[list[float]]


class Tick(_TickRequired, total=False):
    """One tick's record, as the episode log stores it: the fields of
    ``radhar.TICK_FIELDS`` (their units and bounds are there), the required ones in
    every record."""

    plans: list[float]
    posterior: list[float]
    force: list[float]
    aim: list[float]
    hand_force: float
    scans: list[Scan]
    perception_stale: bool
    clearance: float
    goal: int
    occupied_cells: int


class Event(TypedDict):
    """An event of the episode (a contact, a goal reached, an assistance stop, ...)."""

    t: float  #: [s]
    kind: str
    x: float  #: [m, world]
    y: float  #: [m, world]
    speed: float  #: [m/s]
    detail: str


class StepRecord(Tick):
    """What :meth:`radhar.Episode.step` returns: the tick record and this tick's
    events (which the log keeps on a topic of its own)."""

    events: list[Event]


# --- the metrics --------------------------------------------------------------------


class Metrics(TypedDict):
    """An episode's metrics (``radhar::sim::Metrics``; :meth:`radhar.Episode.metrics`)."""

    success: bool
    completion_time: float | None  #: [s]
    duration: float  #: [s]
    collisions: int
    first_collision: float | None  #: [s]
    min_clearance: float  #: [m]
    path_length: float  #: [m]
    jerk_rms: float  #: [m/s³]
    goals_reached: int
    effort: float  #: [1]
    guidance_force: float  #: [N]
    disagreement: float  #: [1]
    interventions: int
    intervention_time: float  #: [s]
    intervention_strength: float  #: [1]
    recognition_top1: float | None  #: [1]
    recognition_mass: float | None  #: [1]
    recognition_top1_within: float | None  #: [1], within δ in command space
    recognition_mass_within: float | None  #: [1]
    recognition_command_error: float | None  #: [1, deflection]
    recognition_ticks: int | None  #: updates scored
    recognition_blocked: int | None  #: updates with every plan blocked, apart
    recognition_unscored: int | None  #: updates with no meant plan
