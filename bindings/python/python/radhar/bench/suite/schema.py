"""The suite file: its format, the parsed :class:`Suite` and its parts, and the checks
that name the file and the field of every fault (:func:`load_suite`, :func:`parse_suite`).
"""

from __future__ import annotations

import hashlib
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from radhar import sim
from radhar.bench.suite.drivers import _load_class
from radhar.io.limits import LimitError, load_yaml

#: Most seeds a suite lists or counts, and most Table I runs [1]: far above any
#: benchmark's, and small enough that expanding the suite costs nothing.
MAX_SEEDS = 10_000

#: Seeds are integers in [0, 2⁶³) (the core's random streams take 64-bit seeds).
SEED_LIMIT = 2**63

#: Folder of the built-in suite files.
SUITE_DIR = Path(__file__).resolve().parents[2] / "suites"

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
    #: The chair preset the command line put the suite on (``--chair``), or None.
    chair: str | None = None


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
    mapping with fixed keys); names the first unknown one. The chair may also name
    its preset (``chair: {preset: whill_model_cr, v_max: 0.8}``), whose name the
    episode checks."""
    for key, value in over.items():
        if key not in base:
            raise SuiteError(
                f"{_where(source, f'{where}.{key}')}: unknown configuration key; "
                f"known: {', '.join(sorted(base))}"
            )
        sub = base[key]
        if key == "chair" and isinstance(sub, Mapping) and "tick_hz" in base:
            sub = {"preset": None, **sub}  # the episode configuration's chair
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


def on_chair(suite: Suite, name: str) -> None:
    """Puts `suite` on the chair preset `name` (``radhar bench suite --chair``): every
    chair setting of its configuration, of its policies' and of its report's moments,
    and its scenarios' own ``chair``, give way to the preset as it is (the suite's
    overrides of another chair's fields are not carried over to this one).
    :class:`SuiteError` at ``--chair`` for another name."""
    if name not in sim.CHAIR_PRESETS:
        raise SuiteError(f"--chair: {name!r} is not a chair preset (one of {', '.join(sim.CHAIR_PRESETS)})")

    def put(p: PolicySpec) -> PolicySpec:
        return replace(p, config={**p.config, "chair": name}) if "chair" in p.config else p

    suite.config["chair"] = name
    suite.policies = [put(p) for p in suite.policies]
    suite.moments = [replace(m, policy=put(m.policy)) for m in suite.moments]
    suite.chair = name
    suite.definition = _definition(suite)


def suite_chair(suite: Suite) -> dict[str, Any]:
    """The chair the suite's episodes run on, for its results: ``preset`` (its name;
    ``"default"`` where nothing names one), ``fields`` (the suite's overrides of the
    preset's fields) and ``by`` (``"--chair"``, ``"suite"`` for its ``config``, or
    ``"scenarios"`` for each scenario's own ``chair``; then ``preset`` lists them)."""
    chair = suite.config.get("chair")
    fields = {k: v for k, v in chair.items() if k != "preset"} if isinstance(chair, Mapping) else {}
    name = sim.chair_of(suite.config)
    if name is not None or fields:
        by = "--chair" if suite.chair is not None else "suite"
        return {"preset": name or "default", "fields": fields, "by": by}
    files = [sc.file for sc in suite.scenarios]
    if suite.table1 is not None:
        files.append(suite.table1["scenario"].file)
    names = sorted({sim.load_scenario(f).chair or "default" for f in files})
    return {"preset": ", ".join(names), "fields": {}, "by": "scenarios"}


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
        "chair": s.chair,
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
