"""A signal map between the driver's hand and the joystick (issue 21, points 4 and 6):
the parameters cross into the core and are checked; a driver who adapts to a rotated
stick gets through the doorway where one who does not hits the post; the suite of
distorted drivers holds what its comments say."""

from __future__ import annotations

import math

import pytest
import radhar
from radhar import sim
from radhar.bench import suite

ROTATED = {"signal_rotation": math.radians(10.0)}


@pytest.fixture(scope="module")
def table() -> radhar.CollisionTable:
    return sim.default_table()


def test_the_default_map_is_the_identity_and_the_learning_on() -> None:
    d = sim.driver_params("expert")
    assert d["signal_offset"] == [0.0, 0.0] and d["signal_gain"] == [1.0, 1.0]
    assert d["signal_rotation"] == 0.0 and d["signal_dead_zone"] == 0.0 and d["signal_step"] == 0.0
    assert d["adapts"] is True and d["adaptation_time"] == 1.0


@pytest.mark.parametrize(
    ("params", "path"),
    [
        ({"signal_dead_zone": 0.95}, "driver.signal_dead_zone"),
        ({"signal_gain": [1.0, math.nan]}, "driver.signal_gain[1]"),
        ({"signal_offset": [-1.5, 0.0]}, "driver.signal_offset[0]"),
        ({"signal_rotation": 4.0}, "driver.signal_rotation"),
        ({"adaptation_time": 0.0}, "driver.adaptation_time"),
    ],
)
def test_a_bad_signal_map_is_refused_by_path(params: dict, path: str, table: radhar.CollisionTable) -> None:
    with pytest.raises(radhar.ConfigError) as info:
        sim.make_episode("doorway", driver=params, table=table)
    assert info.value.path == path


def test_a_rotated_stick_needs_a_driver_who_adapts(table: radhar.CollisionTable) -> None:
    fixed = sim.run_episode("doorway", driver={**ROTATED, "adapts": False}, table=table)
    adapting = sim.run_episode("doorway", driver=ROTATED, table=table)
    assert not fixed["metrics"]["success"] and fixed["metrics"]["collisions"] > 0
    assert adapting["metrics"]["success"] and adapting["metrics"]["collisions"] == 0
    # The joystick signal is the map of the hand's deflection: rotated by 10°.
    ep = sim.make_episode("doorway", driver={**ROTATED, "adapts": False}, table=table)
    c, s = math.cos(ROTATED["signal_rotation"]), math.sin(ROTATED["signal_rotation"])
    for _ in range(100):
        rec = ep.step()
    aim, joy = rec["aim"], rec["joystick"]
    assert aim[0] > 0.3
    assert list(joy) == pytest.approx([c * aim[0] - s * aim[1], s * aim[0] + c * aim[1]], abs=1e-12)


def test_the_signal_maps_suite_drives_distorted_drivers_adapting_and_not() -> None:
    s = suite.load_suite("signal_maps")
    assert "signal_maps" not in {d.name for d in suite.load_suite("default").drivers}
    names = [d.name for d in s.drivers]
    assert len(names) == 6
    for d in s.drivers:
        p = d.params
        assert p is not None
        distorted = (
            p["signal_rotation"] != 0.0
            or p["signal_gain"] != [1.0, 1.0]
            or p["signal_offset"] != [0.0, 0.0]
            or p["signal_step"] != 0.0
        )
        assert distorted, d.name
        assert p["adapts"] is (not d.name.endswith("_fixed")), d.name
    assert [p.name for p in s.policies] == ["none", "safety_limiter"]
