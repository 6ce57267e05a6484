"""The held-out suite: its three scenarios (an L-shaped corridor, a door in a diagonal
wall, a small bathroom) load, have the geometry their files state and can be driven; the
suite covers every driver group with a variant of its own and every policy of the
default suite; and none of it leaks into the built-in scenarios or the default suite."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import radhar
from radhar import sim
from radhar.bench import suite

HOLDOUT_DIR = sim.SCENARIO_DIR / "holdout"
HOLDOUT = ["l_corridor", "diagonal_door", "bathroom"]
SUITE_FILE = suite.SUITE_DIR / "holdout.yaml"
POLICIES = ["none", "safety_limiter", "plan_assist", "haptic", "visual", "haptic+safety_limiter"]

Poly = np.ndarray


@pytest.fixture(scope="module")
def table() -> radhar.CollisionTable:
    return sim.default_table()


def scenario(name: str) -> radhar.Scenario:
    return sim.load_scenario(HOLDOUT_DIR / f"{name}.yaml")


def world_of(name: str) -> dict[str, Any]:
    world: dict[str, Any] = scenario(name).to_dict()["world"]
    return world


def wall(name: str, wall_name: str) -> dict[str, Any]:
    found: list[dict[str, Any]] = [w for w in world_of(name)["walls"] if w["name"] == wall_name]
    assert len(found) == 1, (name, wall_name)
    return found[0]


def box(name: str, box_name: str) -> dict[str, Any]:
    found: list[dict[str, Any]] = [b for b in world_of(name)["boxes"] if b["name"] == box_name]
    assert len(found) == 1, (name, box_name)
    return found[0]


def box_extent(b: dict[str, Any]) -> tuple[float, float, float, float]:
    """(x0, y0, x1, y1) of an unrotated box."""
    assert b["angle"] == 0.0
    (cx, cy), (sx, sy) = b["centre"], b["size"]
    return cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2


def box_polygon(b: dict[str, Any]) -> np.ndarray:
    """The corners of an unrotated box, counter-clockwise."""
    x0, y0, x1, y1 = box_extent(b)
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


# ------------------------------------------------------------------- exact polygon geometry


def chair_at(pose: tuple[float, float, float]) -> Poly:
    """The default chair's footprint (one convex polygon) at `pose`, world frame."""
    (poly,) = radhar.Footprint.wheelchair().polygons
    x, y, theta = pose
    c, s = math.cos(theta), math.sin(theta)
    placed: Poly = np.asarray(poly) @ np.array([[c, s], [-s, c]]) + np.array([x, y])
    return placed


def separated(a: Poly, b: Poly) -> bool:
    """Whether two convex polygons are apart (separating axis theorem)."""
    for p in (a, b):
        for k in range(len(p)):
            e = p[(k + 1) % len(p)] - p[k]
            n = np.array([-e[1], e[0]])
            pa, pb = a @ n, b @ n
            if pa.max() < pb.min() or pb.max() < pa.min():
                return True
    return False


def cross(a: np.ndarray, b: np.ndarray) -> float:
    """The z component of the cross product of two plane vectors."""
    return float(a[0] * b[1] - a[1] * b[0])


def point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = min(max(float((p - a) @ ab / (ab @ ab)), 0.0), 1.0)
    return float(np.hypot(*(p - (a + t * ab))))


def gap(a: Poly, b: Poly) -> float:
    """Distance between two convex polygons [m]; 0 where they overlap."""
    if not separated(a, b):
        return 0.0
    return min(
        point_segment(p, q[k], q[(k + 1) % len(q)])
        for p_, q in ((a, b), (b, a))
        for p in p_
        for k in range(len(q))
    )


def clearance(name: str, pose: tuple[float, float, float]) -> float:
    """Exact distance of the chair at `pose` from every drawn obstacle and from the
    world's bounds [m]; 0 where it touches one."""
    chair = chair_at(pose)
    x0, y0, x1, y1 = world_of(name)["bounds"]
    inside = min(
        float(chair[:, 0].min() - x0),
        float(chair[:, 1].min() - y0),
        float(x1 - chair[:, 0].max()),
        float(y1 - chair[:, 1].max()),
    )
    return max(0.0, min([inside] + [gap(chair, np.asarray(o)) for o in scenario(name).obstacles()]))


def raster_width(name: str, x: float, y: float, angle: float) -> float:
    """Free width across (x, y) along `angle` and its opposite, on the 2 cm raster [m]."""
    world = radhar.World(scenario(name), 0.02)
    return world.raycast(x, y, angle, 5.0) + world.raycast(x, y, angle + math.pi, 5.0)


# --------------------------------------------------------------------------------- scenarios


def test_holdout_scenarios_stay_out_of_the_built_in_list_and_the_default_suite() -> None:
    assert not set(HOLDOUT) & set(sim.scenario_names())
    assert sorted(p.stem for p in HOLDOUT_DIR.glob("*.yaml")) == sorted(HOLDOUT)
    assert not set(HOLDOUT) & {sc.name for sc in suite.load_suite("default").scenarios}


@pytest.mark.parametrize("name", HOLDOUT)
def test_holdout_scenario_loads_with_a_free_start_and_goal(name: str, table: radhar.CollisionTable) -> None:
    path = HOLDOUT_DIR / f"{name}.yaml"
    assert path.read_text().startswith("# "), "the file starts with a comment saying what it is"
    s = sim.load_scenario(path)
    assert s.name == name
    assert s.description.strip()
    assert 40 <= s.time_limit <= 60
    assert s.map_path is None
    d = s.to_dict()
    assert d["radhar_scenario"] == 1
    assert d["people"] == []
    # The chair's footprint at the start is clear of every obstacle (exactly, and on the
    # raster: the first tick of an episode has no contact).
    assert clearance(name, s.start) > 0.1
    ep = sim.make_episode(s, table=table)
    record = ep.step(joystick=(0.0, 0.0))
    assert record["status"] == "running"
    assert not [e for e in record["events"] if e["kind"] == "contact"]
    assert record["clearance"] > 0.05
    for g in d["goals"]:
        pose = (g["pose"]["x"], g["pose"]["y"], g["pose"]["theta"])
        assert clearance(name, pose) > 0.0, g["name"]


def test_l_corridor_is_1_20_m_wide_with_a_right_angled_corner() -> None:
    outer = wall("l_corridor", "outer wall")
    inner = wall("l_corridor", "inner wall")
    assert outer["thickness"] == inner["thickness"]
    t = outer["thickness"]
    (a0, a1, a2), (b0, b1, b2) = (np.asarray(w["points"]) for w in (outer, inner))
    # Both walls turn by 90° at their corner, the same way.
    for p, q, r in ((a0, a1, a2), (b0, b1, b2)):
        u, v = q - p, r - q
        assert abs(u @ v) < 1e-9
        assert cross(u, v) > 0  # a left turn
    # First leg along x, second along y: widths between the wall faces.
    first = abs(a1[1] - b1[1]) - t
    second = abs(a1[0] - b1[0]) - t
    assert 1.10 <= first <= 1.20 + 1e-9 and 1.10 <= second <= 1.20 + 1e-9
    # The raster agrees (less at most a cell either side).
    assert first - 0.045 <= raster_width("l_corridor", 1.0, 0.0, math.pi / 2) <= first + 0.005
    assert second - 0.045 <= raster_width("l_corridor", 4.4, 3.0, 0.0) <= second + 0.005
    # The goal is round the corner: in the second leg, not visible from the start.
    s = scenario("l_corridor")
    g = s.to_dict()["goals"][0]["pose"]
    assert min(b1[0], a1[0]) < g["x"] < max(b1[0], a1[0]) and g["y"] > max(a1[1], b1[1]) + 2.0
    x, y, _ = s.start
    world = radhar.World(s, 0.02)
    assert world.raycast(x, y, math.atan2(g["y"] - y, g["x"] - x), 10.0) < math.hypot(g["x"] - x, g["y"] - y)


def test_diagonal_door_is_0_90_m_in_a_wall_at_30_to_45_degrees() -> None:
    right = wall("diagonal_door", "wall right of door")
    left = wall("diagonal_door", "wall left of door")
    assert right["thickness"] == left["thickness"]
    t = right["thickness"]
    r0, r1 = np.asarray(right["points"])
    l0, l1 = np.asarray(left["points"])
    u = (l1 - r0) / np.hypot(*(l1 - r0))
    # Both pieces lie on one line.
    for p in (r1, l0):
        assert abs(cross(u, p - r0)) < 1e-3
    # The opening along the wall, between the square caps (thickness / 2 past each end).
    opening = float(np.hypot(*(l0 - r1))) - t
    assert 0.85 <= opening <= 0.92
    s = scenario("diagonal_door")
    x, y, heading = s.start
    angle = math.degrees(math.acos(abs(u @ np.array([math.cos(heading), math.sin(heading)]))))
    assert 30 - 1e-6 <= angle <= 45 + 1e-6
    # The raster across the door's middle, along the wall.
    centre = (r1 + l0) / 2
    wall_angle = math.atan2(u[1], u[0])
    assert (
        opening - 0.06
        <= raster_width("diagonal_door", float(centre[0]), float(centre[1]), wall_angle)
        <= opening + 0.01
    )
    # The goal is in the room behind the wall, the start on this side of it.
    g = s.to_dict()["goals"][0]["pose"]
    side = [cross(u, np.array(p) - centre) for p in ((x, y), (g["x"], g["y"]))]
    assert side[0] * side[1] < 0
    # Seen along the start heading, the opening is too narrow for the 0.66 m chair
    # (its width across the heading, less what the wall's thickness hides): the chair
    # has to come round to pass the door.
    sin_a, cos_a = math.sin(math.radians(angle)), math.cos(math.radians(angle))
    assert opening * sin_a - t * cos_a < 0.66


def test_bathroom_is_2_00_by_2_20_m_with_a_0_88_m_door_basin_and_toilet() -> None:
    room = wall("bathroom", "bathroom walls")
    west = wall("bathroom", "hall wall west of door")
    east = wall("bathroom", "hall wall east of door")
    t = room["thickness"]
    assert west["thickness"] == east["thickness"] == t
    pts = np.asarray(room["points"])
    # Three sides from the room's polyline, the fourth is the wall with the door, on
    # the line that the polyline's open ends stand on.
    door_y = west["points"][1][1]
    assert east["points"][0][1] == door_y == pts[:, 1].max()
    inside = np.array(
        [pts[:, 0].min() + t / 2, pts[:, 1].min() + t / 2, pts[:, 0].max() - t / 2, door_y - t / 2]
    )
    assert inside[2] - inside[0] == pytest.approx(2.00, abs=1e-9)
    assert inside[3] - inside[1] == pytest.approx(2.20, abs=1e-9)
    # The door: between the square caps of the two hall-wall pieces.
    door = (west["points"][1][0] + t / 2, east["points"][0][0] - t / 2)
    opening = door[1] - door[0]
    assert 0.85 <= opening <= 0.90 + 1e-9
    assert inside[0] < door[0] < door[1] < inside[2]
    mid = (door[0] + door[1]) / 2
    assert opening - 0.06 <= raster_width("bathroom", mid, door_y, 0.0) <= opening + 0.01
    # The basin and the toilet stand inside, each against a wall.
    for name in ("wash basin", "toilet"):
        x0, y0, x1, y1 = box_extent(box("bathroom", name))
        assert inside[0] - 1e-9 <= x0 < x1 <= inside[2] + 1e-9, name
        assert inside[1] - 1e-9 <= y0 < y1 <= inside[3] + 1e-9, name
        assert min(x0 - inside[0], y0 - inside[1], inside[2] - x1) < 1e-9, name
    # The goal: forwards into the room, the chair inside and parked beside the toilet,
    # clear of it and of the basin, its side within 0.15 m of the toilet's.
    s = scenario("bathroom")
    (goal,) = s.to_dict()["goals"]
    assert goal["direction"] == "forward"
    pose = (goal["pose"]["x"], goal["pose"]["y"], goal["pose"]["theta"])
    chair = chair_at(pose)
    assert (chair.min(axis=0) > inside[:2]).all() and (chair.max(axis=0) < inside[2:]).all()
    assert 0.0 < gap(chair, box_polygon(box("bathroom", "toilet"))) <= 0.15
    assert gap(chair, box_polygon(box("bathroom", "wash basin"))) > 0.0
    assert clearance("bathroom", pose) > 0.0


@pytest.mark.parametrize("name", HOLDOUT)
def test_expert_reaches_the_goal(name: str, table: radhar.CollisionTable) -> None:
    # A scenario that no driver can pass is worthless: the expert (looking back, as by
    # default) gets there without guidance.
    assert sim.driver_params("expert")["look_back"] is True
    s = scenario(name)
    res = sim.run_episode(s, driver="expert", seed=0, config={"policy": "none"}, table=table)
    m = res["metrics"]
    assert res["status"] == "succeeded", (res["status"], m)
    assert m["success"] is True
    assert m["collisions"] == 0
    assert m["completion_time"] < s.time_limit


# ------------------------------------------------------------------------------------ suite


def test_holdout_suite_covers_three_scenarios_nine_drivers_six_policies() -> None:
    s = suite.load_suite(SUITE_FILE)
    assert s.name == "holdout"
    assert [sc.name for sc in s.scenarios] == HOLDOUT
    assert [Path(sc.file) for sc in s.scenarios] == [(HOLDOUT_DIR / f"{n}.yaml").resolve() for n in HOLDOUT]
    assert len(s.drivers) == 9
    assert sorted(d.group for d in s.drivers if d.group) == sorted(sim.DRIVER_GROUPS)
    assert [p.name for p in s.policies] == POLICIES
    assert [p.name for p in suite.load_suite("default").policies] == POLICIES
    assert s.seeds == [0, 1]
    assert s.table1 is None
    jobs = suite.expand(s)
    assert len(jobs) == 3 * 9 * 6 * 2
    assert len({j.key for j in jobs}) == len(jobs)
    # By name, too, as a built-in suite.
    assert "holdout" in suite.suite_names()
    assert len(suite.expand(suite.load_suite("holdout"))) == len(jobs)


def test_each_driver_is_a_variant_of_its_group() -> None:
    s = suite.load_suite(SUITE_FILE)
    for d in s.drivers:
        assert d.group in sim.DRIVER_GROUPS, d.name
        assert d.cls is None and d.params is not None
        # Named after its group, so that plan_assist gives it its group's level of
        # autonomy (assist.levels goes by the driver's name).
        assert d.name == d.group
        base = sim.driver_params(d.group)
        changed = {k for k in base if k != "name" and d.params[k] != base[k]}
        assert 1 <= len(changed) <= 2, (d.name, changed)
