"""radhar.Assistance: the core's assistance pipeline on data of one's own."""

from __future__ import annotations

import math

import numpy as np
import pytest
import radhar

BEAMS = 181
FOV = math.radians(180.0)
INC = FOV / (BEAMS - 1)


@pytest.fixture(scope="module")
def table() -> radhar.CollisionTable:
    return radhar.CollisionTable.build(
        radhar.PathSet.paper_200(), [radhar.Footprint.wheelchair()], radhar.GridSpec.paper()
    )


def wall_scan(t: float, distance: float) -> dict[str, object]:
    """A forward scanner at the robot origin seeing a wall `distance` m ahead."""
    angles = -FOV / 2 + INC * np.arange(BEAMS)
    with np.errstate(divide="ignore"):
        ranges = np.where(np.cos(angles) > 0.05, distance / np.cos(angles), np.inf)
    ranges[ranges > 5.6] = np.inf
    return {"t": t, "ranges": ranges, "angle_min": -FOV / 2, "increment": INC, "range_max": 5.6}


def empty_scan(t: float) -> dict[str, object]:
    return {
        "t": t,
        "ranges": np.full(BEAMS, np.inf),
        "angle_min": -FOV / 2,
        "increment": INC,
        "range_max": 5.6,
    }


def test_a_free_command_passes_and_a_wall_ahead_slows_or_stops_it(table: radhar.CollisionTable) -> None:
    a = radhar.Assistance(table)
    out = a.update(0.0, (0.0, 0.0, 0.0), (0.5, 0.0), [empty_scan(0.0)])
    assert out["status"] == "assisting"
    assert out["command"][0] == pytest.approx(0.5, abs=1e-6)
    assert out["free_time"].shape == (len(table),) and out["free_time"].dtype == np.float32
    assert out["limit"] == "free"
    a.reset()
    out = a.update(0.0, (0.0, 0.0, 0.0), (1.0, 0.0), [wall_scan(0.0, 0.5)])
    assert out["status"] == "assisting"
    assert out["limit"] in {"slowed", "blocked", "deflected"}
    assert out["command"][0] < 0.6, out
    lim = radhar.SafetyLimiter()
    free = out["free_time"]
    if out["command"][0] > 0:
        # The chosen curve keeps its stopping distance free.
        ok = [
            p
            for k, p in enumerate(table.paths.array)
            if p[0] > 0
            and abs(p[1] / p[0] - out["command"][1] / out["command"][0]) < 1e-6
            and p[0] * free[k] >= lim.stopping_distance(out["command"][0]) - 1e-6
        ]
        assert ok


def test_the_memory_keeps_a_wall_the_scanner_no_longer_returns(table: radhar.CollisionTable) -> None:
    a = radhar.Assistance(table)
    a.update(0.0, (0.0, 0.0, 0.0), (0.0, 0.0), [wall_scan(0.0, 0.8)])
    assert a.remembered() == 0
    out = a.update(0.1, (0.0, 0.0, 0.0), (1.0, 0.0), [empty_scan(0.1)])
    assert a.remembered() > 50
    assert out["command"][0] < 0.95, "the remembered wall still slows the chair"
    off = radhar.Assistance(table, {"memory": {"seconds": 0.0}})
    off.update(0.0, (0.0, 0.0, 0.0), (0.0, 0.0), [wall_scan(0.0, 0.8)])
    out = off.update(0.1, (0.0, 0.0, 0.0), (1.0, 0.0), [empty_scan(0.1)])
    assert off.remembered() == 0 and out["command"][0] == pytest.approx(1.0)


def test_bad_input_brakes_with_a_named_error(table: radhar.CollisionTable) -> None:
    a = radhar.Assistance(table)
    scan = wall_scan(0.0, 2.0)
    scan["ranges"] = np.array(scan["ranges"])  # type: ignore[arg-type]
    scan["ranges"][7] = np.nan  # type: ignore[index]
    out = a.update(0.0, (0.0, 0.0, 0.0), (0.5, 0.0), [scan])
    assert out["status"] == "invalid_input" and out["command"] == (0.0, 0.0)
    assert "range 7" in out["error"]
    out = a.update(1.0, (0.0, 0.0, 0.0), (0.5, 0.0), [empty_scan(1.0)])
    assert out["status"] == "assisting"
    out = a.update(0.5, (0.0, 0.0, 0.0), (0.5, 0.0), [empty_scan(0.5)])
    assert out["status"] == "invalid_input" and "backwards" in out["error"]
    out = a.update(2.0, (math.nan, 0.0, 0.0), (0.5, 0.0), [empty_scan(2.0)])
    assert out["status"] == "invalid_input" and "odometry" in out["error"]
    out = a.update(2.0, (0.0, 0.0, 0.0), (1.5, 0.0), [empty_scan(2.0)])
    assert out["status"] == "invalid_input" and "joystick" in out["error"]
    # Scans older than stale_after (0.5 s): it brakes and says why.
    out = a.update(3.0, (0.0, 0.0, 0.0), (0.5, 0.0), [empty_scan(2.0)])
    assert out["status"] == "braking" and out["command"] == (0.0, 0.0)
    assert out["why"] == "stale perception"
    with pytest.raises(radhar.AssistError, match="wings"):
        a.update(4.0, (0.0, 0.0, 0.0), (0.5, 0.0), [{**empty_scan(4.0), "wings": 1}])
    with pytest.raises(radhar.AssistError, match="increment"):
        a.update(
            4.0,
            (0.0, 0.0, 0.0),
            (0.5, 0.0),
            [{"t": 4.0, "ranges": [1.0], "angle_min": 0.0, "range_max": 5.0}],
        )
    with pytest.raises(radhar.ConfigError, match="reach"):
        radhar.Assistance(table, {"deflection": {"reach": -1}})
    with pytest.raises(radhar.ConfigError, match="bogus"):
        radhar.Assistance(table, {"bogus": 1})
