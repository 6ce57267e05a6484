"""Shared control from Python: joystick, map, safety limiter, haptic guidance, Fig. 10."""

from __future__ import annotations

import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest
import radhar
from radhar import plots, sim


@pytest.fixture(scope="module")
def table() -> radhar.CollisionTable:
    return sim.default_table()


def corridor_free(table: radhar.CollisionTable) -> tuple[np.ndarray, np.ndarray]:
    """The corridor scenario's scan-built grid and free times after 1 s."""
    ep = sim.make_episode("corridor", table=table)
    for _ in range(100):
        rec = ep.step(plans=True)
    return np.asarray(ep.local_cells()), np.asarray(rec["plans"], dtype=np.float32)


def test_joystick_follows_the_hand_and_the_gate_holds() -> None:
    j = radhar.Joystick()
    hold = j.holding_force((0.5, -0.2))
    for _ in range(2000):
        j.step(1e-3, hold, (0.0, 0.0))
    assert j.deflection == pytest.approx((0.5, -0.2), abs=1e-6)
    for _ in range(200):
        j.step(1e-3, (50.0, 0.0), (0.0, 0.0))
    assert np.hypot(*j.deflection) == pytest.approx(1.0)
    with pytest.raises(radhar.ControlError, match="hand force"):
        j.step(1e-3, (float("nan"), 0.0), (0.0, 0.0))
    assert json.loads(j.params())["travel"] == pytest.approx(0.02)
    with pytest.raises(radhar.ControlError, match="max_step"):
        radhar.Joystick('{"max_step": 0.5}')


def test_map_and_limiter_parameters_are_checked_by_field() -> None:
    m = radhar.JoystickMap('{"dead_zone": 0.1}')
    assert m.command((0.05, 0.05)) == (0.0, 0.0)
    assert m.command((-1.0, 0.0)) == pytest.approx((-0.6, 0.0))
    with pytest.raises(radhar.ControlError, match="field decl"):
        radhar.SafetyLimiter('{"decl": 1}')
    with pytest.raises(radhar.ControlError, match="decel"):
        radhar.SafetyLimiter('{"decel": -1}')


def test_limiter_slows_in_the_corridor_and_keeps_its_promise(table: radhar.CollisionTable) -> None:
    _, free = corridor_free(table)
    lim = radhar.SafetyLimiter()
    paths = table.paths
    # Every command asked: what is let through fits its free length.
    rng = np.random.default_rng(1)
    reasons = set()
    for v, w in rng.uniform(-1, 1, size=(300, 2)):
        out = lim.limit((float(v), float(w)), paths, free)
        reasons.add(out["reason"])
        cv = out["command"][0]
        if cv != 0.0:
            assert lim.stopping_distance(cv) <= out["free"] + 1e-9
        if out["reason"] == "blocked":
            assert out["command"] == (0.0, 0.0)
    assert "free" in reasons and "slowed" in reasons
    with pytest.raises(radhar.ControlError):
        lim.limit((0.5, 0.0), paths, free[:10])
    bad = free.copy()
    bad[7] = np.nan
    with pytest.raises(radhar.ControlError, match="path 7"):
        lim.limit((0.5, 0.0), paths, bad)
    with pytest.raises(radhar.ControlError, match="path 7"):
        radhar.HapticGuidance().field(paths, bad, np.zeros((1, 2)))


def test_guidance_field_is_bounded_and_resists_toward_the_walls(table: radhar.CollisionTable) -> None:
    _, free = corridor_free(table)
    g = radhar.HapticGuidance('{"max_force": 1.5}')
    d = np.array([[0.8, 0.0], [0.0, 0.9], [0.0, -0.9], [0.3, 0.3]])
    force, freedom = g.field(table.paths, free, d)
    assert force.shape == (4, 2) and freedom.shape == (4,)
    assert np.all(np.hypot(force[:, 0], force[:, 1]) <= 1.5 + 1e-12)
    assert np.all((0.0 <= freedom) & (freedom <= 1.0))
    # Open paths: the corridor runs straight ahead.
    assert freedom[0] > 0.5
    with pytest.raises(radhar.ControlError, match=r"\(M, 2\)"):
        g.field(table.paths, free, np.zeros((3, 3)))
    with pytest.raises(radhar.ControlError, match="finite"):
        g.field(table.paths, free, np.array([[np.nan, 0.0]]))


def test_force_field_figure_draws(table: radhar.CollisionTable, tmp_path: Path) -> None:
    cells, free = corridor_free(table)
    fig = plots.force_field_figure(table, cells, free, resolution=21)
    out = tmp_path / "fig10.png"
    fig.savefig(out)
    assert out.stat().st_size > 10_000
    with pytest.raises(ValueError, match="one value per path"):
        plots.force_field_figure(table, cells, free[:5])


def test_cli_bench_tick_json(capsys: pytest.CaptureFixture[str]) -> None:
    import os

    from radhar import cli

    before = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    assert cli.main(["bench", "tick", "--ticks", "200", "--scenario", "elevator", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["paths"] == 1000 and doc["scanners"] == 3
    t = doc["tick_us"]
    assert 0 < t["median"] <= t["p99"] <= t["max"]
    assert [r["name"] for r in doc["scenarios"]] == ["elevator"] and doc["scenarios"][0]["ticks"] == 200
    # Every path this CPU runs, the top-level figures being the active path's.
    assert [r["kernel"] for r in doc["per_kernel"]] == radhar.kernels()
    assert doc["kernel"] == radhar.kernel()
    top = next(r for r in doc["per_kernel"] if r["kernel"] == doc["kernel"])
    assert top["tick_us"] == doc["tick_us"] and doc["machine"]["cpu"]
    if before is not None:
        assert os.sched_getaffinity(0) == before, "the caller's CPUs are given back"
    assert cli.main(["bench", "tick", "--ticks", "5"]) == 2
    # One path forced: its rows only, and the active path is left as it was.
    active = radhar.kernel()
    assert (
        cli.main(
            ["bench", "tick", "--ticks", "100", "--scenario", "elevator", "--kernel", "portable", "--json"]
        )
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert [r["kernel"] for r in doc["per_kernel"]] == ["portable"] and doc["kernel"] == "portable"
    assert radhar.kernel() == active
    assert cli.main(["bench", "tick", "--ticks", "100", "--kernel", "sse9"]) == 2
    assert "sse9" in capsys.readouterr().err


WALL_AHEAD = (
    "radhar_scenario: 1\nname: wall_ahead\nworld:\n  bounds: [-2, -3, 6, 3]\n"
    "  walls: [{points: [[3, -3], [3, 3]], thickness: 0.1}]\n"
    "start: [0, 0, 0]\ngoals: [{pose: [5, 0, 0]}]\ntime_limit: 8\n"
)


class FullAhead:
    """A Python driver who pushes the stick fully forward, whatever is ahead."""

    def act(self, record: dict) -> tuple[float, float]:
        return (1.0, 0.0)


def test_the_safety_limiter_policy_stops_a_driver_who_would_hit_the_wall(
    table: radhar.CollisionTable,
) -> None:
    scen = radhar.Scenario.parse(WALL_AHEAD)
    plain = sim.run_episode(scen, driver=FullAhead(), table=table)
    assert plain["status"] == "collided" and plain["metrics"]["collisions"] == 1
    records: list[dict] = []
    held = sim.run_episode(
        scen,
        driver=FullAhead(),
        table=table,
        config={"policy": "safety_limiter"},
        on_tick=records.append,
    )
    assert held["status"] == "timed_out" and held["metrics"]["collisions"] == 0
    # It drove, then slowed to a stop before the wall (x = 2.95 is its face).
    assert max(r["velocity"][0] for r in records) > 0.5
    assert records[-1]["velocity"][0] == pytest.approx(0.0, abs=1e-3)
    assert held["metrics"]["min_clearance"] > 0.02
    stops = [e for e in held["events"] if e["kind"] == "assistance_stop"]
    assert stops and stops[0]["detail"] == "blocked"
    # The joystick asked for full speed all along (from its first reading on); the
    # executed command fell to 0.
    assert all(r["user_command"][0] == pytest.approx(1.0) for r in records[1:])
    assert records[-1]["command"] == pytest.approx([0.0, 0.0])


def test_the_safety_limiter_brakes_on_stale_perception(table: radhar.CollisionTable) -> None:
    scanners = [dict(s, fails_at=1.0) for s in sim.default_config()["scanners"]]
    records: list[dict] = []
    res = sim.run_episode(
        radhar.Scenario.parse(WALL_AHEAD.replace("[3, -3], [3, 3]", "[5.5, -3], [5.5, 3]")),
        driver=FullAhead(),
        table=table,
        config={"policy": "safety_limiter", "scanners": scanners},
        on_tick=records.append,
    )
    stops = [e for e in res["events"] if e["kind"] == "assistance_stop"]
    assert stops and stops[0]["detail"] == "stale perception"
    stale = [r for r in records if r["perception_stale"]]
    assert stale and all(r["command"] == [0.0, 0.0] for r in stale)
    assert records[-1]["velocity"][0] == pytest.approx(0.0, abs=1e-3)
    with pytest.raises(radhar.ConfigError, match="limiter.decel"):
        sim.make_episode("doorway", table=table, config={"policy": "safety_limiter", "limiter": {"decel": 0}})
    with pytest.raises(radhar.ConfigError, match="policy"):
        sim.make_episode("doorway", table=table, config={"policy": "haptic_sorcery"})


def test_plan_assist_blends_toward_the_recognised_plan(table: radhar.CollisionTable) -> None:
    paths = table.paths.array

    def run(policy: str, **assist: float) -> list[dict]:
        records: list[dict] = []
        sim.run_episode(
            "doorway",
            driver="tremor",
            seed=1,
            table=table,
            config={"policy": policy, "assist": assist, "stop_on_collision": False},
            on_tick=records.append,
        )
        return records

    limiter = run("safety_limiter")
    advice = run("plan_assist", autonomy=0.0)
    # Advice only: the safety limiter alone, bit for bit.
    assert [r["command"] for r in advice] == [r["command"] for r in limiter]
    chair = run("plan_assist", autonomy=1.0)
    assert [r["command"] for r in chair] != [r["command"] for r in limiter]
    # The executed turn follows the plan the tremulous driver means more closely
    # than the driver's own signal does.
    ip = np.array([r["intended_plan"] for r in chair])
    ok = ip >= 0
    meant = paths[ip[ok], 1]
    executed = np.array([r["command"][1] for r in chair])[ok]
    asked = np.array([r["user_command"][1] for r in chair])[ok]
    assert np.abs(executed - meant).mean() < np.abs(asked - meant).mean()
    with pytest.raises(radhar.ConfigError, match="autonomy"):
        sim.make_episode(
            "doorway", table=table, config={"policy": "plan_assist", "assist": {"autonomy": 2.0}}
        )
    with pytest.raises(radhar.ConfigError, match="assist"):
        sim.make_episode(
            "doorway",
            table=table,
            config={"policy": "plan_assist", "assist": {"user_model": {"kind": "parametric", "outlier": 2}}},
        )


def test_visual_guidance_in_the_corridor(table: radhar.CollisionTable) -> None:
    _, free = corridor_free(table)
    reach = radhar.visual_guidance(table.paths, free, 36)
    assert reach.shape == (36,) and np.all(reach >= 0)
    # Ahead (bearings 0-10 deg, sector 18) the corridor is open; to the left (about
    # 90 deg, sector 27) its wall is 1.5 m away, and the chair is 0.66 m wide.
    assert reach[18] > 2.0
    assert 0.0 < reach[27] < 1.5 - 0.3
    with pytest.raises(radhar.ControlError, match="sectors"):
        radhar.visual_guidance(table.paths, free, 0)
    with pytest.raises(radhar.ControlError, match="sectors"):
        radhar.visual_guidance(table.paths, free, 10**12)


def test_haptic_and_visual_policies_from_python(table: radhar.CollisionTable) -> None:
    records: list[dict] = []
    result = sim.run_episode(
        "elevator",
        driver={"look_back": False},
        seed=2,
        table=table,
        config={"policy": "haptic+safety_limiter"},
        on_tick=records.append,
    )
    forces = np.array([r["force"] for r in records])
    assert np.hypot(forces[:, 0], forces[:, 1]).max() > 0.2
    # The motor moves the stick off where the hand aims; the hand's force is logged.
    off = np.array([np.subtract(r["joystick"], r["aim"]) for r in records])
    assert np.abs(off).max() > 0.02
    assert all(r["hand_force"] >= 0 for r in records)
    m = result["metrics"]
    assert m["guidance_force"] > 0 and m["interventions"] >= 1 and m["effort"] > 0
    assert m["recognition_top1"] is None
    ep = sim.make_episode("elevator", driver="no_look_back", table=table, config={"policy": "visual"})
    ep.run()
    tr = ep.trajectory()
    assert tr.shape[1] == 4 and tr[0, 0] == 0.0 and tr[-1, 0] == pytest.approx(ep.time)
    assert np.allclose(np.diff(tr[:-1, 0]), 0.1)
    with pytest.raises(radhar.ConfigError, match="policy"):
        sim.make_episode("elevator", table=table, config={"policy": "haptic+autopilot"})
    with pytest.raises(radhar.ConfigError, match="driver.compliance"):
        sim.make_episode("elevator", driver={"compliance": 2.0}, table=table, config={"policy": "haptic"})


def test_a_nan_joystick_brakes_under_a_policy_and_is_refused_without(table: radhar.CollisionTable) -> None:
    ep = sim.make_episode("doorway", table=table, config={"policy": "safety_limiter"})
    for _ in range(100):
        ep.step(joystick=(1.0, 0.0))
    assert ep.step()["velocity"][0] > 0.3
    events = []
    for _ in range(300):
        rec = ep.step(joystick=(float("nan"), 0.0))
        events += [e for e in rec["events"] if e["kind"] == "assistance_stop"]
    assert [e["detail"] for e in events] == ["invalid joystick signal"]
    assert abs(rec["velocity"][0]) < 1e-3
    plain = sim.make_episode("doorway", table=table)
    with pytest.raises(ValueError, match="nothing was integrated"):
        plain.step(joystick=(float("nan"), 0.0))
    assert plain.time == 0.0


def test_the_policy_can_be_switched_while_driving(table: radhar.CollisionTable) -> None:
    ep = sim.make_episode("doorway", table=table)
    for _ in range(50):
        ep.step()
    assert json.loads(ep.config())["policy"] == "none"
    ep.set_policy("plan_assist+haptic")
    forces = [ep.step()["force"] for _ in range(100)]
    assert json.loads(ep.config())["policy"] == "plan_assist+haptic"
    assert max(np.hypot(*f) for f in forces) > 0.0
    ep.run()
    assert ep.metrics()["recognition_top1"] is not None
    with pytest.raises(radhar.ConfigError, match="policy"):
        ep.set_policy("autopilot")


@pytest.mark.parametrize(
    ("cls", "params"),
    [
        (radhar.Joystick, {"mass": 0.08, "max_step": 0.0005}),
        (radhar.JoystickMap, {"dead_zone": 0.1, "exponent": 2.0}),
        (radhar.SafetyLimiter, {"decel": 1.0, "margin": 0.05}),
        (radhar.HapticGuidance, {"max_force": 1.5, "spread": 0.2}),
    ],
)
def test_parameters_cross_as_a_dict_equal_to_their_json(cls: type, params: dict[str, float]) -> None:
    from_dict, from_text = cls(params), cls(json.dumps(params))
    assert from_dict.params() == from_text.params()
    got = json.loads(from_dict.params())
    assert {k: got[k] for k in params} == params
    # The rest keeps its defaults; an empty mapping is the defaults.
    default = json.loads(cls().params())
    assert {k: v for k, v in got.items() if k not in params} == {
        k: v for k, v in default.items() if k not in params
    }
    assert cls({}).params() == cls().params()


@pytest.mark.parametrize(
    ("cls", "params", "path"),
    [
        (radhar.SafetyLimiter, {"decel": -1.0}, "decel"),
        (radhar.SafetyLimiter, {"margin": float("nan")}, "margin"),
        (radhar.SafetyLimiter, {"decl": 1.0}, "decl"),
        (radhar.SafetyLimiter, {"decel": "fast"}, "decel"),
        (radhar.JoystickMap, {"dead_zone": 2.0}, "dead_zone"),
        (radhar.JoystickMap, {"v_max": float("inf")}, "v_max"),
        (radhar.HapticGuidance, {"max_force": -1.0}, "max_force"),
        (radhar.HapticGuidance, {"spred": 0.1}, "spred"),
        (radhar.Joystick, {"max_step": 0.5}, "max_step"),
        (radhar.Joystick, {"mass": [1.0]}, "mass"),
    ],
)
def test_a_bad_parameter_raises_config_error_naming_it(
    cls: type, params: dict[str, object], path: str
) -> None:
    # JSON text holds no NaN or infinity: those cross as a dict only.
    finite = all(not isinstance(v, float) or math.isfinite(v) for v in params.values())
    for given in (params, json.dumps(params)) if finite else (params,):
        with pytest.raises(radhar.ConfigError) as info:
            cls(given)
        assert info.value.path == path, (given, str(info.value))
        assert path in str(info.value)
        # Still the component's own error, as before, and named for pickling.
        assert isinstance(info.value, radhar.ControlError)
        assert isinstance(info.value, radhar.ControlConfigError)
        again = pickle.loads(pickle.dumps(info.value))
        assert type(again) is radhar.ControlConfigError and str(again) == str(info.value)
    with pytest.raises(radhar.ConfigError, match="invalid type: sequence"):
        cls(["not", "a", "mapping"])


def test_the_guidance_field_takes_its_map_as_a_dict(table: radhar.CollisionTable) -> None:
    _, free = corridor_free(table)
    g = radhar.HapticGuidance()
    d = np.array([[0.5, 0.0], [0.0, 0.5]])
    m = {"dead_zone": 0.1}
    by_dict, by_text = g.field(table.paths, free, d, map=m), g.field(table.paths, free, d, map=json.dumps(m))
    np.testing.assert_array_equal(by_dict[0], by_text[0])
    np.testing.assert_array_equal(by_dict[1], by_text[1])
    with pytest.raises(radhar.ConfigError) as info:
        g.field(table.paths, free, d, map={"dead_zone": -0.5})
    assert info.value.path == "dead_zone"
