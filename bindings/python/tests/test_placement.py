"""radhar scenario check refuses a start or a goal where the chair's footprint overlaps
the world (issue 20, item 7), naming the pose and what it overlaps."""

from __future__ import annotations

from pathlib import Path

import pytest
from radhar import cli, sim

DOORWAY = (sim.SCENARIO_DIR / "doorway.yaml").read_text()
HOLDOUT = sorted((sim.SCENARIO_DIR / "holdout").glob("*.yaml"))


def _doorway(tmp_path: Path, old: str, new: str, name: str = "s.yaml") -> Path:
    assert old in DOORWAY
    path = tmp_path / name
    path.write_text(DOORWAY.replace(old, new))
    return path


def _check(path: Path | str, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = cli.main(["scenario", "check", str(path)])
    return code, capsys.readouterr().err


def test_a_start_inside_a_wall_is_refused_and_would_collide_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _doorway(tmp_path, "start: [0.0, -1.0, 0.3]", "start: [3.0, 1.2, 0.0]")
    res = sim.run_episode(str(path), driver="expert", seed=0)  # the reproduction
    assert res["status"] == "collided" and res["metrics"]["first_collision"] == pytest.approx(0.01)
    code, err = _check(path, capsys)
    assert code == 2
    assert err.startswith(f"radhar: error: {path}: start (field start, at 3, 1.2, 0): ")
    assert "footprint overlaps wall 'wall left of door'" in err and "cupboard" not in err


@pytest.mark.parametrize(
    ("old", "new", "pose", "what"),
    [
        (
            "pose: [5.5, 0.3, 0.0]",
            "pose: [1.2, 1.9, 0.0]",
            "goal 'next room' (field goals[0].pose",
            "box 'cupboard'",
        ),
        ("start: [0.0, -1.0, 0.3]", "start: [5.0, -1.2, 1.0]", "start (field start", "circle 'plant'"),
        ("start: [0.0, -1.0, 0.3]", "start: [-1.3, 0.0, 0.0]", "start (field start", "outside world.bounds"),
        (
            "start: [0.0, -1.0, 0.3]",
            "start: [2.75, -0.3, 0.0]",
            "start (field start",
            "wall 'wall right of door'",
        ),
    ],
)
def test_what_a_pose_overlaps_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str, pose: str, what: str
) -> None:
    code, err = _check(_doorway(tmp_path, old, new), capsys)
    assert code == 2 and pose in err and what in err, err


def test_a_polygon_and_two_poses_at_once(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = DOORWAY.replace(
        "  circles:\n",
        "  polygons:\n    - {name: ramp, points: [[-1.0, 1.0], [0.5, 1.0], [0.5, 2.0], [0.0, 1.5], [-1.0, 2.0]]}\n"
        "  circles:\n",
    ).replace("start: [0.0, -1.0, 0.3]", "start: [-0.3, 1.3, 0.0]")
    text = text.replace("time_limit: 45", "time_limit: 45\n").replace(
        "  - {name: next room,", "  - {pose: [-0.5, 1.2, 0.0]}\n  - {name: next room,"
    )
    path = tmp_path / "poly.yaml"
    path.write_text(text)
    code, err = _check(path, capsys)
    assert code == 2 and "start (field start" in err and "goal 'goal 0' (field goals[0].pose" in err
    assert err.count("polygon 'ramp'") == 2 and "next room" not in err, err


def test_a_start_on_the_map_names_the_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # A 4 m x 4 m map at 0.05 m, free but for a 1 m block of occupied cells at x, y in [1, 2].
    w = h = 80
    pixels = bytearray([254] * (w * h))
    for row in range(h):
        y = (h - 1 - row) * 0.05  # image row 0 is the top (largest y)
        for col in range(w):
            if 1.0 <= col * 0.05 < 2.0 and 1.0 <= y < 2.0:
                pixels[row * w + col] = 0
    (tmp_path / "m.pgm").write_bytes(b"P5\n%d %d\n255\n" % (w, h) + bytes(pixels))
    (tmp_path / "m.yaml").write_text(
        "image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    scen = (
        "radhar_scenario: 1\nname: mapped\ndescription: on a map\nworld:\n  map: m.yaml\n"
        "start: [{}, {}, 0.0]\ngoals:\n  - {{name: far corner, pose: [3.3, 3.3, 0.0], tolerance: [0.3, 3.1416]}}\n"
        "time_limit: 30\n"
    )
    bad = tmp_path / "bad.yaml"
    bad.write_text(scen.format(1.5, 1.5))
    code, err = _check(bad, capsys)
    assert code == 2 and f"the map {tmp_path / 'm.yaml'}" in err, err
    good = tmp_path / "good.yaml"
    good.write_text(scen.format(0.8, 3.0))
    assert _check(good, capsys) == (0, "")


@pytest.mark.parametrize("scenario", [*sim.scenario_names(), *map(str, HOLDOUT)])
def test_every_built_in_and_holdout_scenario_passes(
    scenario: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert len(HOLDOUT) >= 3
    assert cli.main(["scenario", "check", scenario, "--json"]) == 0, capsys.readouterr().err
