"""``radhar bench``: the repeatable benchmark of navigation assistance.

A *suite* is a YAML file that names scenarios × drivers × assistance policies × seeds
(and, optionally, the paper's elevator experiment, Table I). Expanding it gives one
*job* per episode; the jobs run on local processes (default) or on a Ray cluster
(``--engine ray``), each worker process building the collision table and the
rasterised worlds once. Every episode is run by the core, deterministic given its
seed, so the same suite, seeds and radhar version give the same numbers bit for bit,
whatever the engine or the number of workers: rows are put in the order of the
suite's definition, and the wall-clock figures are kept apart under ``"timing"``.

Suite file (``radhar_suite: 1``; relative paths resolve against the suite's folder)::

    radhar_suite: 1
    name: my-suite
    description: what it is for
    scenarios: all                       # or [elevator, my_room.yaml, ...]
    drivers:                             # or all
      - expert                           # a driver group (radhar.sim.DRIVER_GROUPS)
      - {name: slow_expert, group: expert, params: {reaction_time: 0.6}}
      - {name: wall_follower, class: "my_drivers.py:WallFollower", args: {gain: 0.5}}
    policies:
      - none                             # a core policy, passed through as config["policy"]
      - {name: gentle_haptic, config: {policy: haptic, haptic: {max_force: 1.5}}}
    seeds: 3                             # 0, 1, 2; or a list [0, 5, 7]
    config: {}                           # episode configuration over radhar.sim.default_config()
                                         # (and SUITE_CONFIG: recognition scored at 10 Hz)
    max_time: null                       # cut every episode at this simulated time [s]
    table1: {scenario: elevator, runs: 10}   # the paper's Table I (or true)
    report:
      moments:                           # force fields and posteriors drawn at these moments
        - {scenario: elevator, driver: expert, params: {look_back: false}, policy: haptic,
           seed: 0, fractions: [0.3, 0.7]}   # or times: [2.0, 4.0] [s]

A Python driver class is ``"module:Class"`` or ``"file.py:Class"``: one object per
episode, ``Class(**args)``, whose ``act(record) -> (forward, turn)`` moves the joystick
every tick (see :class:`radhar.sim.Driver`); ``reset(seed)`` is called first when it
has one. A file is imported under a private module name: keep its script part under
``if __name__ == "__main__":``.

Results (:func:`write_results`): ``suite.json`` (the configuration, versions, the
sha256 of every scenario file, one row per episode, summaries per driver × policy,
scenario × policy and policy, Table I, and ``timing``), ``suite.csv`` (one row per
episode), ``trajectories.npz`` (each episode's (t [s], x [m], y [m], theta [rad]) at
10 Hz, named by the row's key with ``/`` written ``__``) and ``report.html``
(:mod:`radhar.bench.report`).

Row fields: ``key``, ``part`` (``grid`` or ``table1``), ``condition`` (Table I's
``type1`` ...), ``scenario``, ``driver``, ``policy``, ``seed``, ``status``, then every
metric of :meth:`radhar.Episode.metrics` as the core gives it: success, completion
time [s], duration [s], collisions, minimum clearance [m], path length [m], effort
(mean hand force [N]), disagreement [1], interventions, intervention time [s] and
strength [1], guidance force [N], recognition top-1 and mass [1] (null without
recognition), ... The bit-for-bit part is ``rows``, ``digest``, ``summary`` and
``table1``; ``timing`` holds the wall-clock figures.

Example::

    from radhar.bench import suite
    s = suite.load_suite("quick")
    res = suite.run_suite(s, workers=2)
    print(res.doc["summary"]["by_policy"])
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import importlib
import importlib.util
import json
import math
import os
import platform
import re
import signal
import statistics
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import radhar
from radhar import sim
from radhar.io.limits import LimitError, load_yaml

#: Most seeds a suite lists or counts, and most Table I runs [1]: far above any
#: benchmark's, and small enough that expanding the suite costs nothing.
MAX_SEEDS = 10_000
#: Seeds are integers in [0, 2⁶³) (the core's random streams take 64-bit seeds).
SEED_LIMIT = 2**63
from radhar.io.outputs import check_folder

__all__ = [
    "SUITE_DIR",
    "TABLE1_CONDITIONS",
    "DriverSpec",
    "Job",
    "PolicySpec",
    "Results",
    "Suite",
    "SuiteError",
    "expand",
    "load_suite",
    "parse_suite",
    "run_job",
    "run_suite",
    "suite_names",
    "write_results",
]

#: Folder of the built-in suite files.
SUITE_DIR = Path(__file__).resolve().parent.parent / "suites"
#: Format version of suite files (``radhar_suite:``) and of ``suite.json``.
SUITE_FORMAT = 1

#: The three conditions of the paper's elevator experiment (Table I): backwards into
#: the elevator from the fixed start, the expert driver, (1) no guidance but allowed to
#: look back over the shoulder, (2) visual guidance, (3) haptic guidance, both without
#: looking back.
TABLE1_CONDITIONS: dict[str, dict[str, Any]] = {
    "type1": {
        "what": "no guidance, looking back over the shoulder allowed",
        "driver": "expert",
        "params": {"look_back": True},
        "policy": "none",
    },
    "type2": {
        "what": "visual guidance, no looking back",
        "driver": "expert",
        "params": {"look_back": False},
        "policy": "visual",
    },
    "type3": {
        "what": "haptic guidance, no looking back",
        "driver": "expert",
        "params": {"look_back": False},
        "policy": "haptic",
    },
}

#: Episode configuration under every suite's own ``config``: the plan recognition is
#: scored at 10 Hz (twice the paper's decision rate) under every policy, by a filter
#: that does not act.
SUITE_CONFIG: dict[str, Any] = {"score_recognition_hz": 10.0}

#: Per-episode wall-clock limit [s] unless the suite (``episode_timeout:``) or the
#: command line (``--episode-timeout``) says otherwise: an episode of the built-in
#: scenarios takes well under a second with the core's drivers and a few seconds
#: with a Python one, so only a hung driver meets it.
DEFAULT_EPISODE_TIMEOUT = 300.0

#: Metrics shown in the printed tables and summarised, in this order, where present
#: (every metric of the core is kept in the rows): name -> (header, unit, format).
TABLE_METRICS: dict[str, tuple[str, str, str]] = {
    "completion_time": ("time", "s", "{:.1f}"),
    "collisions": ("collisions", "", "{:.0f}"),
    "min_clearance": ("clear.", "m", "{:.3f}"),
    "path_length": ("path", "m", "{:.1f}"),
    "effort": ("effort", "N", "{:.2f}"),
    "disagreement": ("disagr.", "", "{:.3f}"),
    "interventions": ("interv.", "", "{:.1f}"),
    "intervention_time": ("interv. t", "s", "{:.1f}"),
    "intervention_strength": ("interv. str.", "", "{:.3f}"),
    "guidance_force": ("guid. F", "N", "{:.2f}"),
    "recognition_top1": ("rec. top-1", "", "{:.3f}"),
    "recognition_mass": ("rec. mass", "", "{:.3f}"),
}

_SUITE_KEYS = {
    "radhar_suite",
    "name",
    "description",
    "scenarios",
    "drivers",
    "policies",
    "seeds",
    "config",
    "max_time",
    "episode_timeout",
    "table1",
    "report",
}
_DRIVER_KEYS = {"name", "group", "params", "class", "args"}
_POLICY_KEYS = {"name", "config"}
_TABLE1_KEYS = {"scenario", "runs", "seed"}
_REPORT_KEYS = {"moments"}
_MOMENT_KEYS = {"scenario", "driver", "params", "policy", "seed", "times", "fractions"}


class SuiteError(ValueError):
    """A suite file or suite definition is wrong: the message names the file and the field."""


# ------------------------------------------------------------------------------ definition


@dataclass(frozen=True)
class DriverSpec:
    """A driver of a suite: a group's parameters (with overrides) or a Python class.

    `params` is the full parameter set of the core's driver model (the group's, with
    the overrides merged in); `cls` is ``"module:Class"`` or ``"file.py:Class"``
    (absolute path) for a Python driver, `args` its constructor's keyword arguments.
    """

    name: str
    params: Mapping[str, Any] | None = None
    cls: str | None = None
    args: Mapping[str, Any] = field(default_factory=dict)
    group: str | None = None


@dataclass(frozen=True)
class PolicySpec:
    """An assistance policy: a name and the episode configuration it sets
    (``{"policy": name}`` for a core policy)."""

    name: str
    config: Mapping[str, Any]


@dataclass(frozen=True)
class ScenarioSpec:
    """A scenario of a suite: its name (as the scenario file says) and its file."""

    name: str
    file: Path
    label: str


@dataclass(frozen=True)
class Moment:
    """An episode whose force field and posterior the report draws at chosen moments:
    at `times` [s] or at `fractions` of its duration."""

    scenario: ScenarioSpec
    driver: DriverSpec
    policy: PolicySpec
    seed: int
    times: tuple[float, ...] = ()
    fractions: tuple[float, ...] = ()


@dataclass
class Suite:
    """A parsed suite: what :func:`expand` turns into jobs."""

    name: str
    source: str
    description: str
    scenarios: list[ScenarioSpec]
    drivers: list[DriverSpec]
    policies: list[PolicySpec]
    seeds: list[int]
    config: dict[str, Any] = field(default_factory=dict)
    max_time: float | None = None
    episode_timeout: float = DEFAULT_EPISODE_TIMEOUT
    table1: dict[str, Any] | None = None
    moments: list[Moment] = field(default_factory=list)
    definition: dict[str, Any] = field(default_factory=dict)
    sha256: str | None = None


def suite_names() -> list[str]:
    """Names of the built-in suites (``default``, ``elevator``, ``quick``, ...)."""
    return sorted(p.stem for p in SUITE_DIR.glob("*.yaml"))


def _reals(value: Any, source: str, where: str) -> tuple[float, ...]:
    """A list of finite numbers (not bools), as floats; SuiteError naming `where` otherwise."""
    if not isinstance(value, list) or any(
        isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in value
    ):
        raise SuiteError(f"{_where(source, where)}: a list of finite numbers, got {value!r:.60}")
    return tuple(float(v) for v in value)


def load_suite(suite: str | os.PathLike[str]) -> Suite:
    """A built-in suite by name, or a suite YAML file; raises :class:`SuiteError`
    (naming the file and the field) for a malformed one, ``OSError`` when unreadable."""
    import yaml  # type: ignore[import-untyped]

    text = os.fspath(suite)
    path = SUITE_DIR / f"{text}.yaml" if text in suite_names() else Path(text)
    if not path.is_file():
        raise SuiteError(
            f"{text}: no such suite; give a suite file or one of the built-in suites: "
            f"{', '.join(suite_names())}"
        )
    raw = path.read_bytes()
    try:
        doc = load_yaml(raw.decode("utf-8"))
    except LimitError as e:
        raise SuiteError(f"{path}: {e}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = "" if mark is None else f" line {mark.line + 1}, column {mark.column + 1}:"
        problem = getattr(e, "problem", None) or " ".join(str(e).split())
        raise SuiteError(f"{path}:{where} not valid YAML: {problem}") from None
    except UnicodeDecodeError as e:
        raise SuiteError(f"{path}: not UTF-8 text: {e}") from None
    except (ValueError, TypeError, OverflowError) as e:
        # A tagged scalar its tag cannot hold (`!!float runs`, `!!int 1e999`).
        raise SuiteError(f"{path}: not valid YAML: a value its tag cannot hold: {e}") from None
    s = parse_suite(doc, source=str(path), folder=path.parent)
    s.sha256 = hashlib.sha256(raw).hexdigest()
    return s


def _where(source: str, field_name: str) -> str:
    return f"{source}: {field_name}"


def _check_keys(doc: Mapping[str, Any], allowed: set[str], source: str, where: str) -> None:
    for key in doc:
        if key not in allowed:
            prefix = f"{where}." if where else ""
            raise SuiteError(
                f"{_where(source, prefix + str(key))}: unknown key; allowed: {', '.join(sorted(allowed))}"
            )


def _mapping(value: Any, source: str, where: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise SuiteError(f"{_where(source, where)}: expected a mapping, got {type(value).__name__}")
    return dict(value)


def _check_config_keys(over: Mapping[str, Any], base: Mapping[str, Any], source: str, where: str) -> None:
    """Every key of `over` must be a key of `base` (recursively, where `base` has a
    mapping with fixed keys); names the first unknown one."""
    for key, value in over.items():
        if key not in base:
            raise SuiteError(
                f"{_where(source, f'{where}.{key}')}: unknown configuration key; "
                f"known: {', '.join(sorted(base))}"
            )
        sub = base[key]
        if isinstance(value, Mapping) and isinstance(sub, Mapping) and sub and key not in ("driver",):
            _check_config_keys(value, sub, source, f"{where}.{key}")


def _scenario(item: Any, source: str, where: str, folder: Path | None) -> ScenarioSpec:
    if not isinstance(item, str):
        raise SuiteError(f"{_where(source, where)}: a scenario is a built-in name or a file path")
    builtin = sim.scenario_names()
    if item in builtin:
        path = sim.SCENARIO_DIR / f"{item}.yaml"
    else:
        path = Path(item)
        if not path.is_absolute() and folder is not None:
            path = folder / path
        try:
            found = path.is_file()
        except OSError:  # a name the file system cannot hold (too long, ...)
            found = False
        if not found:
            raise SuiteError(
                f"{_where(source, where)}: unknown scenario {item!r}; give a scenario file "
                f"or one of the built-in scenarios: {', '.join(builtin)}"
            )
    try:
        scen = sim.load_scenario(path)
    except ValueError as e:  # ScenarioError: names the file, line and field
        raise SuiteError(f"{_where(source, where)}: {e}") from None
    return ScenarioSpec(name=scen.name, file=path.resolve(), label=item)


def _driver(item: Any, source: str, where: str, folder: Path | None) -> DriverSpec:
    groups = sim.DRIVER_GROUPS
    if isinstance(item, str):
        if item not in groups:
            raise SuiteError(
                f"{_where(source, where)}: unknown driver group {item!r}; choose one of "
                f"{', '.join(groups)}, or give {{name, group, params}} or {{name, class, args}}"
            )
        return DriverSpec(name=item, params=sim.driver_params(item), group=item)
    if not isinstance(item, Mapping):
        raise SuiteError(f"{_where(source, where)}: a driver is a group name or a mapping")
    _check_keys(item, _DRIVER_KEYS, source, where)
    name = item.get("name")
    if not isinstance(name, str) or not name:
        raise SuiteError(f"{_where(source, where + '.name')}: a driver needs a name")
    if "class" in item:
        if "group" in item or "params" in item:
            raise SuiteError(
                f"{_where(source, where)}: a Python driver (class) takes args, not group or params"
            )
        cls = item["class"]
        if not isinstance(cls, str) or ":" not in cls:
            raise SuiteError(
                f"{_where(source, where + '.class')}: give 'module:Class' or 'file.py:Class', got {cls!r}"
            )
        mod, _, attr = cls.rpartition(":")
        if mod.endswith(".py"):
            p = Path(mod)
            if not p.is_absolute() and folder is not None:
                p = folder / p
            if not p.is_file():
                raise SuiteError(f"{_where(source, where + '.class')}: no such file {p}")
            cls = f"{p.resolve()}:{attr}"
        args = _mapping(item.get("args"), source, where + ".args")
        try:
            _load_class(cls)
        except Exception as e:  # noqa: BLE001 -- any import error is the user's to fix
            raise SuiteError(f"{_where(source, where + '.class')}: cannot load {cls}: {e}") from None
        return DriverSpec(name=name, cls=cls, args=args)
    group = item.get("group", "expert")
    if group not in groups:
        raise SuiteError(
            f"{_where(source, where + '.group')}: unknown driver group {group!r}; choose one of "
            f"{', '.join(groups)}"
        )
    over = _mapping(item.get("params"), source, where + ".params")
    base = sim.driver_params(group)
    for key in over:
        if key not in base:
            raise SuiteError(
                f"{_where(source, f'{where}.params.{key}')}: unknown driver parameter; "
                f"known: {', '.join(sorted(base))}"
            )
    params = sim.merge_config(base, over)
    params["name"] = name
    return DriverSpec(name=name, params=params, group=group)


def _policy(item: Any, source: str, where: str) -> PolicySpec:
    if isinstance(item, str):
        return PolicySpec(name=item, config={"policy": item})
    if not isinstance(item, Mapping):
        raise SuiteError(f"{_where(source, where)}: a policy is a name or {{name, config}}")
    _check_keys(item, _POLICY_KEYS, source, where)
    name = item.get("name")
    if not isinstance(name, str) or not name:
        raise SuiteError(f"{_where(source, where + '.name')}: a policy needs a name")
    config = _mapping(item.get("config"), source, where + ".config")
    config.setdefault("policy", name)
    return PolicySpec(name=name, config=config)


def _seeds(value: Any, source: str, where: str) -> list[int]:
    if isinstance(value, bool):
        raise SuiteError(f"{_where(source, where)}: give a count or a list of seeds")
    if isinstance(value, int):
        if not 1 <= value <= MAX_SEEDS:
            raise SuiteError(f"{_where(source, where)}: at least one seed and at most {MAX_SEEDS}")
        return list(range(value))
    if (
        isinstance(value, list)
        and value
        and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        if len(value) > MAX_SEEDS:
            raise SuiteError(f"{_where(source, where)}: at most {MAX_SEEDS} seeds")
        if any(not 0 <= v < SEED_LIMIT for v in value) or len(set(value)) != len(value):
            raise SuiteError(f"{_where(source, where)}: seeds are distinct integers in [0, 2^63)")
        return list(value)
    raise SuiteError(f"{_where(source, where)}: give a count or a list of seeds (integers >= 0)")


def _names_unique(items: Sequence[Any], source: str, where: str) -> None:
    seen: set[str] = set()
    for k, it in enumerate(items):
        if it.name in seen:
            raise SuiteError(f"{_where(source, f'{where}[{k}]')}: {it.name!r} appears twice")
        seen.add(it.name)


def _validate_episode(
    scen: ScenarioSpec, driver: DriverSpec, policy: PolicySpec, config: Mapping[str, Any], where: str
) -> None:
    """Builds one episode of the combination, so that the core refuses a bad policy or
    parameter value now, with the suite's field in the message, not in a worker."""
    cfg = sim.merge_config(config, policy.config)
    try:
        sim.make_episode(
            str(scen.file),
            driver=dict(driver.params) if driver.params is not None else "expert",
            config=cfg,
            seed=0,
        )
    except ValueError as e:
        # The core reads the configuration as JSON text: its position in that text
        # means nothing to the suite's author.
        message = re.sub(r" at line \d+ column \d+$", "", " ".join(str(e).split()))
        raise SuiteError(f"{where}: {message}") from None


def parse_suite(doc: Any, *, source: str = "<suite>", folder: Path | None = None) -> Suite:
    """A :class:`Suite` from the plain data of a suite file (`source` names it in errors,
    relative paths resolve against `folder`)."""
    if not isinstance(doc, Mapping):
        raise SuiteError(f"{source}: a suite file is a mapping with radhar_suite, scenarios, drivers, ...")
    _check_keys(doc, _SUITE_KEYS, source, "")
    version = doc.get("radhar_suite")
    if version != SUITE_FORMAT:
        raise SuiteError(
            f"{_where(source, 'radhar_suite')}: expected {SUITE_FORMAT} (the suite format), got {version!r}"
        )
    name = doc.get("name")
    if not isinstance(name, str) or not name:
        raise SuiteError(f"{_where(source, 'name')}: a suite needs a name")
    for key in ("scenarios", "drivers", "policies"):
        if key not in doc:
            raise SuiteError(f"{_where(source, key)}: missing")

    raw_scen = doc["scenarios"]
    raw_scen = sim.scenario_names() if raw_scen == "all" else raw_scen
    if not isinstance(raw_scen, list) or not raw_scen:
        raise SuiteError(f"{_where(source, 'scenarios')}: give 'all' or a list of scenarios")
    scenarios = [_scenario(it, source, f"scenarios[{k}]", folder) for k, it in enumerate(raw_scen)]
    raw_drv = doc["drivers"]
    raw_drv = list(sim.DRIVER_GROUPS) if raw_drv == "all" else raw_drv
    if not isinstance(raw_drv, list) or not raw_drv:
        raise SuiteError(f"{_where(source, 'drivers')}: give 'all' or a list of drivers")
    drivers = [_driver(it, source, f"drivers[{k}]", folder) for k, it in enumerate(raw_drv)]
    raw_pol = doc["policies"]
    if not isinstance(raw_pol, list) or not raw_pol:
        raise SuiteError(f"{_where(source, 'policies')}: give a list of policies")
    policies = [_policy(it, source, f"policies[{k}]") for k, it in enumerate(raw_pol)]
    _names_unique(scenarios, source, "scenarios")
    _names_unique(drivers, source, "drivers")
    _names_unique(policies, source, "policies")
    seeds = _seeds(doc.get("seeds", 1), source, "seeds")

    base_config = sim.default_config()
    # Every episode's recognition is scored (by a filter that does not act), unless
    # the suite says otherwise.
    config = sim.merge_config(SUITE_CONFIG, _mapping(doc.get("config"), source, "config"))
    _check_config_keys(config, base_config, source, "config")
    for k, p in enumerate(policies):
        _check_config_keys(p.config, base_config, source, f"policies[{k}].config")
    max_time = doc.get("max_time")
    if max_time is not None and (
        isinstance(max_time, bool)
        or not isinstance(max_time, (int, float))
        or not (math.isfinite(max_time) and max_time > 0)
    ):
        raise SuiteError(f"{_where(source, 'max_time')}: a positive number of seconds, or null")
    timeout = doc.get("episode_timeout", DEFAULT_EPISODE_TIMEOUT)
    if (
        isinstance(timeout, bool)
        or not isinstance(timeout, (int, float))
        or not (math.isfinite(timeout) and timeout > 0)
    ):
        raise SuiteError(
            f"{_where(source, 'episode_timeout')}: the per-episode wall-clock limit, a positive "
            f"number of seconds (default {DEFAULT_EPISODE_TIMEOUT:g})"
        )

    table1: dict[str, Any] | None = None
    raw_t1 = doc.get("table1")
    if raw_t1 is True:
        raw_t1 = {}
    if raw_t1 not in (None, False):
        t1 = _mapping(raw_t1, source, "table1")
        _check_keys(t1, _TABLE1_KEYS, source, "table1")
        runs = t1.get("runs", 10)
        if isinstance(runs, bool) or not isinstance(runs, int) or not 1 <= runs <= MAX_SEEDS:
            raise SuiteError(f"{_where(source, 'table1.runs')}: a number of runs from 1 to {MAX_SEEDS}")
        seed0 = t1.get("seed", 0)
        if isinstance(seed0, bool) or not isinstance(seed0, int) or not 0 <= seed0 <= SEED_LIMIT - runs:
            raise SuiteError(
                f"{_where(source, 'table1.seed')}: the first seed, an integer in [0, 2^63 - runs]"
            )
        table1 = {
            "scenario": _scenario(t1.get("scenario", "elevator"), source, "table1.scenario", folder),
            "seeds": list(range(seed0, seed0 + runs)),
        }

    report = _mapping(doc.get("report"), source, "report")
    _check_keys(report, _REPORT_KEYS, source, "report")
    moments = []
    raw_m = report.get("moments", [])
    if not isinstance(raw_m, list):
        raise SuiteError(f"{_where(source, 'report.moments')}: a list")
    for k, m in enumerate(raw_m):
        w = f"report.moments[{k}]"
        m = _mapping(m, source, w)
        _check_keys(m, _MOMENT_KEYS, source, w)
        drv = {"name": m.get("driver", "expert"), "group": m.get("driver", "expert")}
        if "params" in m:
            drv["params"] = m["params"]
        times = _reals(m.get("times", []), source, w + ".times")
        fractions = _reals(m.get("fractions", []), source, w + ".fractions")
        seed = m.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise SuiteError(f"{_where(source, w + '.seed')}: an integer >= 0, got {seed!r:.40}")
        if not times and not fractions:
            raise SuiteError(f"{_where(source, w)}: give times [s] or fractions of the run")
        if any(not (0 <= f <= 1) for f in fractions) or any(t < 0 for t in times):
            raise SuiteError(f"{_where(source, w)}: times >= 0 s, fractions in [0, 1]")
        moments.append(
            Moment(
                scenario=_scenario(m.get("scenario", "elevator"), source, w + ".scenario", folder),
                driver=_driver(drv, source, w, folder),
                policy=_policy(m.get("policy", "haptic"), source, w + ".policy"),
                seed=seed,
                times=times,
                fractions=fractions,
            )
        )

    suite = Suite(
        name=name,
        source=source,
        description=" ".join(str(doc.get("description", "")).split()),
        scenarios=scenarios,
        drivers=drivers,
        policies=policies,
        seeds=seeds,
        config=config,
        max_time=None if max_time is None else float(max_time),
        episode_timeout=float(timeout),
        table1=table1,
        moments=moments,
    )
    # The core judges policy names and parameter values: one episode per driver and
    # per policy (and per Table I condition), on the first scenario.
    first = scenarios[0]
    expert = DriverSpec(name="expert", params=sim.driver_params("expert"))
    _validate_episode(first, expert, PolicySpec("none", {}), config, _where(source, "config"))
    # The policies first: each driver is then built under policies[0], which must
    # not be blamed on the driver.
    for k, p in enumerate(policies):
        _validate_episode(first, expert, p, config, _where(source, f"policies[{k}]"))
    for k, d in enumerate(drivers):
        if d.params is not None:
            _validate_episode(first, d, policies[0], config, _where(source, f"drivers[{k}]"))
    if table1 is not None:
        for cond in TABLE1_CONDITIONS.values():
            pol = PolicySpec(cond["policy"], {"policy": cond["policy"]})
            _validate_episode(table1["scenario"], expert, pol, config, _where(source, "table1"))
    suite.definition = _definition(suite)
    return suite


def _definition(s: Suite) -> dict[str, Any]:
    """The suite as resolved plain data (what the results record as the configuration)."""
    return {
        "name": s.name,
        "description": s.description,
        "scenarios": [{"name": sc.name, "file": str(sc.file)} for sc in s.scenarios],
        "drivers": [
            {"name": d.name, "group": d.group, "params": d.params, "class": d.cls, "args": dict(d.args)}
            for d in s.drivers
        ],
        "policies": [{"name": p.name, "config": dict(p.config)} for p in s.policies],
        "seeds": list(s.seeds),
        "config": s.config,
        "max_time": s.max_time,
        "episode_timeout": s.episode_timeout,
        "table1": None
        if s.table1 is None
        else {
            "scenario": s.table1["scenario"].name,
            "seeds": s.table1["seeds"],
            "conditions": TABLE1_CONDITIONS,
        },
    }


# ------------------------------------------------------------------------------------ jobs


@dataclass(frozen=True)
class Job:
    """One episode of a suite: plain data, so it pickles for any engine.

    `part` is ``"grid"`` (scenarios × drivers × policies × seeds) or ``"table1"``
    (then `condition` is ``"type1"``, ...); `config` is the episode configuration
    override (JSON text) over :func:`radhar.sim.default_config`.
    """

    index: int
    part: str
    condition: str | None
    scenario: str
    scenario_file: str
    driver: str
    driver_params: str | None
    driver_class: str | None
    driver_args: str
    policy: str
    config: str
    seed: int
    max_time: float | None

    @property
    def key(self) -> str:
        """A unique, readable name of the job: part/condition/scenario/driver/policy/seed."""
        return "/".join(
            [self.part, self.condition or "-", self.scenario, self.driver, self.policy, str(self.seed)]
        )


def _job(
    index: int,
    part: str,
    condition: str | None,
    scen: ScenarioSpec,
    driver: DriverSpec,
    policy: PolicySpec,
    config: Mapping[str, Any],
    seed: int,
    max_time: float | None,
) -> Job:
    return Job(
        index=index,
        part=part,
        condition=condition,
        scenario=scen.name,
        scenario_file=str(scen.file),
        driver=driver.name,
        driver_params=None if driver.params is None else json.dumps(driver.params, sort_keys=True),
        driver_class=driver.cls,
        driver_args=json.dumps(dict(driver.args), sort_keys=True),
        policy=policy.name,
        config=json.dumps(sim.merge_config(config, policy.config), sort_keys=True),
        seed=int(seed),
        max_time=max_time,
    )


def expand(suite: Suite, seed_offset: int = 0) -> list[Job]:
    """The suite's jobs in the order of its definition: the grid (scenario, driver,
    policy, seed, the last varying fastest), then Table I (condition, run)."""
    jobs: list[Job] = []
    for scen in suite.scenarios:
        for d in suite.drivers:
            for p in suite.policies:
                for s in suite.seeds:
                    jobs.append(
                        _job(
                            len(jobs), "grid", None, scen, d, p, suite.config, s + seed_offset, suite.max_time
                        )
                    )
    if suite.table1 is not None:
        scen = suite.table1["scenario"]
        for cond, c in TABLE1_CONDITIONS.items():
            params = sim.merge_config(sim.driver_params(c["driver"]), c["params"])
            d = DriverSpec(name=c["driver"], params=params, group=c["driver"])
            p = PolicySpec(name=c["policy"], config={"policy": c["policy"]})
            for s in suite.table1["seeds"]:
                jobs.append(_job(len(jobs), "table1", cond, scen, d, p, suite.config, s + seed_offset, None))
    return jobs


# ---------------------------------------------------------------------------------- worker

_SCENARIOS: dict[str, radhar.Scenario] = {}
_WORLDS: dict[tuple[str, float], radhar.World] = {}
_CLASSES: dict[str, Any] = {}


def _init_worker() -> None:
    """Process initializer: the collision table, built once per worker process."""
    sim.default_table()


def _load_class(spec: str) -> Any:
    """The class named ``"module:Class"`` or ``"/abs/file.py:Class"`` (cached per process)."""
    if spec in _CLASSES:
        return _CLASSES[spec]
    mod_name, _, attr = spec.rpartition(":")
    if mod_name.endswith(".py"):
        path = Path(mod_name)
        private = "_radhar_suite_driver_" + hashlib.sha256(str(path).encode()).hexdigest()[:12]
        module = sys.modules.get(private)
        if module is None:
            loader_spec = importlib.util.spec_from_file_location(private, path)
            if loader_spec is None or loader_spec.loader is None:
                raise ImportError(f"cannot import {path}")
            module = importlib.util.module_from_spec(loader_spec)
            sys.modules[private] = module
            try:
                loader_spec.loader.exec_module(module)
            except BaseException:
                del sys.modules[private]
                raise
    else:
        module = importlib.import_module(mod_name)
    obj = module
    for part in attr.split("."):
        obj = getattr(obj, part)
    if not callable(obj):
        raise TypeError(f"{spec} is not a class")
    _CLASSES[spec] = obj
    return obj


def _scenario_and_world(file: str, resolution: float) -> tuple[radhar.Scenario, radhar.World]:
    scen = _SCENARIOS.get(file)
    if scen is None:
        scen = _SCENARIOS[file] = sim.load_scenario(file)
    world = _WORLDS.get((file, resolution))
    if world is None:
        world = _WORLDS[(file, resolution)] = radhar.World(scen, resolution)
    return scen, world


def _clean(value: Any) -> Any:
    """JSON-safe metrics: numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, Mapping):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_clean(v) for v in value]
    return value


class EpisodeFailure(Exception):
    """An episode that could not run to its end: `kind` is ``"exception"`` (the
    Python driver raised, or exited), ``"bad_action"`` (its ``act`` returned what is
    not a joystick deflection), ``"timeout"`` or ``"worker_died"``; the message names
    the driver and the episode."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


def _stick(value: Any, job: Job, t: float) -> tuple[float, float]:
    """`value` as a joystick deflection (forward, turn), or :class:`EpisodeFailure`
    naming the driver, the episode and the time [s]."""
    try:
        forward, turn = value
        pair = (float(forward), float(turn))
    except (TypeError, ValueError):
        raise EpisodeFailure(
            "bad_action",
            f"driver {job.driver}, episode {job.key}: act returned {value!r:.80} at t = {t:.2f} s; "
            "expected (forward, turn), two numbers in [-1, 1]",
        ) from None
    return pair


def _step_loop(ep: radhar.Episode, act: Callable[[Any], Any], job: Job) -> str:
    """Steps `ep` in Python to its end (or the job's `max_time` [s]) with a Python
    driver moving the joystick; returns the status. A deflection the core refuses
    (non-finite or outside [-1, 1] under policy ``none``; under another policy the
    core brakes the chair, as for any broken joystick signal) is an
    :class:`EpisodeFailure` naming the driver and the episode."""
    hz = float(json.loads(ep.config())["tick_hz"])
    max_time = job.max_time
    record: dict[str, Any] | None = None
    status = "running"
    while status == "running" and (max_time is None or ep.time < max_time - 0.5 / hz):
        stick = (0.0, 0.0) if record is None else _stick(act(record), job, ep.time)
        try:
            record = ep.step(joystick=stick, plans=True)
        except ValueError:
            raise EpisodeFailure(
                "bad_action",
                f"driver {job.driver}, episode {job.key}: act returned ({stick[0]!r}, {stick[1]!r}) "
                f"at t = {ep.time:.2f} s; the joystick is (forward, turn), each finite and in [-1, 1]",
            ) from None
        status = record["status"]
    return ep.status


def _job_fields(job: Job) -> dict[str, Any]:
    """The fields of a row that name its episode (before the status), in row order."""
    return {
        "key": job.key,
        "part": job.part,
        "condition": job.condition,
        "scenario": job.scenario,
        "driver": job.driver,
        "policy": job.policy,
        "seed": job.seed,
    }


def failed_output(job: Job, kind: str, message: str, wall_s: float = 0.0) -> dict[str, Any]:
    """The output of an episode that failed: a row with the job's fields, status
    ``"error"``, ``error_kind`` (see :class:`EpisodeFailure`) and ``error`` (the
    message), no metrics, and an empty trajectory."""
    row: dict[str, Any] = {
        **_job_fields(job),
        "status": "error",
        "error_kind": kind,
        "error": message,
    }
    return {"index": job.index, "row": row, "trajectory": np.empty((0, 4)), "wall_s": wall_s}


def run_job_safe(job: Job) -> dict[str, Any]:
    """:func:`run_job`, with a failure of the episode (an exception, ``SystemExit``
    included, in the driver's constructor, ``reset`` or ``act``, or in the episode)
    returned as :func:`failed_output` instead of raised. ``KeyboardInterrupt`` is
    not caught: an interruption is the user's, not the episode's."""
    t0 = time.perf_counter()
    try:
        return run_job(job)
    except EpisodeFailure as e:
        return failed_output(job, e.kind, str(e), time.perf_counter() - t0)
    except (Exception, SystemExit) as e:  # noqa: BLE001 -- a driver may raise anything
        what = " ".join(str(e).split()) or "(no message)"
        if isinstance(e, SystemExit):
            what = f"the driver called exit ({e.code!r}); a driver returns a deflection instead"
        message = f"driver {job.driver}, episode {job.key}: {type(e).__name__}: {what}"
        return failed_output(job, "exception", message, time.perf_counter() - t0)


def run_job(job: Job) -> dict[str, Any]:
    """Runs one job in this process; returns ``{"index", "row", "trajectory", "wall_s"}``.

    The row holds the job's fields, the status and every metric of the core (floats
    exactly as the core gives them; a non-finite one as None). `trajectory` is (n, 4):
    t [s], x [m], y [m], theta [rad] at 10 Hz.
    """
    t0 = time.perf_counter()
    config = json.loads(job.config)
    resolution = float(sim.merge_config(sim.default_config(), config).get("world_resolution", 0.02))
    scen, world = _scenario_and_world(job.scenario_file, resolution)
    params = json.loads(job.driver_params) if job.driver_params is not None else "expert"
    # No table given: the chair's (the default, or the preset the configuration or
    # the scenario names), built once per process.
    ep = sim.make_episode(scen, driver=params, seed=job.seed, config=config, world=world)
    if job.driver_class is not None:
        obj = _load_class(job.driver_class)(**json.loads(job.driver_args))
        if hasattr(obj, "reset"):
            obj.reset(job.seed)
        status = _step_loop(ep, obj.act, job)
    else:
        status = ep.run(job.max_time)
    # The core's own 10 Hz record of the true pose, whoever drove.
    traj = np.asarray(ep.trajectory(), dtype=np.float64).reshape(-1, 4)
    row: dict[str, Any] = {
        **_job_fields(job),
        "status": status,
    }
    for k, v in ep.metrics().items():
        if k not in row:
            row[k] = _clean(v)
    return {"index": job.index, "row": row, "trajectory": traj, "wall_s": time.perf_counter() - t0}


# ---------------------------------------------------------------------------------- engines

Progress = Callable[[int, int], None]


def _run_local(
    jobs: Sequence[Job], workers: int, timeout: float | None, on_out: Callable[[dict[str, Any]], None]
) -> None:
    """Runs `jobs` on `workers` local processes (:mod:`radhar.bench.pool`), each
    episode within `timeout` [s] of wall-clock time; with one worker and no limit, in
    this process (the same numbers; a debugger can follow the driver)."""
    if workers <= 1 and timeout is None:
        _init_worker()
        for j in jobs:
            on_out(run_job_safe(j))
        return
    from radhar.bench.pool import run_pool

    run_pool(
        _longest_first(jobs),
        workers=workers,
        timeout=timeout,
        init=_init_worker,
        func=run_job_safe,
        on_done=on_out,
        on_fail=lambda job, kind, message: on_out(
            failed_output(
                job,
                kind,
                f"driver {job.driver}, episode {job.key}: {message}",
                (timeout or 0.0) if kind == "timeout" else 0.0,
            )
        ),
    )


def _cpus() -> int:
    """CPUs this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _longest_first(jobs: Sequence[Job]) -> list[Job]:
    """Jobs of the longest scenarios first (by the time limit), so that the workers
    finish together; the order of the results does not depend on it."""
    limits: dict[str, float] = {}
    for j in jobs:
        if j.scenario_file not in limits:
            limits[j.scenario_file] = float(sim.load_scenario(j.scenario_file).time_limit)
    return sorted(jobs, key=lambda j: (-limits[j.scenario_file], j.index))


def _ray_remote() -> Any:
    import ray

    @ray.remote(num_cpus=1)
    def run_remote(job: Job) -> dict[str, Any]:
        return run_job_safe(job)

    return run_remote


def _run_ray(
    jobs: Sequence[Job],
    address: str | None,
    timeout: float | None,
    on_out: Callable[[dict[str, Any]], None],
) -> int:
    """Runs `jobs` on Ray, at most one per cluster CPU at a time so that a job's clock
    starts about when it starts; one that runs past `timeout` [s] is cancelled (its
    worker killed) and becomes a failed row. Returns the cluster's CPU count."""
    try:
        import ray
    except ImportError:
        raise SuiteError("--engine ray needs Ray: pip install ray") from None
    started = False
    if not ray.is_initialized():
        kwargs: dict[str, Any] = {"log_to_driver": False, "logging_level": "ERROR"}
        where = (
            f"reach the Ray cluster at {address}"
            if address
            else "start a local Ray (or reach the one RAY_ADDRESS names)"
        )
        # No address and no RAY_ADDRESS: a fresh local Ray, never a stale cluster file's.
        target = address or os.environ.get("RAY_ADDRESS") or "local"
        try:
            ray.init(address=target, **kwargs)
        except ConnectionError as e:
            raise SuiteError(f"--engine ray: cannot {where}: {' '.join(str(e).split())}") from None
        started = True
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        remote = _ray_remote()
        todo = _longest_first(jobs)[::-1]
        running: dict[Any, tuple[Job, float]] = {}
        while todo or running:
            while todo and len(running) < max(1, cpus):
                job = todo.pop()
                running[remote.remote(job)] = (job, time.monotonic())
            wait_s = None
            if timeout is not None:
                first = min(t for _, t in running.values())
                wait_s = max(0.0, first + timeout - time.monotonic())
            done, _ = ray.wait(list(running), num_returns=1, timeout=wait_s)
            for ref in done:
                job, _ = running.pop(ref)
                try:
                    on_out(ray.get(ref))
                except ray.exceptions.RayError as e:
                    what = " ".join(str(e).split())[:300]
                    on_out(
                        failed_output(job, "worker_died", f"driver {job.driver}, episode {job.key}: {what}")
                    )
            if timeout is not None:
                now = time.monotonic()
                for ref, (job, t0) in list(running.items()):
                    if now - t0 >= timeout:
                        ray.cancel(ref, force=True)
                        del running[ref]
                        on_out(
                            failed_output(
                                job,
                                "timeout",
                                f"driver {job.driver}, episode {job.key}: ran past the per-episode "
                                f"wall-clock limit of {timeout:g} s (the suite's episode_timeout, "
                                "--episode-timeout); its Ray task was cancelled",
                                timeout,
                            )
                        )
        return cpus
    finally:
        if started:
            ray.shutdown()


# -------------------------------------------------------------------------------- results


@dataclass
class Results:
    """A finished suite: `doc` is what ``suite.json`` holds, `trajectories` each row's
    (t, x, y, theta) array by row key, `suite` the definition it ran."""

    doc: dict[str, Any]
    trajectories: dict[str, np.ndarray]
    suite: Suite


def _mean(values: Iterable[float]) -> float | None:
    vals = list(values)
    return math.fsum(vals) / len(vals) if vals else None


def _numeric(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def summarise(rows: Sequence[Mapping[str, Any]], by: Sequence[str]) -> list[dict[str, Any]]:
    """Rows grouped by the fields `by`, in the order the groups first appear: runs,
    errors (runs that failed to run to their end: status ``"error"``, counted among
    the runs, as unsuccessful), successes, success rate, collisions (total) and
    collided runs, the completion time
    [s] averaged over the successful runs and every other numeric metric averaged over
    the runs that have it (null where none has)."""
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in by), []).append(r)
    skip = {"seed", "success", "collisions", "completion_time", "first_collision"}
    metric_names: list[str] = []
    for r in rows:
        for k, v in r.items():
            if k not in skip and k not in metric_names and _numeric(v):
                metric_names.append(k)
    out = []
    for key, rs in groups.items():
        s: dict[str, Any] = dict(zip(by, key))
        succ = [r for r in rs if r.get("success")]
        s["runs"] = len(rs)
        s["errors"] = sum(1 for r in rs if r.get("status") == "error")
        s["successes"] = len(succ)
        s["success_rate"] = len(succ) / len(rs)
        s["collisions"] = int(sum(int(r.get("collisions") or 0) for r in rs))
        s["collided"] = sum(1 for r in rs if (r.get("collisions") or 0) > 0)
        s["completion_time"] = _mean(
            float(r["completion_time"]) for r in succ if _numeric(r.get("completion_time"))
        )
        for m in metric_names:
            s[m] = _mean(float(r[m]) for r in rs if _numeric(r.get(m)))
        out.append(s)
    return out


def table1(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The paper's Table I from the rows of the elevator experiment: per condition the
    time of each run [s] (the completion time, or the duration of a run that failed),
    which runs succeeded, successes, collisions (total), and the mean and sample
    standard deviation of the times of the successful runs [s] (null with fewer than
    1 and 2 successes)."""
    out: dict[str, Any] = {}
    for cond, c in TABLE1_CONDITIONS.items():
        rs = sorted(
            (r for r in rows if r["part"] == "table1" and r["condition"] == cond), key=lambda r: r["seed"]
        )
        if not rs:
            continue
        times = [
            r["completion_time"]
            if r.get("success") and r.get("completion_time") is not None
            else r.get("duration")
            for r in rs
        ]
        ok = [bool(r.get("success")) for r in rs]
        good = [float(t) for t, s in zip(times, ok) if s and t is not None]
        out[cond] = {
            "what": c["what"],
            "policy": c["policy"],
            "look_back": c["params"]["look_back"],
            "seeds": [r["seed"] for r in rs],
            "times": times,
            "succeeded": ok,
            "successes": sum(ok),
            "runs": len(rs),
            "collisions": int(sum(int(r.get("collisions") or 0) for r in rs)),
            "mean": _mean(good),
            "stdev": statistics.stdev(good) if len(good) >= 2 else None,
        }
    return out


def digest(rows: Sequence[Mapping[str, Any]]) -> str:
    """sha256 of the rows as canonical JSON: equal digests, equal numbers bit for bit."""
    return hashlib.sha256(json.dumps(rows, sort_keys=True).encode()).hexdigest()


def _file_hashes(suite: Suite) -> dict[str, dict[str, str]]:
    """sha256 of every scenario file of the suite, and of the map files a scenario stands on."""
    files: dict[str, Path] = {sc.name: sc.file for sc in suite.scenarios}
    if suite.table1 is not None:
        files[suite.table1["scenario"].name] = suite.table1["scenario"].file
    for m in suite.moments:
        files[m.scenario.name] = m.scenario.file
    out: dict[str, dict[str, str]] = {}
    for name, f in sorted(files.items()):
        entry = {"file": str(f), "sha256": hashlib.sha256(f.read_bytes()).hexdigest()}
        map_path = sim.load_scenario(f).map_path
        if map_path:
            mp = Path(map_path)
            if mp.is_file():
                entry["map"] = str(mp)
                entry["map_sha256"] = hashlib.sha256(mp.read_bytes()).hexdigest()
                image = _map_image(mp)
                if image is not None and image.is_file():
                    entry["map_image_sha256"] = hashlib.sha256(image.read_bytes()).hexdigest()
        out[name] = entry
    return out


def _map_image(map_yaml: Path) -> Path | None:
    import yaml  # type: ignore[import-untyped]

    try:
        doc = load_yaml(map_yaml.read_text())
    except (OSError, yaml.YAMLError, UnicodeDecodeError, LimitError):
        return None
    image = doc.get("image") if isinstance(doc, Mapping) else None
    return map_yaml.parent / image if isinstance(image, str) else None


def versions() -> dict[str, str]:
    """Versions of what produced the numbers: radhar, the sha256 of its native core (a
    rebuilt core from the same version shows), Python, numpy, the platform."""
    from radhar import _core

    core = Path(_core.__file__ or "")
    return {
        "radhar": radhar.__version__,
        "core_sha256": hashlib.sha256(core.read_bytes()).hexdigest() if core.is_file() else "",
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(),
        "machine": platform.machine(),
        "kernel": radhar.kernel(),
    }


def _journal_header(suite: Suite, jobs: Sequence[Job], seed_offset: int) -> dict[str, Any]:
    from radhar.bench.journal import jobs_sha256

    return {
        "suite": {"name": suite.name, "file": suite.source, "sha256": suite.sha256},
        "seeds": list(suite.seeds),
        "seed_offset": seed_offset,
        "scenario_files": _file_hashes(suite),
        "jobs": len(jobs),
        "jobs_sha256": jobs_sha256(jobs),
    }


def run_suite(
    suite: Suite,
    *,
    engine: str = "local",
    workers: int | None = None,
    ray_address: str | None = None,
    seed_offset: int = 0,
    progress: Progress | None = None,
    episode_timeout: float | None | str = "suite",
    journal: str | os.PathLike[str] | None = None,
    resume: bool = False,
) -> Results:
    """Runs every job of `suite` on `engine` (``"local"``: `workers` processes, default
    one per CPU; ``"ray"``: the Ray cluster at `ray_address`, default ``RAY_ADDRESS``
    or a local one); returns the :class:`Results`. `progress(done, total)` is called
    as episodes finish.

    An episode that fails (its Python driver raises or exits, or moves the joystick
    out of range, or it runs past `episode_timeout` [s] of wall-clock time: the
    suite's ``episode_timeout`` unless given, None for no limit) is a row with
    status ``"error"``, ``error_kind`` and ``error``, and the suite goes on.

    With `journal` (a folder, ``--out``), every finished episode is appended to its
    ``episodes.jsonl`` as it finishes (:mod:`radhar.bench.journal`); with `resume`,
    the episodes already there are kept and only the missing ones run, which gives
    the rows (and the digest) of an uninterrupted run. Raises :class:`SuiteError` when
    the journal is another suite's."""
    from radhar.bench.journal import JOURNAL_NAME, Journal, JournalError, read_journal

    jobs = expand(suite, seed_offset)
    timeout = suite.episode_timeout if episode_timeout == "suite" else episode_timeout
    if timeout is not None and (
        isinstance(timeout, (bool, str)) or not (math.isfinite(timeout) and timeout > 0)
    ):
        raise SuiteError(f"episode timeout: a positive number of seconds, got {timeout!r}")
    outs: list[dict[str, Any]] = []
    writer: Journal | None = None
    if journal is not None:
        path = Path(journal) / JOURNAL_NAME
        header = _journal_header(suite, jobs, seed_offset)
        if resume:
            try:
                old, outs, keep = read_journal(path)
            except JournalError as e:
                raise SuiteError(str(e)) from None
            for k in ("suite", "seeds", "seed_offset", "scenario_files", "jobs_sha256"):
                if old.get(k) != header[k]:
                    raise SuiteError(
                        f"{path}: written by another suite or other scenario files ({k} differs); "
                        "resume with the same suite, or start afresh with --force"
                    )
            outs = [
                o for o in outs if 0 <= o["index"] < len(jobs) and o["row"]["key"] == jobs[o["index"]].key
            ]
            writer = Journal(path, None, keep)
        else:
            Path(journal).mkdir(parents=True, exist_ok=True)
            writer = Journal(path, header)
    resumed = len(outs)
    have = {o["index"] for o in outs}
    todo = [j for j in jobs if j.index not in have]

    def on_out(o: dict[str, Any]) -> None:
        if writer is not None:
            writer.write(o)
        outs.append(o)
        if progress is not None:
            progress(len(outs), len(jobs))

    if progress is not None and outs:
        progress(len(outs), len(jobs))
    t0 = time.perf_counter()
    try:
        if engine == "local":
            n = workers if workers is not None else max(1, min(_cpus(), len(todo) or 1))
            _run_local(todo, n, timeout, on_out)
        elif engine == "ray":
            n = _run_ray(todo, ray_address, timeout, on_out)
        else:
            raise SuiteError(f"unknown engine {engine!r}; choose local or ray")
    finally:
        if writer is not None:
            writer.close()
    wall = time.perf_counter() - t0
    outs.sort(key=lambda o: o["index"])
    rows = [o["row"] for o in outs]
    failures = [
        {k: r.get(k) for k in ("key", "scenario", "driver", "policy", "seed", "error_kind", "error")}
        for r in rows
        if r.get("status") == "error"
    ]
    grid = [r for r in rows if r["part"] == "grid"]
    doc: dict[str, Any] = {
        "format": "radhar-suite-results",
        "format_version": SUITE_FORMAT,
        "suite": {
            "name": suite.name,
            "file": suite.source,
            "sha256": suite.sha256,
            "seed_offset": seed_offset,
            "definition": suite.definition,
        },
        "versions": versions(),
        "scenario_files": _file_hashes(suite),
        "episodes": len(rows),
        "rows": rows,
        "digest": digest(rows),
        "failed": len(failures),
        "failures": failures,
        "summary": {
            "by_driver_policy": summarise(grid, ("driver", "policy")),
            "by_scenario_policy": summarise(grid, ("scenario", "policy")),
            "by_policy": summarise(grid, ("policy",)),
        },
    }
    if suite.table1 is not None:
        doc["table1"] = table1(rows)
    cpu = math.fsum(o["wall_s"] for o in outs)
    ran = len(rows) - resumed
    doc["timing"] = {
        "engine": engine,
        "workers": n,
        "episodes": len(rows),
        "episodes_resumed": resumed,
        "episode_timeout_s": timeout,
        "wall_s": wall,
        "episodes_per_s": ran / wall if wall > 0 else None,
        "episodes_per_s_per_core": ran / wall / n if wall > 0 else None,
        "episode_s_total": cpu,
        "simulated_s": math.fsum(float(r.get("duration") or 0.0) for r in rows),
    }
    trajectories = {o["row"]["key"]: o["trajectory"] for o in outs}
    return Results(doc=doc, trajectories=trajectories, suite=suite)


def _csv_value(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    return str(v)


def write_results(res: Results, out: str | os.PathLike[str], *, report: bool = True) -> dict[str, Path]:
    """Writes ``suite.json``, ``suite.csv``, ``trajectories.npz`` and (with `report`)
    ``report.html`` into `out`; returns their paths by kind."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {
        "json": folder / "suite.json",
        "csv": folder / "suite.csv",
        "trajectories": folder / "trajectories.npz",
    }
    rows = res.doc["rows"]
    columns: list[str] = []
    for r in rows:
        for k in r:
            if k not in columns:
                columns.append(k)
    with open(paths["csv"], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([_csv_value(r.get(c)) for c in columns])
    arrays: dict[str, Any] = {k.replace("/", "__"): v for k, v in res.trajectories.items()}
    np.savez_compressed(paths["trajectories"], **arrays)
    if report:
        from radhar.bench import report as report_mod

        t0 = time.perf_counter()
        paths["report"] = report_mod.write_report(res, folder / "report.html")
        res.doc["timing"]["report_s"] = time.perf_counter() - t0
    paths["json"].write_text(json.dumps(res.doc, indent=1) + "\n")
    return paths


# ---------------------------------------------------------------------------------- printing


def _fmt(v: Any, spec: str = "{:.2f}") -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return spec.format(v)
    return str(v)


#: Columns of the printed per-policy tables: outcomes, then what the assistance did.
_OUTCOME_COLUMNS = ("completion_time", "collisions", "min_clearance", "path_length")
_ASSIST_COLUMNS = tuple(m for m in TABLE_METRICS if m not in _OUTCOME_COLUMNS)


def print_tables(res: Results, console: Any = None) -> None:
    """Prints the result tables with rich: Table I, success per driver × policy, the
    outcomes and the assistance's metrics per policy, the timing."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    # Wide enough for Table I's ten runs when the output is a file or a pipe.
    console = console or Console(width=None if sys.stdout.isatty() else 140)
    doc = res.doc
    t1 = doc.get("table1")
    if t1:
        n = max(len(c["times"]) for c in t1.values())
        t = Table(
            title=escape(
                "Table I: backwards into the elevator, time of each run [s] (× failed: its duration)"
            ),
            caption="; ".join(f"{cond}: {c['what']}" for cond, c in t1.items()),
        )
        t.add_column("type")
        for k in range(n):
            t.add_column(str(k + 1), justify="right")
        for col in ("avg", "std", "collisions", "successes"):
            t.add_column(col, justify="right")
        for cond, c in t1.items():
            cells = [
                f"{tt:.1f}" if ok else f"×{tt:.1f}" if tt is not None else "×"
                for tt, ok in zip(c["times"], c["succeeded"])
            ]
            cells += [""] * (n - len(cells))
            t.add_row(
                cond,
                *cells,
                _fmt(c["mean"], "{:.1f}"),
                _fmt(c["stdev"], "{:.1f}"),
                str(c["collisions"]),
                f"{c['successes']}/{c['runs']}",
            )
        console.print(t)

    summary = doc["summary"]
    dp = summary["by_driver_policy"]
    if dp:
        policies = list(dict.fromkeys(r["policy"] for r in dp))
        drivers = list(dict.fromkeys(r["driver"] for r in dp))
        cell = {(r["driver"], r["policy"]): r for r in dp}
        t = Table(title=escape("Success per driver and policy [% of runs] (runs with a collision)"))
        t.add_column("driver")
        for p in policies:
            t.add_column(p, justify="right")
        for d in drivers:
            t.add_row(
                d,
                *[
                    f"{100 * cell[d, p]['success_rate']:.0f} ({cell[d, p]['collided']})"
                    if (d, p) in cell
                    else "–"
                    for p in policies
                ],
            )
        console.print(t)

    bp = summary["by_policy"]
    for title, columns, lead in (
        (
            "Outcomes per policy (means over every scenario, driver and seed; collisions: total)",
            _OUTCOME_COLUMNS,
            True,
        ),
        ("What the assistance did, per policy (means)", _ASSIST_COLUMNS, False),
    ):
        shown = [m for m in columns if any(r.get(m) is not None for r in bp)]
        if not bp or not shown:
            continue
        t = Table(title=title)
        t.add_column("policy")
        if lead:
            t.add_column("runs", justify="right")
            t.add_column("success", justify="right")
        for m in shown:
            head, unit, _ = TABLE_METRICS[m]
            t.add_column(escape(f"{head} [{unit}]") if unit else head, justify="right")
        for r in bp:
            first = [str(r["runs"]), f"{100 * r['success_rate']:.0f} %"] if lead else []
            t.add_row(r["policy"], *first, *[_fmt(r.get(m), TABLE_METRICS[m][2]) for m in shown])
        console.print(t)
    failures = doc.get("failures", [])
    if failures:
        t = Table(title=escape(f"Episodes that failed ({len(failures)} of {doc['episodes']}; no metrics)"))
        for col in ("scenario", "driver", "policy", "seed", "kind", "error"):
            t.add_column(col, overflow="fold")
        for f in failures:
            t.add_row(
                escape(str(f["scenario"])),
                escape(str(f["driver"])),
                escape(str(f["policy"])),
                str(f["seed"]),
                escape(str(f["error_kind"])),
                escape(str(f["error"])),
            )
        console.print(t)
    tm = doc["timing"]
    console.print(
        f"{tm['episodes']} episodes in {tm['wall_s']:.1f} s on {tm['workers']} "
        f"{'workers' if tm['engine'] == 'local' else 'Ray CPUs'}: "
        f"{_fmt(tm['episodes_per_s_per_core'])} episodes/s per core, "
        f"{tm['simulated_s'] / tm['wall_s']:.0f} simulated s per wall s; "
        f"kernel path {doc.get('versions', {}).get('kernel', '?')}; digest {doc['digest']}"
        + (f"; {tm['episodes_resumed']} episodes kept from the journal" if tm.get("episodes_resumed") else "")
        + (f"; [bold red]{len(failures)} episodes failed[/]" if failures else "")
    )


# ------------------------------------------------------------------------------------- CLI


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Adds the suite's options to ``p`` (``radhar bench [suite] ...``)."""
    p.description = (
        "Run a benchmark suite of navigation assistance (scenarios × drivers × policies × seeds, "
        "and the paper's elevator experiment) and write suite.json, suite.csv and report.html."
    )
    p.add_argument(
        "--suite",
        help=f"built-in suite ({', '.join(suite_names())}) or a suite YAML file (default: default)",
    )
    p.add_argument("--out", type=Path, help="results folder (default bench-results)")
    p.add_argument(
        "--resume",
        type=Path,
        metavar="DIR",
        help="finish the suite whose results folder DIR is (cut by Ctrl-C, SIGTERM, SIGKILL): run only "
        "the episodes its journal, DIR/episodes.jsonl, lacks; the suite and seeds come from the journal",
    )
    p.add_argument(
        "--episode-timeout",
        type=float,
        metavar="S",
        help="per-episode wall-clock limit [s]: an episode still running then (a hung driver) is "
        f"killed and recorded as failed (default: the suite's episode_timeout, else {DEFAULT_EPISODE_TIMEOUT:g})",
    )
    p.add_argument(
        "--engine", choices=("local", "ray"), default="local", help="local processes (default) or Ray"
    )
    p.add_argument("--workers", type=int, help="local worker processes (default: one per CPU)")
    p.add_argument("--ray-address", help="Ray cluster address (default: RAY_ADDRESS, or a local Ray)")
    p.add_argument("--seeds", type=int, help="override the suite's seeds with 0 .. N-1")
    p.add_argument("--seed-offset", type=int, help="add this to every seed (default 0)")
    p.add_argument("--no-report", action="store_true", help="skip report.html")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print suite.json instead of the tables")
    p.add_argument("--force", action="store_true", help="overwrite results already in --out")


def _terminated(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def main(args: argparse.Namespace) -> int:
    """Entry point of ``radhar bench`` (and ``radhar bench suite``)."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    if args.workers is not None and args.workers < 1:
        raise SuiteError("--workers: at least 1")
    if args.seeds is not None and args.seeds < 1:
        raise SuiteError("--seeds: at least 1")
    if args.seed_offset is not None and args.seed_offset < 0:
        raise SuiteError("--seed-offset: 0 or more")
    if args.episode_timeout is not None and not (
        math.isfinite(args.episode_timeout) and args.episode_timeout > 0
    ):
        raise SuiteError(f"--episode-timeout: a positive number of seconds, got {args.episode_timeout:g}")
    t0 = time.perf_counter()
    names = ["suite.json", "suite.csv", "trajectories.npz"] + ([] if args.no_report else ["report.html"])
    if args.resume is not None:
        from radhar.bench.journal import JOURNAL_NAME, JournalError, read_journal

        given = [
            o
            for o, v in (
                ("--suite", args.suite),
                ("--seeds", args.seeds),
                ("--seed-offset", args.seed_offset),
            )
            if v is not None
        ]
        if given:
            raise SuiteError(f"--resume takes the suite from its journal; drop {', '.join(given)}")
        if args.out is not None and args.out.resolve() != args.resume.resolve():
            raise SuiteError("--resume DIR writes into DIR; drop --out (or give the same folder)")
        try:
            header, _, _ = read_journal(args.resume / JOURNAL_NAME)
        except JournalError as e:
            raise SuiteError(str(e)) from None
        out = args.resume
        # The results of the run being finished are rewritten: no --force needed.
        check_folder(out, names, force=True)
        s = load_suite(header["suite"]["file"])
        s.seeds = list(header["seeds"])
        s.definition["seeds"] = s.seeds
        seed_offset = int(header["seed_offset"])
    else:
        out = args.out if args.out is not None else Path("bench-results")
        s = load_suite(args.suite if args.suite is not None else "default")
        # The results folder, before the episodes (not after them).
        check_folder(out, [*names, "episodes.jsonl"], force=args.force)
        if args.seeds is not None:
            s.seeds = list(range(args.seeds))
            s.definition["seeds"] = s.seeds
        seed_offset = args.seed_offset or 0
    stream = sys.stderr if args.json else sys.stdout
    console = Console(stderr=args.json, width=None if stream.isatty() else 140)
    n_jobs = len(expand(s))
    with Progress(
        TextColumn(f"suite {s.name}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("episodes"),
        TimeElapsedColumn(),
        console=console,
        disable=args.quiet,
        transient=False,
    ) as bar:
        task = bar.add_task("episodes", total=n_jobs)

        def progress(done: int, total: int) -> None:
            bar.update(task, completed=done)

        # SIGTERM ends the suite as Ctrl-C does: the workers are killed, the journal
        # keeps every finished episode.
        previous = signal.signal(signal.SIGTERM, _terminated)
        try:
            res = run_suite(
                s,
                engine=args.engine,
                workers=args.workers,
                ray_address=args.ray_address,
                seed_offset=seed_offset,
                progress=progress,
                episode_timeout="suite" if args.episode_timeout is None else args.episode_timeout,
                journal=out,
                resume=args.resume is not None,
            )
        except KeyboardInterrupt:
            bar.stop()
            print(
                f"radhar bench: interrupted; the finished episodes are in {out / 'episodes.jsonl'}: "
                f"'radhar bench --resume {out}' runs the rest",
                file=sys.stderr,
            )
            raise
        finally:
            signal.signal(signal.SIGTERM, previous)
    paths = write_results(res, out, report=not args.no_report)
    res.doc["timing"]["total_s"] = time.perf_counter() - t0
    paths["json"].write_text(json.dumps(res.doc, indent=1) + "\n")
    if args.json:
        print(json.dumps(res.doc))
        return 0
    print_tables(res, console)
    console.print(
        f"results: {', '.join(str(p) for p in paths.values())} ({res.doc['timing']['total_s']:.1f} s in all)"
    )
    return 0
