"""Every parameter checked (issue 18): the issue's reproductions, and every numeric
leaf of the default configuration and of every driver group set to NaN, +-inf, -1, 0
and 1e12, refused as a ConfigError (a ValueError) whose `path` names the leaf, or
accepted; never a panic ("internal error ... please report it")."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import pytest
import radhar
from radhar import sim

VALUES = [math.nan, math.inf, -math.inf, -1.0, 0.0, 1e12]


@pytest.fixture(scope="module")
def table() -> radhar.CollisionTable:
    return sim.default_table()


@pytest.mark.parametrize(
    ("config", "driver", "path", "message"),
    [
        ({"chair": {"v_max": -1}}, "expert", "chair.v_max", "chair.v_max: -1 must be in (0, 10] m/s"),
        ({"nav_resolution": 0}, "expert", "nav_resolution", "nav_resolution: 0 must be in [0.01, 1] m"),
        (
            {"chair": {"motor_tau": -1}},
            "expert",
            "chair.motor_tau",
            "chair.motor_tau: -1 must be in [0, 10] s",
        ),
        ({"chair": {"decel": 0}}, "expert", "chair.decel", "chair.decel: 0 must be in (0, 100] m/s²"),
        (
            {"odometry": {"sigma_v": -1}},
            "expert",
            "odometry.sigma_v",
            "odometry.sigma_v: -1 must be in [0, 1]",
        ),
        (
            None,
            {"reaction_time": -5},
            "driver.reaction_time",
            "driver.reaction_time: -5 must be in [0, 10] s",
        ),
        (None, {"hand_omega": -3}, "driver.hand_omega", "driver.hand_omega: -3 must be in (0, 100] rad/s"),
        (None, {"sight": -1}, "driver.sight", "driver.sight: -1 must be in (0, 1000] m"),
        (None, {"fov": -2}, "driver.fov", "driver.fov: -2 must be in (0, 6.283185307179586] rad"),
        ({"chair": {"v_max": math.nan}}, "expert", "chair.v_max", "chair.v_max: NaN must be in (0, 10] m/s"),
    ],
)
def test_issue_reproductions_are_refused_by_path(
    config: dict[str, Any] | None,
    driver: Any,
    path: str,
    message: str,
    table: radhar.CollisionTable,
    capfd: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(radhar.ConfigError) as info:
        sim.make_episode("doorway", config=config, driver=driver, table=table)
    e = info.value
    assert isinstance(e, ValueError)
    assert e.path == path
    assert str(e) == f"episode configuration: {message}"
    assert e.allowed is not None and e.allowed in str(e)
    # No Rust panic went to stderr on the way.
    assert "panicked" not in capfd.readouterr().err


def test_misspelt_and_mistyped_fields_carry_their_path(table: radhar.CollisionTable) -> None:
    with pytest.raises(radhar.ConfigError) as info:
        sim.make_episode("doorway", config={"chair": {"vmax": 1.0}}, table=table)
    assert info.value.path == "chair.vmax" and "unknown field" in str(info.value)
    assert info.value.value is None
    with pytest.raises(radhar.ConfigError) as info:
        sim.make_episode("doorway", config={"scanners": [{"beams": -3}]}, table=table)
    assert info.value.path == "scanners[0].beams"


def test_a_dict_and_json_text_give_the_same_episode(table: radhar.CollisionTable) -> None:
    import json

    cfg = sim.merge_config(sim.default_config(), {"seed": 3, "driver": sim.driver_params("tremor")})
    s = sim.load_scenario("doorway")
    a = radhar.Episode(s, table, config=cfg)
    b = radhar.Episode(s, table, config=json.dumps(cfg))
    assert a.config() == b.config()
    for _ in range(50):
        assert a.step() == b.step()


def _leaves(value: Any, path: str = "") -> Iterator[str]:
    """The path of every number (and unset optional number) in `value`."""
    if isinstance(value, (bool, str)):
        return
    if value is None or isinstance(value, (int, float)):
        yield path
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from _leaves(v, f"{path}.{k}" if path else k)
    elif isinstance(value, list):
        for k, v in enumerate(value):
            yield from _leaves(v, f"{path}[{k}]")


def _set(config: dict[str, Any], path: str, x: float) -> dict[str, Any]:
    import copy
    import re

    out = copy.deepcopy(config)
    parts = [p for p in re.split(r"\.|(\[\d+\])", path) if p]
    at: Any = out
    for p in parts[:-1]:
        at = at[int(p[1:-1])] if p.startswith("[") else at[p]
    last = parts[-1]
    if last.startswith("["):
        at[int(last[1:-1])] = x
    else:
        at[last] = x
    return out


def _cases() -> Iterator[tuple[str, str]]:
    base = sim.default_config()
    for leaf in _leaves(base):
        yield ("expert", leaf)
    for group in sim.DRIVER_GROUPS:
        for leaf in _leaves(sim.driver_params(group), "driver"):
            yield (group, leaf)


def test_every_numeric_leaf_is_refused_by_path_or_accepted(
    table: radhar.CollisionTable, capfd: pytest.CaptureFixture[str]
) -> None:
    refused = accepted = 0
    wrong = []
    for group, leaf in _cases():
        base = sim.merge_config(
            sim.default_config(),
            {"driver": sim.driver_params(group), "policy": "plan_assist+haptic+visual+safety_limiter"},
        )
        for x in VALUES:
            cfg = _set(base, leaf, x)
            try:
                ep = radhar.Episode(sim.load_scenario("doorway"), table, config=cfg)
            except radhar.ConfigError as e:
                name = leaf.rsplit(".", 1)[-1]
                if e.path == leaf or (e.allowed is not None and name in e.allowed):
                    refused += 1
                else:
                    wrong.append(f"{leaf} = {x}: {e} (path {e.path})")
                continue
            for _ in range(5):
                ep.step()
            accepted += 1
    assert not wrong, "\n".join(wrong)
    assert refused > 1000 and accepted > 100, (refused, accepted)
    assert "panicked" not in capfd.readouterr().err


@pytest.mark.parametrize(
    ("spasm", "path"),
    [
        ({"onset_rate": 0.2, "duration": 0.0}, "assist.user_model.spasm.duration"),
        ({"onset_rate": 0.2, "duration": math.nan}, "assist.user_model.spasm.duration"),
        ({"onset_rate": -1.0, "duration": 0.4}, "assist.user_model.spasm.onset_rate"),
    ],
)
def test_a_user_models_spasm_is_named_beside_its_outlier(
    spasm: dict[str, float], path: str, table: radhar.CollisionTable
) -> None:
    # The user model's own fields (outlier, spasm) sit beside its kind, not under it.
    cfg = sim.merge_config(sim.default_config(), {"assist": {"user_model": {"spasm": spasm}}})
    with pytest.raises(radhar.ConfigError) as info:
        radhar.Episode(sim.load_scenario("doorway"), table, config=cfg)
    assert info.value.path == path, str(info.value)
    ok = sim.merge_config(
        sim.default_config(), {"assist": {"user_model": {"spasm": {"onset_rate": 0.2, "duration": 0.4}}}}
    )
    radhar.Episode(sim.load_scenario("doorway"), table, config=ok).step()
