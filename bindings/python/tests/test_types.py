"""The TypedDicts of :mod:`radhar.types` stay true to the core: each has the keys of the
core's defaults (recursively), their values have the types written there, the tick
record has the fields of ``TICK_FIELDS`` with their required-ness, and mypy flags a
misspelt key or a wrong type in a configuration or a tick."""

from __future__ import annotations

import json
import runpy
import typing
from pathlib import Path
from types import UnionType
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

import pytest
import radhar
from radhar import _core, recognition, sim
from radhar import types as rt

TESTS = Path(__file__).resolve().parent
EXAMPLE = TESTS / "typed_example.py"


def _is_typeddict(t: Any) -> bool:
    return isinstance(t, type) and hasattr(t, "__required_keys__")


def _keys(td: Any) -> set[str]:
    return set(td.__required_keys__) | set(td.__optional_keys__)


#: TypedDicts of which a value holds exactly one key (an enum of the core).
ONE_OF = {rt.UserModelKind}

#: The one exception to `exact`: keys that the core leaves out of its defaults when
#: unset (``skip_serializing_if``), each annotated ``NotRequired`` in radhar.types.
#: A default may lack these and only these; a value that has one is checked as usual.
ABSENT_WHEN_UNSET = {rt.UserModel: {"spasm"}}


def problems(hint: Any, value: Any, at: str, exact: bool) -> list[str]:
    """Where `value` does not have the type `hint`; with `exact`, a TypedDict's value
    must also have every one of its keys (as the core's defaults do)."""
    if _is_typeddict(hint):
        if not isinstance(value, dict):
            return [f"{at}: {value!r} is not a dict"]
        keys = _keys(hint)
        out = [f"{at}.{k}: not in {hint.__name__}" for k in sorted(set(value) - keys)]
        if hint in ONE_OF and len(value) != 1:
            out.append(f"{at}: {sorted(value)} is not one of {sorted(keys)}")
        missing = (keys if exact and hint not in ONE_OF else set(hint.__required_keys__)) - set(value)
        if exact:
            missing -= ABSENT_WHEN_UNSET.get(hint, set())
        out += [f"{at}.{k}: missing" for k in sorted(missing)]
        hints = get_type_hints(hint)
        for k in sorted(set(value) & keys):
            out += problems(hints[k], value[k], f"{at}.{k}", exact)
        return out
    origin, args = get_origin(hint), get_args(hint)
    if origin in (Union, UnionType):
        for arm in args:
            if not problems(arm, value, at, exact):
                return []
        return [f"{at}: {value!r} is none of {hint}"]
    if origin is Literal:
        return [] if value in args else [f"{at}: {value!r} not in {args}"]
    if origin is list:
        if not isinstance(value, list):
            return [f"{at}: {value!r} is not a list"]
        return [p for k, v in enumerate(value) for p in problems(args[0], v, f"{at}[{k}]", exact)]
    if origin is dict:
        if not isinstance(value, dict):
            return [f"{at}: {value!r} is not a dict"]
        return [p for k, v in value.items() for p in problems(args[1], v, f"{at}.{k}", exact)]
    if hint is type(None):
        return [] if value is None else [f"{at}: {value!r} is not None"]
    if hint is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        return [] if ok else [f"{at}: {value!r} is not a float"]
    if hint is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
        return [] if ok else [f"{at}: {value!r} is not an int"]
    if hint in (bool, str):
        return [] if isinstance(value, hint) else [f"{at}: {value!r} is not a {hint.__name__}"]
    raise AssertionError(f"{at}: the test knows no type {hint}")


def test_the_checker_finds_a_wrong_key_and_a_wrong_type() -> None:
    # The check this file rests on can fail.
    assert problems(rt.ChairParams, {"v_max": 1.0, "v_maxx": 1.0}, "chair", exact=False) == [
        "chair.v_maxx: not in ChairParams"
    ]
    assert problems(rt.ChairParams, {"v_max": "fast"}, "chair", exact=False) == [
        "chair.v_max: 'fast' is not a float"
    ]
    assert problems(rt.ChairParams, {"v_max": 1.0}, "chair", exact=True)  # the others missing
    assert problems(rt.ScannerParams, {"fails_at": 2.0}, "s", exact=False) == []
    assert problems(rt.ScannerParams, {"fails_at": "never"}, "s", exact=False)
    assert problems(rt.UserModelKind, {}, "kind", exact=True)
    # The exception is for the key named, nothing else: a user model without its
    # outlier is still incomplete, a spasm without its duration too.
    model = {"kind": {"parametric": {}}, "outlier": 0.02}
    assert problems(rt.UserModel, model, "m", exact=True) == ["m.kind.parametric.delay: missing"] + [
        f"m.kind.parametric.{k}: missing" for k in ["omega_max", "sigma", "v_max", "v_reverse_max"]
    ]
    assert problems(rt.UserModel, {"kind": model["kind"]}, "m", exact=False) == []
    assert "m.outlier: missing" in problems(rt.UserModel, {"kind": model["kind"]}, "m", exact=True)
    assert problems(rt.UserModel, {**model, "spasm": {"onset_rate": 0.2}}, "m", exact=False) == [
        "m.spasm.duration: missing"
    ]


def test_the_keys_absent_when_unset_are_not_required() -> None:
    for td, keys in ABSENT_WHEN_UNSET.items():
        for k in keys:
            hint = td.__annotations__[k]  # the text (a ForwardRef in a TypedDict)
            assert getattr(hint, "__forward_arg__", hint).startswith("NotRequired["), (td.__name__, k)
            assert k in td.__optional_keys__


def test_episode_config_has_the_keys_and_types_of_the_default() -> None:
    default = json.loads(_core.default_config())
    assert _keys(rt.EpisodeConfig) == set(default)
    assert problems(rt.EpisodeConfig, default, "config", exact=True) == []
    # Every key optional: a configuration is a set of overrides.
    assert rt.EpisodeConfig.__required_keys__ == frozenset()
    assert sim.default_config() == default


@pytest.mark.parametrize("group", radhar.sim.DRIVER_GROUPS)
def test_every_driver_group_is_a_driver_params(group: str) -> None:
    assert problems(rt.DriverParams, sim.driver_params(group), group, exact=True) == []


def test_assistance_config_has_the_keys_and_types_of_the_default() -> None:
    default = json.loads(radhar.Assistance(sim.default_table()).config())
    assert _keys(rt.AssistConfig) == set(default)
    assert problems(rt.AssistConfig, default, "assist", exact=True) == []


def test_component_parameters_and_models_have_the_keys_of_the_core() -> None:
    for td, params in [
        (rt.JoystickParams, radhar.Joystick().params()),
        (rt.JoystickMapParams, radhar.JoystickMap().params()),
        (rt.SafetyLimiterParams, radhar.SafetyLimiter().params()),
        (rt.HapticGuidanceParams, radhar.HapticGuidance().params()),
        (rt.TransitionPrior, _core.default_transition_prior()),
    ]:
        assert problems(td, json.loads(params), td.__name__, exact=True) == []
    # A user model is one of two kinds: the default is parametric; a table model (as
    # radhar.learn writes one) is read by the core and written back with the same keys.
    assert recognition.default_user_model() == json.loads(_core.default_user_model())
    parametric = recognition.default_user_model()
    assert problems(rt.UserModel, parametric, "model", exact=False) == []
    assert set(parametric["kind"]) == {"parametric"}
    assert problems(rt.ParametricUserModel, parametric["kind"]["parametric"], "p", exact=True) == []
    paths = radhar.PathSet.grid(3, 4, 1.0, 1.0, 4.0)
    n = len(paths)
    table = {"bins": [0.5, 1e9], "mean": [[0.0, 0.0]] * (2 * n), "std": [[0.2, 0.2]] * (2 * n), "delay": 0.1}
    model = {"kind": {"table": table}, "outlier": 0.02}
    assert problems(rt.UserModel, model, "model", exact=False) == []
    back = json.loads(radhar.PlanFilter(paths, model).user_model())
    assert problems(rt.TableUserModel, back["kind"]["table"], "table", exact=True) == []
    assert _keys(rt.UserModelKind) == {"parametric", "table"}
    # Unset, the spasm state is left out of the model the core writes; set, it is
    # written back with the keys of Spasm.
    assert "spasm" not in parametric and "spasm" not in back
    spasm = {**parametric, "spasm": {"onset_rate": 0.2, "duration": 0.4}}
    back = json.loads(radhar.PlanFilter(paths, spasm).user_model())
    assert back == spasm
    assert problems(rt.UserModel, back, "model", exact=True) == []
    assert _keys(rt.Spasm) == set(rt.Spasm.__required_keys__) == {"onset_rate", "duration"}


def test_tick_has_the_fields_of_tick_fields() -> None:
    names = [f[0] for f in _core.TICK_FIELDS]
    required = {f[0] for f in _core.TICK_FIELDS if f[4]}
    assert _keys(rt.Tick) == set(names)
    assert set(rt.Tick.__required_keys__) == required
    assert set(rt.Tick.__optional_keys__) == set(names) - required
    # Each kind's Python type (a new kind, or a field that changes kind, fails here).
    python_type = {
        "number": float,
        "vector": list[float],
        "integer": int,
        "plan_index": int,
        "flag": bool,
        "people": list[list[float]],
        "plans": list[float],
        "posterior": list[float],
        "scans": list[rt.Scan],
    }
    hints = get_type_hints(rt.Tick)
    for name, kind, *_ in _core.TICK_FIELDS:
        hint = hints[name]
        if kind == "text":
            assert get_origin(hint) is Literal or hint is str, name
        else:
            want = python_type[kind]
            assert hint == want, (name, hint, want)
    assert _keys(rt.StepRecord) == set(names) | {"events"}
    assert set(rt.StepRecord.__required_keys__) == required | {"events"}


def test_episode_records_and_metrics_have_their_types() -> None:
    ep = sim.make_episode("corridor", table=sim.default_table(), config={"policy": "haptic+safety_limiter"})
    seen: set[str] = set()
    for k in range(60):
        rec = ep.step(plans=k % 2 == 0)
        assert problems(rt.StepRecord, rec, f"tick {k}", exact=False) == []
        seen |= set(rec)
    # The run above met every field but the posterior (added by a plan filter's follower).
    assert seen == _keys(rt.StepRecord) - {"posterior"}
    rec["posterior"] = [1.0]
    assert problems(rt.StepRecord, rec, "posterior", exact=False) == []
    metrics = ep.metrics()
    assert problems(rt.Metrics, metrics, "metrics", exact=True) == []
    ep.run()
    assert problems(rt.Metrics, ep.metrics(), "metrics", exact=True) == []


def test_the_typed_example_runs() -> None:
    status = runpy.run_path(str(EXAMPLE))["main"]()
    assert status in typing.get_args(rt.Status)


# Each snippet misuses a type once, on the line marked `# error`.
BAD = {
    "misspelt_key": """
from radhar.types import EpisodeConfig
config: EpisodeConfig = {"chair": {"v_maxx": 1.0}}  # error
""",
    "wrong_type": """
from radhar.types import EpisodeConfig
config: EpisodeConfig = {"chair": {"v_max": "fast"}}  # error
""",
    "misspelt_section": """
from radhar.types import EpisodeConfig
config: EpisodeConfig = {"polcy": "haptic"}  # error
""",
    "wrong_scanner": """
from radhar.types import EpisodeConfig
config: EpisodeConfig = {"scanners": [{"name": "front", "beams": 1.5}]}  # error
""",
    "wrong_limiter": """
import radhar
from radhar.types import SafetyLimiterParams
params: SafetyLimiterParams = {"decel": None}  # error
radhar.SafetyLimiter(params)
""",
    "misspelt_tick_field": """
import radhar
from radhar import sim
ep = sim.make_episode("corridor")
speed = ep.step()["velocty"]  # error
""",
    "wrong_tick_type": """
from radhar import sim
ep = sim.make_episode("corridor")
status: int = ep.step()["status"]  # error
""",
    "misspelt_metric": """
from radhar import sim
ep = sim.make_episode("corridor")
ok = ep.metrics()["sucess"]  # error
""",
}


def test_mypy_flags_a_misspelt_key_or_a_wrong_type(tmp_path: Path) -> None:
    api = pytest.importorskip("mypy.api")
    files = []
    for name, text in BAD.items():
        (tmp_path / f"{name}.py").write_text(text.lstrip())
        files.append(str(tmp_path / f"{name}.py"))
    # The package's own mypy cache (`make lint` fills it): a few seconds, not a minute.
    cache = TESTS.parent / ".mypy_cache"
    out, err, _ = api.run(["--cache-dir", str(cache), "--no-error-summary", str(EXAMPLE), *files])
    assert not err, err
    # Errors by file name (mypy may name a file by its module's path).
    errors: dict[str, list[int]] = {}
    for ln in out.splitlines():
        if ": error:" in ln:
            errors.setdefault(Path(ln.split(":")[0]).name, []).append(int(ln.split(":")[1]))
    assert "typed_example.py" not in errors, out
    for name, text in BAD.items():
        marked = next(k for k, ln in enumerate(text.lstrip().splitlines(), 1) if "# error" in ln)
        assert errors.get(f"{name}.py") == [marked], (name, out)
