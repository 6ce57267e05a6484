"""Tests of the wheelchair simulator: built-in scenarios, episodes, drivers, logs and the CLI."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import radhar
from radhar import cli, sim

BUILT_IN = ["corridor", "docking", "doorway", "elevator", "home_tour"]

#: The default chair: 0.66 m wide (y in [-0.33, 0.33]), 0.30 m ahead of the axle.
CHAIR_HALF_WIDTH = 0.33

#: A wall across x = 2 with a 0.80 m door (y in [-0.40, 0.40]) straight ahead of the
#: start. The walls are square-capped (caps reach thickness/2 = 0.06 beyond the end
#: points), so the end points at y = ±0.46 put the door posts at y = ±0.40: 7 cm free
#: on either side of the upright chair, while the left arm out (robot-frame y up to
#: 0.45) reaches 5 cm into the left post.
NARROW_DOOR = """\
radhar_scenario: 1
name: narrow door
description: A 0.80 m door straight ahead.
world:
  bounds: [-1.5, -2.0, 6.0, 2.0]
  walls:
    - {name: wall left, points: [[2.0, 0.46], [2.0, 2.0]], thickness: 0.12}
    - {name: wall right, points: [[2.0, -0.46], [2.0, -2.0]], thickness: 0.12}
start: [0.0, 0.0, 0.0]
goals:
  - {name: beyond, pose: [4.5, 0.0, 0.0], tolerance: [0.3, 3.1416]}
time_limit: 20
"""

#: A valid scenario to break line by line; RADIUS is line 6 (1-based).
SMALL = """\
radhar_scenario: 1
name: small
world:
  bounds: [-1.0, -2.0, 6.0, 2.0]
  circles:
    - {name: pillar, centre: [3.0, 1.0], radius: RADIUS}
start: [0.0, 0.0, 0.0]
goals:
  - {name: there, pose: [5.0, 0.0, 0.0], tolerance: [0.3, 3.1416]}
time_limit: 20
"""


@pytest.fixture(scope="module")
def table() -> radhar.CollisionTable:
    return sim.default_table()


def data_dir() -> Path:
    """The shared data folder: $RADHAR_DATA, else /work/shared/data."""
    return Path(os.environ.get("RADHAR_DATA", "/work/shared/data"))


def collect(scenario: Any, table: radhar.CollisionTable, **kwargs: Any) -> tuple[dict[str, Any], list[dict]]:
    """Runs an episode; returns the result and every tick record."""
    records: list[dict[str, Any]] = []
    res = sim.run_episode(scenario, table=table, on_tick=records.append, **kwargs)
    return res, records


def bits(values: Any) -> bytes:
    """The float64 bit patterns of nested number lists."""
    return np.asarray(values, dtype=np.float64).tobytes()


def step_until(ep: radhar.Episode, t_end: float, **kwargs: Any) -> list[dict[str, Any]]:
    records = []
    while ep.time < t_end - 1e-9 and ep.status == "running":
        records.append(ep.step(**kwargs))
    return records


# -------------------------------------------------------------------------------- scenarios


def test_scenario_names_are_the_five_built_ins() -> None:
    assert sim.scenario_names() == BUILT_IN


@pytest.mark.parametrize("name", BUILT_IN)
def test_built_in_scenario_loads_and_rasterises(name: str) -> None:
    s = sim.load_scenario(name)
    assert s.name == name
    assert s.description.strip()
    assert s.time_limit > 0
    assert s.map_path is None
    d = s.to_dict()
    assert d["radhar_scenario"] == 1
    assert len(d["goals"]) >= 1
    assert all(g["name"] for g in d["goals"])
    assert len(s.obstacles()) >= 1
    world = radhar.World(s, 0.02)
    occ = world.occupancy
    assert world.resolution == pytest.approx(0.02)
    ny, nx = occ.shape
    xmin, ymin, xmax, ymax = world.extent
    assert nx == pytest.approx((xmax - xmin) / 0.02, abs=1) and ny == pytest.approx(
        (ymax - ymin) / 0.02, abs=1
    )
    assert 0 < int(occ.sum()) < occ.size
    # The start and every goal stand in free space.
    x, y, _ = s.start
    assert world.distance(x, y) > 0.2, (name, "start")
    for g in d["goals"]:
        assert world.distance(g["pose"]["x"], g["pose"]["y"]) > 0.2, (name, g["name"])


def test_elevator_door_leaves_ten_cm_either_side_of_the_chair() -> None:
    world = radhar.World(sim.load_scenario("elevator"), 0.02)
    # Across the door plane (x = 0.05) from the middle of the opening.
    left = world.raycast(0.05, 0.0, math.pi / 2, 2.0)
    right = world.raycast(0.05, 0.0, -math.pi / 2, 2.0)
    assert math.isfinite(left) and math.isfinite(right)
    gap = left + right
    assert gap == pytest.approx(0.86, abs=0.03)
    assert left == pytest.approx(right, abs=0.021)
    assert (gap - 2 * CHAIR_HALF_WIDTH) / 2 == pytest.approx(0.10, abs=0.015)
    # Beyond the posts, along the cabin's inside, it is wider (1.10 m).
    inside = world.raycast(-0.7, 0.0, math.pi / 2, 2.0) + world.raycast(-0.7, 0.0, -math.pi / 2, 2.0)
    assert inside == pytest.approx(1.10, abs=0.05)


# --------------------------------------------------------------------------------- episodes


@pytest.mark.parametrize("name", ["elevator", "doorway", "docking", "corridor"])
def test_expert_succeeds_without_collisions(name: str, table: radhar.CollisionTable) -> None:
    res, records = collect(name, table, seed=0)
    assert res["status"] == "succeeded"
    m = res["metrics"]
    assert m["success"] is True
    assert m["collisions"] == 0 and m["first_collision"] is None
    assert m["min_clearance"] > 0
    assert m["goals_reached"] == 1
    kinds = [e["kind"] for e in res["events"]]
    assert "contact" not in kinds
    assert kinds.count("goal") == 1 and kinds[-1] == "succeeded"
    assert res["ticks"] == len(records)
    assert m["completion_time"] == pytest.approx(records[-1]["t"])
    assert m["completion_time"] < sim.load_scenario(name).time_limit
    assert records[-1]["status"] == "succeeded"
    assert all(r["status"] == "running" for r in records[:-1])


def test_expert_reverses_into_the_elevator(table: radhar.CollisionTable) -> None:
    res, records = collect("elevator", table, seed=0)
    assert res["status"] == "succeeded"
    # The last ticks are driven backwards.
    assert all(r["velocity"][0] < 0 for r in records[-10:])
    x, y, theta = records[-1]["pose"]
    assert x == pytest.approx(-0.5, abs=0.15) and y == pytest.approx(0.0, abs=0.15)
    assert abs(theta) < 0.2
    # Inside the cabin: the axle is behind the door plane (x = 0.05).
    assert x < 0.0


@pytest.mark.parametrize("name", ["doorway", "home_tour"])
def test_driver_who_cannot_turn_left_still_gets_there(name: str, table: radhar.CollisionTable) -> None:
    # Both ways lie to the chair's left at some point: the first goal of the home
    # tour is up and left of the start, the doorway's door is to the left.
    res, records = collect(name, table, seed=0, driver="no_left_turn", config={"stop_on_collision": False})
    assert res["status"] == "succeeded"
    reach = sim.driver_params("no_left_turn")["max_left"]
    turn = np.array([r["joystick"][1] for r in records])
    assert turn.max() <= reach + 1e-12
    # The chair never turns left faster than that deflection drives it [rad/s].
    omega_max = sim.default_config()["chair"]["omega_max"]
    assert max(r["velocity"][1] for r in records) <= reach * omega_max + 1e-9


def test_same_seed_same_ticks_other_seed_other_ticks(table: radhar.CollisionTable) -> None:
    _, a = collect("doorway", table, seed=7)
    _, b = collect("doorway", table, seed=7)
    _, c = collect("doorway", table, seed=8)
    assert len(a) == len(b)
    for key in ("t", "pose", "odom", "velocity", "joystick", "command"):
        assert bits([r[key] for r in a]) == bits([r[key] for r in b]), key
    assert [r["status"] for r in a] == [r["status"] for r in b]
    assert [r["events"] for r in a] == [r["events"] for r in b]
    n = min(len(a), len(c))
    assert len(a) != len(c) or bits([r["pose"] for r in a[:n]]) != bits([r["pose"] for r in c[:n]])
    assert bits([r["odom"] for r in a[:n]]) != bits([r["odom"] for r in c[:n]])


# -------------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "kwargs",
    [
        {"joystick": (math.nan, 0.0)},
        {"joystick": (0.0, math.inf)},
        {"joystick": (2.0, 0.0)},
        {"joystick": (0.0, -1.5)},
        {"command": (math.inf, 0.0)},
        {"command": (0.0, math.nan)},
        {"command": (5.0, 0.0)},
    ],
)
def test_bad_step_input_is_refused_and_integrates_nothing(
    kwargs: dict[str, Any], table: radhar.CollisionTable
) -> None:
    ep = sim.make_episode("doorway", table=table, seed=3)
    ref = sim.make_episode("doorway", table=table, seed=3)
    for _ in range(20):
        ep.step(joystick=(0.8, 0.2))
        ref.step(joystick=(0.8, 0.2))
    t = ep.time
    with pytest.raises(ValueError):
        ep.step(**kwargs)
    assert ep.time == t
    assert ep.status == "running"
    # The refused call changed nothing: the next tick is the same as without it.
    r = ep.step(joystick=(0.8, 0.2))
    r_ref = ref.step(joystick=(0.8, 0.2))
    assert r["t"] == r_ref["t"]
    assert bits(r["pose"]) == bits(r_ref["pose"])
    assert bits(r["velocity"]) == bits(r_ref["velocity"])


@pytest.mark.parametrize(
    ("text", "line", "field"),
    [
        (SMALL.replace("RADIUS", "-0.2"), 6, "radius"),
        (SMALL.replace("RADIUS", "0.2").replace("time_limit:", "time_limt:"), 10, "time_limt"),
        (
            SMALL.replace("RADIUS", "0.2").replace("radhar_scenario: 1", "radhar_scenario: 2"),
            1,
            "radhar_scenario",
        ),
    ],
    ids=["negative radius", "misspelt key", "wrong version"],
)
def test_malformed_scenario_names_line_and_field(text: str, line: int, field: str) -> None:
    with pytest.raises(radhar.ScenarioError) as info:
        radhar.Scenario.parse(text, file="bad.yaml")
    message = str(info.value)
    assert "bad.yaml" in message
    assert f"line {line}" in message
    assert field in message
    assert isinstance(info.value, ValueError)


def test_valid_small_scenario_parses() -> None:
    s = radhar.Scenario.parse(SMALL.replace("RADIUS", "0.2"), file="small.yaml")
    assert s.name == "small"
    assert s.to_dict()["world"]["circles"][0]["radius"] == 0.2


def test_missing_scenario_file_raises_oserror(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere.yaml"
    with pytest.raises(OSError):
        radhar.Scenario.load(missing)
    with pytest.raises(OSError):
        sim.load_scenario(str(missing))
    with pytest.raises(OSError):
        sim.load_scenario("elevatorr")  # not a built-in name: read as a file


@pytest.mark.parametrize(
    ("config", "field"),
    [
        ({"tick_hz": -1}, "tick_hz"),
        ({"tick_hz": 0}, "tick_hz"),
        ({"chair": {"v_max": "fast"}}, "v_max"),
    ],
)
def test_bad_config_field_raises_config_error(
    config: dict[str, Any], field: str, table: radhar.CollisionTable
) -> None:
    with pytest.raises(radhar.ConfigError, match=field):
        sim.make_episode("doorway", config=config, table=table)


@pytest.mark.parametrize(
    ("config", "driver", "field"),
    [
        ({"tik_hz": 100.0}, "expert", "tik_hz"),
        ({"chair": {"vmax": 1.0}}, "expert", "vmax"),
        (None, {"arm_outt": [[0.0, 1.0]]}, "arm_outt"),
    ],
    ids=["top level", "chair", "driver"],
)
def test_misspelt_config_field_raises_config_error(
    config: dict[str, Any] | None, driver: Any, field: str, table: radhar.CollisionTable
) -> None:
    # ConfigError: "An episode setting is out of range or misspelt: the message names the field."
    with pytest.raises(radhar.ConfigError, match=field):
        sim.make_episode("doorway", config=config, driver=driver, table=table)


# ------------------------------------------------------------------------ stale perception


def test_failed_scanner_makes_perception_stale(table: radhar.CollisionTable) -> None:
    scanner = dict(sim.default_config()["scanners"][0], fails_at=0.2)
    ep = sim.make_episode("doorway", config={"scanners": [scanner]}, table=table)
    assert len(json.loads(ep.config())["scanners"]) == 1
    records = step_until(ep, 1.0)
    assert ep.time == pytest.approx(1.0)
    events = [e for r in records for e in r["events"]]
    stale = [e for e in events if e["kind"] == "stale_perception"]
    assert len(stale) == 1
    # The last scan comes at or before 0.2 s; stale after a further 0.5 s (stale_after).
    assert 0.55 <= stale[0]["t"] <= 0.75
    assert not any(r["perception_stale"] for r in records if r["t"] < 0.5)
    assert all(r["perception_stale"] for r in records if r["t"] > stale[0]["t"] + 1e-9)
    assert records[-1]["perception_stale"] is True


def test_working_scanners_never_go_stale(table: radhar.CollisionTable) -> None:
    ep = sim.make_episode("doorway", table=table)
    records = step_until(ep, 1.0)
    assert not any(r["perception_stale"] for r in records)
    assert not any(e["kind"] == "stale_perception" for r in records for e in r["events"])


# ---------------------------------------------------------------------------------- posture


def test_arm_out_driver_posture(table: radhar.CollisionTable) -> None:
    ep = sim.make_episode("doorway", driver={"arm_out": [[0.0, 100.0]]}, table=table)
    records = step_until(ep, 0.3)
    assert {r["posture"] for r in records} == {"arm_out_left"}
    ep = sim.make_episode("doorway", table=table)
    assert {r["posture"] for r in step_until(ep, 0.3)} == {"upright"}


def test_narrow_door_geometry() -> None:
    world = radhar.World(radhar.Scenario.parse(NARROW_DOOR, file="door.yaml"), 0.02)
    gap = world.raycast(2.0, 0.0, math.pi / 2, 2.0) + world.raycast(2.0, 0.0, -math.pi / 2, 2.0)
    # 0.80 m, less at most a cell on either side (the raster is conservative).
    assert 0.80 - 0.045 <= gap <= 0.80 + 0.005
    assert world.raycast(0.0, 0.0, 0.0, 5.0) == math.inf  # nothing straight ahead through the door


@pytest.mark.parametrize("stop_on_collision", [False, True])
def test_arm_out_hits_the_door_post_upright_passes(
    stop_on_collision: bool, table: radhar.CollisionTable
) -> None:
    scen = radhar.Scenario.parse(NARROW_DOOR, file="door.yaml")
    config = {"stop_on_collision": stop_on_collision}

    upright = sim.make_episode(scen, config=config, table=table)
    records = step_until(upright, 8.0, joystick=(1.0, 0.0))
    events = [e for r in records for e in r["events"]]
    assert {r["posture"] for r in records} == {"upright"}
    assert not [e for e in events if e["kind"] == "contact"]
    assert records[-1]["pose"][0] > 3.5  # through the door
    assert upright.status == "succeeded"

    arm = sim.make_episode(scen, driver={"arm_out": [[0.0, 100.0]]}, config=config, table=table)
    records = step_until(arm, 8.0, joystick=(1.0, 0.0))
    assert {r["posture"] for r in records} == {"arm_out_left"}
    hits = [(r, e) for r in records for e in r["events"] if e["kind"] == "contact"]
    assert hits
    record, first = hits[0]
    # The arm's front (x = 0.05) reaches the left post's face (x = 1.94) with the axle at
    # about 1.89 (a cell early at most: the raster is conservative); the chair's own
    # front (x = 0.30) is then 0.25 m into the door, clear of the posts.
    assert 1.94 - 0.05 - 0.05 <= record["pose"][0] <= 1.94 - 0.05 + 0.01
    assert record["pose"][1] == pytest.approx(0.0, abs=1e-9)
    # The event is where the contact is: on the left post's face, within the arm's reach.
    assert first["x"] == pytest.approx(1.94, abs=0.03)
    assert 0.40 - 0.03 <= first["y"] <= 0.45 + 0.01
    assert first["detail"] == "world"
    assert first["speed"] > 0.5
    assert arm.metrics()["collisions"] >= 1
    if stop_on_collision:
        assert arm.status == "collided"
    else:
        assert arm.status in ("running", "succeeded")


# ---------------------------------------------------------------------------- python driver


class Forward:
    """Always half forward, no turn; remembers what it saw."""

    def __init__(self) -> None:
        self.seen: list[dict[str, Any]] = []

    def act(self, record: dict[str, Any]) -> tuple[float, float]:
        self.seen.append(record)
        return (0.5, 0.0)


def test_python_driver_drives(table: radhar.CollisionTable) -> None:
    text = (sim.SCENARIO_DIR / "doorway.yaml").read_text().replace("time_limit: 45", "time_limit: 2")
    scen = radhar.Scenario.parse(text, file="doorway.yaml")
    assert scen.time_limit == 2
    driver = Forward()
    res, records = collect(scen, table, driver=driver)
    assert res["status"] == "timed_out"
    assert len(driver.seen) == len(records) - 1  # the first tick goes with the stick centred
    assert all(len(r["plans"]) == len(table) for r in driver.seen)
    assert all(r["intended_plan"] == -1 for r in records)
    assert all(r["joystick"] == [0.5, 0.0] for r in records[1:])
    x0, y0, theta0 = scen.start
    x, y, theta = records[-1]["pose"]
    forward = (x - x0) * math.cos(theta0) + (y - y0) * math.sin(theta0)
    assert forward > 0.5
    assert abs(theta - theta0) < 0.05
    assert all(r["velocity"][0] >= 0 for r in records)


# ----------------------------------------------------------------------------------- people


def test_corridor_crosser_waits_for_the_chair(table: radhar.CollisionTable) -> None:
    spec = next(p for p in sim.load_scenario("corridor").to_dict()["people"] if p["name"] == "crosser")
    trigger = spec["trigger_distance"]
    assert trigger == 3.0
    (x0, y0), (x1, y1) = spec["waypoints"]
    people = [p["name"] for p in sim.load_scenario("corridor").to_dict()["people"]]
    k = people.index("crosser")
    _, records = collect("corridor", table, seed=0)

    def distance(r: dict[str, Any]) -> float:
        return math.hypot(r["pose"][0] - x0, r["pose"][1] - y0)

    start = next(i for i, r in enumerate(records) if r["people"][k][:2] != [x0, y0])
    assert start > 0
    for r in records[:start]:
        assert r["people"][k] == [x0, y0, 0.0, 0.0]
        assert distance(r) > trigger - 0.02  # one tick of chair travel late at most
    assert distance(records[start]) <= trigger + 0.02
    assert distance(records[start - 1]) > trigger - 0.02
    walking = records[start]["people"][k]
    assert walking[3] < 0 and walking[2] == pytest.approx(0.0)  # towards -y
    assert math.hypot(walking[2], walking[3]) == pytest.approx(spec["speed"], rel=1e-6)
    # Later it has crossed to the other wall.
    end = records[-1]["people"][k]
    assert end[0] == pytest.approx(x1, abs=1e-6) and end[1] == pytest.approx(y1, abs=0.06)
    # The others walk from the first tick.
    assert all(records[0]["people"][i][2:] != [0.0, 0.0] for i in range(len(people)) if i != k)


# ------------------------------------------------------------------------------ episode log


def test_episode_log_round_trip(
    tmp_path: Path, table: radhar.CollisionTable, capsys: pytest.CaptureFixture[str]
) -> None:
    from radhar.io.episode_log import EpisodeLog

    path = tmp_path / "e.mcap"
    res, records = collect("elevator", table, seed=2, log=path)
    assert path.stat().st_size > 0
    log = EpisodeLog.open(path)
    assert len(log) == res["ticks"] == len(records)
    assert log.meta["scenario"] == "elevator" and log.meta["seed"] == 2
    assert log.ticks[-1]["pose"] == records[-1]["pose"]
    assert bits(log.arrays()["pose"]) == bits([r["pose"] for r in records])
    assert [e["kind"] for e in log.events] == [e["kind"] for e in res["events"]]
    assert log.ticks[-1]["status"] == res["status"]

    assert cli.main(["log", "summary", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["ticks"] == len(records)
    assert doc["scenario"] == "elevator" and doc["seed"] == 2
    assert doc["duration_s"] == pytest.approx(records[-1]["t"] - records[0]["t"])
    assert doc["events"].get("succeeded") == (1 if res["status"] == "succeeded" else None)
    assert cli.main(["log", "summary", str(path)]) == 0
    out = capsys.readouterr().out
    assert str(len(records)) in out and "elevator" in out


# -------------------------------------------------------------------------------------- CLI


def test_cli_scenario_list(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["scenario", "list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == BUILT_IN
    assert all(len(line.split()) > 1 for line in lines)  # with a description


def test_cli_scenario_check_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["scenario", "check", "elevator", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["name"] == "elevator"
    assert doc["goals"] == ["in the cabin"]
    assert doc["time_limit"] == 60.0
    occ = radhar.World(sim.load_scenario("elevator"), 0.02).occupancy
    assert doc["occupied_fraction"] == pytest.approx(float(occ.mean()), abs=1e-6)
    assert 0 < doc["occupied_fraction"] < 1


def test_cli_scenario_check_bad_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "BAD.yaml"
    bad.write_text(SMALL.replace("RADIUS", "-0.2"))
    assert cli.main(["scenario", "check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("radhar: error: ") and len(err.splitlines()) == 1
    assert "line 6" in err and "radius" in err and "BAD.yaml" in err
    assert "Traceback" not in err


def test_cli_run_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["run", "doorway", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "succeeded"
    assert doc["metrics"]["success"] is True
    assert doc["ticks"] > 0


def test_cli_run_unknown_driver(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["run", "doorway", "--driver", "wizard"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("radhar: error: ") and "wizard" in captured.err
    assert "expert" in captured.err  # names the choices


@pytest.fixture
def keep_affinity() -> Any:
    if not hasattr(os, "sched_getaffinity"):
        yield None
        return
    before = os.sched_getaffinity(0)
    yield before
    os.sched_setaffinity(0, before)


def test_cli_bench_sim_json(keep_affinity: Any, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["bench", "sim", "--seconds", "2", "--repeats", "1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rows = {s["name"]: s for s in doc["scenarios"]}
    assert list(rows) == ["elevator", "corridor"]
    # One row per scenario and kernel path this CPU runs, and the CPU named.
    assert doc["kernels"] == radhar.kernels()
    assert [(s["name"], s["kernel"]) for s in doc["scenarios"]] == [
        (n, k) for n in ("elevator", "corridor") for k in radhar.kernels()
    ]
    assert doc["machine"]["cpu"]
    for s in doc["scenarios"]:
        assert s["tick_hz"] == 100.0
        assert s["paths"] == 1000
        assert s["scanners"] == 3
        assert s["realtime_factor"] > 0
        assert len(s["realtime_factor_runs"]) == 1
        assert s["tick_us"] == pytest.approx(1e6 / (s["realtime_factor"] * 100.0))
        split = s["split_us"]
        assert list(split) == ["scanners", "local_grid", "query", "driver_and_control", "motion"]
        assert all(v > 0 for v in split.values()), split


def test_phase_times_are_off_by_default_and_sum_over_restarts() -> None:
    ep = sim.make_episode(sim.load_scenario("doorway"))
    assert ep.phase_times() is None
    ep.set_profiling(True)
    ep.step()
    first = ep.phase_times()
    assert first is not None and first["ticks"] == 1
    ep.time_run(1.0)  # restarts on the way carry the sums on
    times = ep.phase_times()
    assert times is not None and times["ticks"] >= 101
    assert times["query"] > first["query"]
    ep.set_profiling(False)
    assert ep.phase_times() is None


def test_cli_bench_sim_leaves_the_callers_cpu_affinity(
    keep_affinity: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    # main() is meant to be called in-process; the benchmark must not leave the caller
    # pinned to one core.
    if keep_affinity is None or len(keep_affinity) < 2:
        pytest.skip("needs sched_getaffinity and at least two CPUs")
    assert cli.main(["bench", "sim", "--seconds", "0.5", "--repeats", "1", "--json"]) == 0
    capsys.readouterr()
    assert os.sched_getaffinity(0) == keep_affinity


# ----------------------------------------------------------------------------- a real map


def office_map() -> Path:
    found = sorted((data_dir() / "maps" / "mrpb" / "office02").glob("*.yaml"))
    if not found:
        found = sorted((data_dir() / "maps").rglob("*.yaml"))
    if not found:
        pytest.skip(f"no maps under {data_dir() / 'maps'}")
    return found[0]


def map_scenario(map_yaml: Path, start: tuple[float, float], goal: tuple[float, float]) -> str:
    return (
        "radhar_scenario: 1\n"
        "name: on a map\n"
        "world:\n"
        f"  map: {json.dumps(str(map_yaml.resolve()))}\n"
        f"start: [{start[0]!r}, {start[1]!r}, 0.0]\n"
        "goals:\n"
        f"  - {{name: there, pose: [{goal[0]!r}, {goal[1]!r}, 0.0], tolerance: [0.3, 3.1416]}}\n"
        "time_limit: 30\n"
    )


def test_scenario_on_a_real_map(tmp_path: Path, table: radhar.CollisionTable) -> None:
    map_yaml = office_map()
    grid = radhar.OccupancyMap.load(map_yaml)
    first = tmp_path / "first.yaml"
    first.write_text(map_scenario(map_yaml, (0.0, 0.0), (0.0, 0.0)))
    world = radhar.World(radhar.Scenario.load(first), 0.05)
    assert world.occupancy.mean() > 0.01
    assert world.occupancy.mean() >= grid.occupied_fraction - 0.01
    # Free places, clear of the whole chair (its reach is 0.80 m from the axle).
    xmin, ymin, xmax, ymax = world.extent
    free = [
        (float(x), float(y))
        for x in np.arange(xmin + 1.0, xmax - 1.0, 0.25)
        for y in np.arange(ymin + 1.0, ymax - 1.0, 0.25)
        if world.distance(float(x), float(y)) > 0.9
    ]
    assert len(free) >= 2, "no free space on the map"
    start = free[0]
    goal = min(free[1:], key=lambda p: abs(math.hypot(p[0] - start[0], p[1] - start[1]) - 3.0))
    path = tmp_path / "office.yaml"
    path.write_text(map_scenario(map_yaml, start, goal))
    scen = sim.load_scenario(str(path))
    assert scen.map_path is not None and Path(scen.map_path).resolve() == map_yaml.resolve()
    world = radhar.World(scen, 0.05)
    assert world.occupancy.mean() > 0.01
    assert world.distance(*start) > 0.6 and world.distance(*goal) > 0.6
    ep = sim.make_episode(scen, table=table)
    assert ep.run(max_time=1.0) == "running"
    assert ep.time == pytest.approx(1.0)
    assert ep.metrics()["collisions"] == 0
    r = ep.step()
    assert r["occupied_cells"] > 0  # the scanners see the map's walls
    assert math.hypot(r["pose"][0] - start[0], r["pose"][1] - start[1]) > 0.05  # it drove
