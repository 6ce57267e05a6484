"""The wheelchair simulator: built-in scenarios, drivers and closed-loop episodes.

The native core steps everything (world, scanners, people, the driver model, the
collision check of every path, contacts) at a fixed tick; this module finds the
built-in scenarios, builds the shared collision table once per process, turns
settings dicts into the core's configuration and runs episodes -- with the core's
driver model, or with a driver written in Python -- optionally logging them as MCAP.

* :func:`scenario_names`, :func:`load_scenario` -- the built-in scenarios (elevator,
  doorway, corridor, docking, home_tour) or any scenario file;
* :func:`default_config`, :func:`driver_params` -- the episode configuration and the
  driver groups (:data:`DRIVER_GROUPS`) as plain dicts (typed as
  :class:`radhar.types.EpisodeConfig` and :class:`radhar.types.DriverParams`);
* :func:`default_table` -- the paper's 1000 paths × (upright, arm out) on the 2 cm grid;
  :func:`chair_table` the same for a chair preset's footprints;
* :func:`configure` -- a configuration's full form and its table (the chair it names);
* :func:`make_episode`, :func:`run_episode` -- episodes; a Python driver is any object
  with ``act(record) -> (forward, turn)`` (see :class:`Driver`);
* :func:`recognise_drive` -- an episode followed by a plan filter, scored against the
  plan the driver meant.

Example::

    from radhar.sim import run_episode

    result = run_episode("elevator", driver="starter", seed=3, log="elevator.mcap")
    print(result["metrics"]["success"], result["metrics"]["completion_time"])
"""

from __future__ import annotations

import copy
import json
import os
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Callable, Protocol, Union, cast

import numpy as np

import radhar
from radhar import _core, recognition
from radhar.types import DriverParams, EpisodeConfig, Event, StepRecord, TransitionPrior, UserModel

__all__ = [
    "CHAIR_PRESETS",
    "DRIVER_GROUPS",
    "SCENARIO_DIR",
    "Driver",
    "ScenarioNotFoundError",
    "chair_of",
    "chair_preset",
    "chair_table",
    "configure",
    "default_config",
    "default_table",
    "driver_action",
    "driver_params",
    "load_scenario",
    "make_episode",
    "merge_config",
    "recognise_drive",
    "resolve_chair",
    "run_episode",
    "scenario_names",
]

#: Folder of the built-in scenario files.
SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"
#: Names of the driver groups (RADHAR's user groups and cases).
DRIVER_GROUPS: tuple[str, ...] = tuple(_core.DRIVER_GROUPS)

ScenarioLike = Union[str, "os.PathLike[str]", radhar.Scenario]


class Driver(Protocol):
    """A driver written in Python: given the last tick's record, moves the joystick.

    ``act`` returns the deflection (forward, turn), or, to have the recognition scored
    against what it means, a mapping ``{"joystick": (forward, turn), "meant_plan": k}``
    (an index into the path set) or ``{"joystick": ..., "meant_command": (v, omega)}``
    ([m/s], [rad/s]; read as the plan nearest to it in command space). A driver that
    does not say is not scored: its episode's ``recognition_unscored`` counts the
    updates and the scores are None (see :func:`driver_action`)."""

    def act(self, record: StepRecord) -> tuple[float, float] | Mapping[str, Any]:
        """Joystick deflection (forward, turn) in [-1, 1] (turn > 0 = left), alone or
        with the plan or command meant."""
        ...


def driver_action(value: Any) -> tuple[tuple[float, float], dict[str, Any]]:
    """What a :class:`Driver`'s ``act`` returned, as (joystick, the keyword arguments
    of :meth:`radhar.Episode.step` that say what it means: ``meant_plan`` or
    ``meant_command``, or none). ValueError when it is neither a pair nor such a
    mapping."""
    meant: dict[str, Any] = {}
    stick = value
    if isinstance(value, Mapping):
        extra = set(value) - {"joystick", "meant_plan", "meant_command"}
        if "joystick" not in value or extra:
            raise ValueError(
                f"a driver's action mapping has joystick and at most one of meant_plan, meant_command; "
                f"got keys {sorted(value)}"
            )
        stick = value["joystick"]
        if value.get("meant_plan") is not None and value.get("meant_command") is not None:
            raise ValueError("a driver's action gives meant_plan or meant_command, not both")
        if value.get("meant_plan") is not None:
            k = value["meant_plan"]
            if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
                raise ValueError(f"meant_plan must be a plan index (an int); got {k!r:.60}")
            meant["meant_plan"] = int(k)
        elif value.get("meant_command") is not None:
            v, w = value["meant_command"]
            meant["meant_command"] = (float(v), float(w))
    try:
        forward, turn = stick
        return (float(forward), float(turn)), meant
    except (TypeError, ValueError):
        raise ValueError(f"expected (forward, turn), two numbers in [-1, 1]; got {stick!r:.80}") from None


def scenario_names() -> list[str]:
    """Names of the built-in scenarios."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


class ScenarioNotFoundError(FileNotFoundError, ValueError):
    """A scenario that is neither a built-in name nor a file: an OSError, as a missing
    file is, and a ValueError, as a bad argument is."""


def load_scenario(scenario: ScenarioLike) -> radhar.Scenario:
    """A built-in scenario by name, a scenario file, or a :class:`radhar.Scenario` as is.

    The one lookup (the gym environment and the suites use it too): a name of
    :func:`scenario_names` is the built-in scenario, even where a file of that name
    lies in the working directory; anything else is read as a file
    (:class:`ScenarioNotFoundError` when there is none)."""
    if isinstance(scenario, radhar.Scenario):
        return scenario
    text = os.fspath(scenario)
    if text in scenario_names():
        return radhar.Scenario.load(SCENARIO_DIR / f"{text}.yaml")
    if not os.path.exists(text):
        raise ScenarioNotFoundError(
            f"scenario {text!r} is neither a file nor a built-in scenario (built-in: {', '.join(scenario_names())})"
        )
    return radhar.Scenario.load(text)


def default_config() -> EpisodeConfig:
    """The default episode configuration: tick, seed, chair, scanners, odometry, driver."""
    config: EpisodeConfig = json.loads(_core.default_config())
    return config


def driver_params(group: str) -> DriverParams:
    """The parameters of a driver group (:data:`DRIVER_GROUPS`) as a dict."""
    params: DriverParams = json.loads(_core.driver_params(group))
    return params


def merge_config(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """`base` with `over` merged in, as episode configurations are overridden: nested
    mappings merge key by key, anything else replaces; neither input is changed."""
    out = copy.deepcopy(dict(base))
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = merge_config(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


#: Names of the built-in chairs (``radhar::sim::CHAIR_PRESETS``): ``default`` and chairs
#: from measured figures (``whill_model_cr``).
CHAIR_PRESETS: tuple[str, ...] = tuple(_core.CHAIR_PRESETS)


def chair_preset(name: str) -> dict[str, Any]:
    """The built-in chair `name` (:data:`CHAIR_PRESETS`): ``name``, ``source`` (which
    figures are measured, which our choice), ``config`` (what it sets in an episode
    configuration: ``chair``, ``scanners`` and the recognition's limits under
    ``assist``) and ``footprints`` (upright, arm out). :class:`radhar.ConfigError` at
    ``chair.preset`` for another name."""
    preset: dict[str, Any] = json.loads(_core.chair_preset(name))
    return preset


def chair_of(config: Mapping[str, Any] | None) -> str | None:
    """The built-in chair an episode configuration names, or None: ``chair:
    whill_model_cr``, or ``chair: {preset: whill_model_cr, ...}`` (the preset with the
    rest of the mapping over it)."""
    chair = (config or {}).get("chair")
    if isinstance(chair, str):
        return chair
    if isinstance(chair, Mapping) and "preset" in chair:
        name = chair["preset"]
        if not isinstance(name, str):
            allowed = f"is not a chair preset (one of {', '.join(CHAIR_PRESETS)})"
            e = radhar.ConfigError(f"chair.preset: {name!r} {allowed}")
            e.path, e.value, e.allowed = "chair.preset", repr(name), allowed
            raise e
        return name
    return None


#: The chair's limits an episode configuration's ``chair`` holds, in the order of the
#: recognition's ``limits`` [m/s, m/s, rad/s].
_LIMIT_FIELDS = ("v_max", "v_reverse_max", "omega_max")


def resolve_chair(config: Mapping[str, Any] | None, default: str | None = None) -> dict[str, Any]:
    """`config` (overrides of :func:`default_config`) with its chair resolved: the
    preset it names (:func:`chair_of`; else `default`, e.g. the scenario's
    ``chair``) put in -- the preset's settings, then the configuration's own over
    them (the chair's fields given beside ``preset`` over the preset's chair) -- and
    the recognition's full-deflection limits (the parametric user model's and the
    transition prior's) made those of the chair it ends with, the preset's or the
    default chair's with the fields given over it (``chair: {v_max: 0.5}`` is
    recognised with 0.5 m/s), except those `config` sets itself. The joystick drives
    the chair through its limits, so a plan's predicted deflection must use them.
    A configuration that names no preset and no chair field, as it is."""
    own = dict(config or {})
    name = chair_of(own) or default
    chair = own.get("chair")
    over = {k: v for k, v in chair.items() if k != "preset"} if isinstance(chair, Mapping) else {}
    if name is None:
        if not over:
            return own
        out = merge_config(own, {})
        base = default_config()["chair"]
    else:
        rest = {k: v for k, v in own.items() if k != "chair"}
        out = merge_config(chair_preset(name)["config"], rest)
        base = out["chair"]
    out["chair"] = merge_config(base, over)
    return merge_config(out, _recognition_limits(own, out["chair"]))


def _recognition_limits(own: Mapping[str, Any], chair: Mapping[str, Any]) -> dict[str, Any]:
    """The recognition's limits of `chair` as configuration overrides, leaving out
    those the configuration `own` sets itself (and the parametric model's where it
    names another kind of user model)."""

    # A value of the wrong type is left in place, for the core to refuse by its path.
    def mapping(v: Any) -> Mapping[str, Any] | None:
        return {} if v is None else v if isinstance(v, Mapping) else None

    limits = [chair.get(k) for k in _LIMIT_FIELDS]
    out: dict[str, Any] = {}
    assist = mapping(own.get("assist"))
    if assist is None:
        return out
    prior = mapping(assist.get("prior"))
    if prior is not None and "limits" not in prior:
        out["prior"] = {"limits": limits}
    model = mapping(assist.get("user_model"))
    kind = None if model is None else mapping(model.get("kind"))
    given = None if kind is None or set(kind) - {"parametric"} else mapping(kind.get("parametric"))
    if given is not None:
        parametric = {k: v for k, v in zip(_LIMIT_FIELDS, limits) if k not in given}
        if parametric:
            out["user_model"] = {"kind": {"parametric": parametric}}
    return {"assist": out} if out else {}


def _check_table(table: radhar.CollisionTable, name: str) -> None:
    """Refuses a collision table built for another chair than the preset `name`."""
    want = chair_preset(name)["footprints"]
    got = [[p.tolist() for p in f.polygons] for f in table.footprints]
    if got != want:
        raise radhar.ConfigError(
            f"chair: the collision table given was not built for chair {name!r} (its footprints differ); "
            f"give no table, or radhar.sim.chair_table({name!r})"
        )


_TABLE: radhar.CollisionTable | None = None
_TABLE_LOCK = threading.Lock()
_CHAIR_TABLES: dict[str, radhar.CollisionTable] = {}


def chair_table(config: Mapping[str, Any] | str | None = None) -> radhar.CollisionTable:
    """The collision table of the chair a configuration names (:func:`chair_of`; or a
    preset's name): :func:`default_table` for the default chair, else that preset's
    footprints on the same paths and grid; built once per process and shared."""
    name = config if isinstance(config, str) else chair_of(config)
    if name is None or name == "default":
        return default_table()
    with _TABLE_LOCK:
        table = _CHAIR_TABLES.get(name)
        if table is None:
            table = _CHAIR_TABLES[name] = _core.chair_table(name)
        return table


def default_table() -> radhar.CollisionTable:
    """The paper's 1000 paths with the default chair upright and with the left arm out,
    on the paper's 2 cm grid; built once per process (about 0.3 s) and shared."""
    global _TABLE
    with _TABLE_LOCK:
        if _TABLE is None:
            # The core's own default (`Episode::default_table`): one definition.
            _TABLE = _core.default_table()
        return _TABLE


def configure(
    scenario: radhar.Scenario,
    config: Mapping[str, Any] | None = None,
    table: radhar.CollisionTable | None = None,
) -> tuple[dict[str, Any], radhar.CollisionTable]:
    """The full episode configuration of `config` (overrides merged over
    :func:`default_config`) on `scenario`, and the collision table for it: the chair
    preset the configuration names (``chair: whill_model_cr``), else the scenario's
    (its ``chair``), brings its settings (:func:`resolve_chair`) and, without a
    `table`, its table (:func:`chair_table`); a `table` built for another chair is
    refused (:class:`radhar.ConfigError`). The one way from a configuration to its
    table: :func:`make_episode` and the Gymnasium environment take it."""
    name = chair_of(config) or scenario.chair
    if table is None:
        table = chair_table(name)
    elif name is not None:
        _check_table(table, name)
    return merge_config(default_config(), resolve_chair(config, scenario.chair)), table


def make_episode(
    scenario: ScenarioLike,
    *,
    driver: str | DriverParams | Mapping[str, Any] = "expert",
    seed: int = 0,
    config: EpisodeConfig | Mapping[str, Any] | None = None,
    table: radhar.CollisionTable | None = None,
    world: radhar.World | None = None,
) -> radhar.Episode:
    """A :class:`radhar.Episode`: `driver` is a group name or a parameter dict (merged
    over the expert's), `config` overrides merged over :func:`default_config`, with
    the chair's settings and table as :func:`configure` finds them."""
    scen = load_scenario(scenario)
    cfg, table = configure(scen, config, table)
    if isinstance(driver, str):
        cfg["driver"] = driver_params(driver)
    else:
        cfg["driver"] = merge_config(driver_params("expert"), driver)
    cfg["seed"] = int(seed)
    return radhar.Episode(scen, table, config=cfg, world=world)


def run_episode(
    scenario: ScenarioLike,
    *,
    driver: str | DriverParams | Mapping[str, Any] | Driver = "expert",
    seed: int = 0,
    config: EpisodeConfig | Mapping[str, Any] | None = None,
    log: str | os.PathLike[str] | None = None,
    plans_every: int = 10,
    table: radhar.CollisionTable | None = None,
    on_tick: Callable[[StepRecord], None] | None = None,
    recognise: bool | str | os.PathLike[str] | Mapping[str, Any] = False,
) -> dict[str, Any]:
    """Runs an episode to its end; returns ``{"status", "metrics", "events", "ticks"}``.

    `driver` is a group name, a parameter dict, or a Python :class:`Driver` (its
    ``act`` sees the last tick's record, with ``plans``). With `log`, every tick is
    written to an MCAP episode log (``plans`` every `plans_every` ticks).

    With `recognise` (True for the episode's own user model and prior, those of
    its configuration with its chair's limits, or a model file or document of
    :mod:`radhar.learn`), a :class:`radhar.PlanFilter` follows the joystick every
    tick: each record gets its ``posterior`` (logged with the plans), and the result
    a ``recognition`` score against the plan the driver model meant
    (:func:`radhar.recognition.score`, without the per-tick arrays).
    """
    python_driver = cast("Driver", driver) if hasattr(driver, "act") else None
    model: str | Mapping[str, Any] = "expert" if python_driver is not None else driver  # type: ignore[assignment]
    scen = load_scenario(scenario)
    ep = make_episode(scen, driver=model, seed=seed, config=config, table=table)
    writer = None
    if log is not None:
        from radhar.io.episode_log import EpisodeLogWriter

        meta = {
            "scenario": scen.name,
            "seed": int(seed),
            "tick_hz": float(json.loads(ep.config())["tick_hz"]),
            "radhar_version": radhar.__version__,
            "driver": driver_params(model) if isinstance(model, str) else dict(model),
            "policy": json.loads(ep.config())["policy"],
            "paths": (table or default_table()).paths.array.tolist(),
            "chair": json.loads(ep.config())["chair"],
            # The chair's outline, for a replay to draw (radhar drive): its preset's
            # name (None for a table of no preset) and the footprints the episode used.
            "chair_preset": chair_of(config) or scen.chair or (None if table is not None else "default"),
            "footprints": [[p.tolist() for p in f.polygons] for f in ep.footprints],
        }
        writer = EpisodeLogWriter(log, meta)
    events: list[Event] = []
    ticks = 0
    record: StepRecord | None = None
    follower = None
    if recognise is not False:
        doc = None if recognise is True else recognise
        if doc is not None and not isinstance(doc, Mapping):
            from radhar import learn

            doc = learn.load_model(doc)
        models: Mapping[str, Any] = {} if doc is None else doc
        follower = recognition.PlanFollower.for_episode(
            ep, (table or default_table()).paths, models.get("user_model"), models.get("prior")
        )
    dt = 1.0 / float(json.loads(ep.config())["tick_hz"])
    try:
        status = "running"
        while status == "running":
            log_plans = writer is not None and ticks % plans_every == 0
            want_plans = python_driver is not None or follower is not None or log_plans
            if python_driver is not None:
                stick, meant = (
                    ((0.0, 0.0), {}) if record is None else driver_action(python_driver.act(record))
                )
                record = ep.step(joystick=stick, plans=True, **meant)
            else:
                record = ep.step(plans=want_plans)
            ticks += 1
            status = record["status"]
            events.extend(record["events"])
            if follower is not None:
                record["posterior"] = follower.follow(ep, record, dt).tolist()
            if on_tick is not None:
                on_tick(record)
            if writer is not None:
                tick = {k: v for k, v in record.items() if k != "events"}
                if not log_plans:
                    tick.pop("plans", None)
                    tick.pop("posterior", None)
                writer.write_tick(tick)
                for e in record["events"]:
                    writer.write_event(e)
    finally:
        if writer is not None:
            writer.close()
    metrics = ep.metrics()
    result = {"status": status, "metrics": metrics, "events": events, "ticks": ticks}
    unscored = metrics.get("recognition_unscored") or 0
    if python_driver is not None and unscored > 0 and not metrics.get("recognition_ticks"):
        import warnings

        warnings.warn(
            f"the recognition was not scored: the Python driver said no meant plan on any of "
            f"{unscored} updates (return {{'joystick': ..., 'meant_plan': k}} from act to score it)",
            stacklevel=2,
        )
    score = None if follower is None else follower.score()
    if score is not None:
        result["recognition"] = score
    return result


def recognise_drive(
    scenario: ScenarioLike,
    *,
    driver: str | DriverParams | Mapping[str, Any] = "expert",
    seed: int = 0,
    user_model: UserModel | Mapping[str, Any] | None = None,
    prior: TransitionPrior | Mapping[str, Any] | None = None,
    config: EpisodeConfig | Mapping[str, Any] | None = None,
    table: radhar.CollisionTable | None = None,
) -> dict[str, Any]:
    """Runs a simulated episode with a driver model and follows its joystick signal
    tick by tick with a plan filter (:class:`radhar.recognition.PlanFollower`: the
    models given, or the episode's own, with its chair's limits; under ``plan_assist``
    without models of its own, the filter that acts); returns
    :func:`radhar.recognition.score` against the plan the driver meant (blocked ticks
    apart, in command space for the episode's chair), plus ``status``."""
    ep = make_episode(scenario, driver=driver, seed=seed, config=config, table=table)
    follower = recognition.PlanFollower.for_episode(ep, (table or default_table()).paths, user_model, prior)
    dt = 1.0 / float(json.loads(ep.config())["tick_hz"])
    status = "running"
    while status == "running":
        rec = ep.step(plans=True)
        status = rec["status"]
        follower.follow(ep, rec, dt)
    res = recognition.score(
        np.array(follower.posteriors),
        np.array(follower.truth),
        blocked=np.array(follower.blocked),
        commands=follower.commands(),
    )
    res["status"] = status
    return res
