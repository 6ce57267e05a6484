"""Tests of the ``radhar`` command line and of the input readers in ``radhar.io``."""

from __future__ import annotations

import json
import math
import os
import pickle
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import radhar
from radhar import cli
from radhar.io import (
    InputError,
    InputFileError,
    load_footprint,
    read_footprint_json,
    read_paths_csv,
    read_points_csv,
)

SQUARE = {"polygon": [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]}
PATHS = "v,omega,horizon\n1,0,4\n-1,0,4\n0.5,0,4\n0,1,4\n"
POINTS = "x,y\n2.5,0.0\n1000,1000\n"


def data_dir() -> Path:
    """The shared data folder: $RADHAR_DATA, else ../shared/data beside the repository."""
    env = os.environ.get("RADHAR_DATA")
    return Path(env) if env else Path(__file__).resolve().parents[3].parent / "shared" / "data"


def shared_maps() -> list[Path]:
    return sorted((data_dir() / "maps").rglob("*.yaml"))


def write(folder: Path, name: str, text: str) -> str:
    path = folder / name
    path.write_text(text)
    return str(path)


@pytest.fixture
def scene(tmp_path: Path) -> dict[str, str]:
    return {
        "paths": write(tmp_path, "paths.csv", PATHS),
        "footprint": write(tmp_path, "square.json", json.dumps(SQUARE)),
        "points": write(tmp_path, "points.csv", POINTS),
    }


def collide_args(scene: dict[str, str], *extra: str, resolution: str = "0.05") -> list[str]:
    return [
        "collide",
        "--paths",
        scene["paths"],
        "--footprint",
        scene["footprint"],
        "--points",
        scene["points"],
        "--resolution",
        resolution,
        *extra,
    ]


def run_error(capsys: pytest.CaptureFixture[str], argv: list[str], status: int = 2) -> str:
    """Runs ``main(argv)``, checks the exit status and that stderr is one error line; returns it."""
    assert cli.main(argv) == status
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("radhar: error: ")
    assert "Traceback" not in captured.err
    return lines[0]


# ----------------------------------------------------------------------------------- collide


def test_collide_json_matches_the_geometry(scene: dict[str, str], capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(collide_args(scene, "--json")) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == {"free_time", "free_length"}
    free_time, free_length = doc["free_time"], doc["free_length"]
    assert len(free_time) == len(free_length) == 4
    slack = 0.05 * math.sqrt(2) + 0.05  # one cell diagonal + one cell of travel
    # Straight ahead at 1 m/s: the front edge (x = 0.5) meets the cell of (2.5, 0) after 2 m.
    assert 2.0 - slack <= free_time[0] <= 2.0
    assert free_length[0] == pytest.approx(free_time[0], abs=1e-6)
    # Backwards, away from the obstacle: free for the whole horizon.
    assert free_time[1] == 4.0 and free_length[1] == 4.0
    # Ahead at 0.5 m/s: the same 2 m take 4 s, the horizon; the length is |v|·t.
    assert (2.0 - slack) / 0.5 <= free_time[2] <= 4.0
    assert free_length[2] == pytest.approx(0.5 * free_time[2], abs=1e-6)
    # Turning on the spot: the square sweeps a disc of radius 0.71 m, far from the point.
    assert free_time[3] == 4.0 and free_length[3] == 0.0


def test_collide_table_output(scene: dict[str, str], capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(collide_args(scene)) == 0
    out = capsys.readouterr().out
    assert "free_time [s]" in out and "free_length [m]" in out
    assert "1 occupied cell (1 off the grid)" in out
    rows = [line.split() for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert [r[0] for r in rows] == ["0", "1", "2", "3"]
    assert rows[1] == ["1", "-1.000", "0.000", "4.000", "4.000", "4.000"]


def test_collide_union_footprint_and_default_wheelchair(
    scene: dict[str, str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Two halves of the square give the same answer as the square.
    halves = {
        "polygons": [
            [[-0.5, -0.5], [0.0, -0.5], [0.0, 0.5], [-0.5, 0.5]],
            [[0.0, -0.5], [0.5, -0.5], [0.5, 0.5], [0.0, 0.5]],
        ]
    }
    assert cli.main(collide_args(scene, "--json")) == 0
    square = json.loads(capsys.readouterr().out)
    union = dict(scene, footprint=write(tmp_path, "halves.json", json.dumps(halves)))
    assert cli.main(collide_args(union, "--json")) == 0
    assert json.loads(capsys.readouterr().out) == square
    # Without --footprint: the default wheelchair, 0.30 m ahead of the axle.
    argv = ["collide", "--paths", scene["paths"], "--points", scene["points"], "--json"]
    assert cli.main(argv) == 0
    t = json.loads(capsys.readouterr().out)["free_time"][0]
    assert 2.2 - 0.02 * math.sqrt(2) - 0.02 <= t <= 2.2


def test_collide_without_points_is_free(
    scene: dict[str, str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    empty = dict(scene, points=write(tmp_path, "none.csv", "x,y\n"))
    assert cli.main(collide_args(empty, "--json")) == 0
    assert json.loads(capsys.readouterr().out)["free_time"] == [4.0] * 4


def test_grid_covers_every_reachable_cell() -> None:
    paths = np.array([[1.0, 0.0, 4.0], [-0.5, 1.0, 2.0]])
    spec = cli.grid_for(paths, radhar.Footprint.from_vertices(np.array(SQUARE["polygon"])), 0.05)
    xmin, ymin, xmax, ymax = spec.extent
    half = math.sqrt(0.5) + 4.0 + 0.05
    assert xmin <= -half and ymin <= -half and xmax >= half and ymax >= half


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "-inf", "abc", ""])
def test_bad_resolution(scene: dict[str, str], capsys: pytest.CaptureFixture[str], value: str) -> None:
    argv = collide_args(scene)[:-2] + [f"--resolution={value}"]
    assert "--resolution" in run_error(capsys, argv)


def test_grid_too_large(scene: dict[str, str], capsys: pytest.CaptureFixture[str]) -> None:
    line = run_error(capsys, collide_args(scene, resolution="1e-6"))
    assert "exceeds" in line and "cells" in line and "--resolution 1e-06 m" in line


# ------------------------------------------------------------------------------ bad inputs

# (which file, its contents, substrings the error must hold)
BAD_INPUTS = [
    ("paths", "", ["the file is empty", "v,omega,horizon"]),
    ("paths", "\n\n", ["the file is empty"]),
    ("paths", "1,0,4\n", ["line 1", "no header", "v,omega,horizon"]),
    ("paths", "v,w,horizon\n1,0,4\n", ["line 1", "expected the columns v,omega,horizon", "missing omega"]),
    ("paths", "v,omega,horizon\n", ["no paths"]),
    ("paths", "v,omega,horizon\n1,0,4\n1,0\n", ["line 3", "2 fields, expected 3"]),
    ("paths", "v,omega,horizon\n1,0,4,5\n", ["line 2", "4 fields, expected 3"]),
    ("paths", "v,omega,horizon\n1,left,4\n", ["line 2, field omega", "'left' is not a number"]),
    ("paths", "v,omega,horizon\n1,,4\n", ["line 2, field omega", "empty"]),
    ("paths", "v,omega,horizon\nnan,0,4\n", ["line 2, field v", "not finite"]),
    ("paths", "v,omega,horizon\n1,0,inf\n", ["line 2, field horizon", "not finite"]),
    ("paths", "v,omega,horizon\n1,0,4\n\n1,0,0\n", ["line 4, field horizon: must be > 0"]),
    ("paths", "v,omega,horizon\n1,0,-2\n", ["line 2, field horizon: must be > 0"]),
    ("paths", b"v,omega,horizon\n1,0,4\n\xff\xfe\n", ["line 3", "not UTF-8"]),
    ("points", "", ["the file is empty", "x,y"]),
    ("points", "x,z\n1,2\n", ["line 1", "expected the columns x,y"]),
    ("points", "x,y\n1,2\n3,4,5\n", ["line 3", "3 fields, expected 2"]),
    ("points", "x,y\n1,2\n3,four\n", ["line 3, field y", "'four' is not a number"]),
    ("points", "x,y\n# a comment\n-inf,2\n", ["line 3, field x", "not finite"]),
    ("footprint", "", ["the file is empty", "polygon"]),
    ("footprint", '{"polygon": [[0, 0], [1, 0],\n  [1, 1]', ["line 2, column 9", "malformed JSON"]),
    ("footprint", '{"polygon": [[0, 0], [1, 0]]}', ["line 1, column 13, polygon", "at least 3"]),
    ("footprint", '{"polygon":\n [[0, 0], [1, 0], [1, "a"]]}', ["line 2, column 23, vertex 2, field y"]),
    ("footprint", '{"polygon": [[0, 0], [1, 0], [1, NaN]]}', ["vertex 2, field y", "NaN is not finite"]),
    ("footprint", '{"polygon": [[0, 0], [1, 0], [1e999, 1]]}', ["vertex 2, field x", "not finite"]),
    ("footprint", '{"polygon": [[0, 0], [1, 0], [1, 1, 1]]}', ["vertex 2", "a list of 3 values"]),
    (
        "footprint",
        '{"polygons": [[[0, 0], [1, 0], [1, 1]],\n [[0, 0], true, [1, 1]]]}',
        ["polygon 1, vertex 1"],
    ),
    ("footprint", '{"polygons": []}', ["polygons", "at least one"]),
    ("footprint", '{"polygn": [[0, 0], [1, 0], [1, 1]]}', ["unexpected key 'polygn'"]),
    ("footprint", "[[0, 0], [1, 0], [1, 1]]", ["the file holds a list", '{"polygon"']),
    (
        "footprint",
        '{"polygon": [[0, 0], [2, 2], [2, 0], [0, 2.5]]}',
        ["line 1, column 13", "self-intersecting"],
    ),
    ("footprint", '{"polygon": [[0, 0], [1, 0], [2, 0]]}', ["degenerate"]),
]


@pytest.mark.parametrize(("which", "text", "expected"), BAD_INPUTS)
def test_malformed_input(
    scene: dict[str, str],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    which: str,
    text: str | bytes,
    expected: list[str],
) -> None:
    bad = tmp_path / f"bad-{which}.txt"
    if isinstance(text, bytes):
        bad.write_bytes(text)
    else:
        bad.write_text(text)
    line = run_error(capsys, collide_args(dict(scene, **{which: str(bad)})))
    assert f"radhar: error: {bad}" in line
    for part in expected:
        assert part in line


@pytest.mark.parametrize("which", ["paths", "footprint", "points"])
def test_missing_or_unreadable_file(
    scene: dict[str, str], tmp_path: Path, capsys: pytest.CaptureFixture[str], which: str
) -> None:
    missing = str(tmp_path / "nope")
    assert run_error(capsys, collide_args(dict(scene, **{which: missing}))) == (
        f"radhar: error: {missing}: no such file"
    )
    assert "is a folder" in run_error(capsys, collide_args(dict(scene, **{which: str(tmp_path)})))


def test_core_path_error_names_the_line(
    scene: dict[str, str], tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def refuse(rows: np.ndarray) -> None:
        raise radhar.PathError("path 1: v = 9 m/s is too fast")

    monkeypatch.setattr(radhar, "PathSet", refuse)
    line = run_error(capsys, collide_args(scene))
    assert line == f"radhar: error: {scene['paths']}: line 3: v = 9 m/s is too fast"


# --------------------------------------------------------------------------------- readers


def test_readers(tmp_path: Path) -> None:
    paths = read_paths_csv(write(tmp_path, "p.csv", " Horizon , v,OMEGA\n# comment\n4, 1, 0\n\n2,-1,0.5\n"))
    assert paths.dtype == np.float64 and paths.shape == (2, 3)
    np.testing.assert_array_equal(paths, [[1.0, 0.0, 4.0], [-1.0, 0.5, 2.0]])
    assert read_points_csv(write(tmp_path, "q.csv", "x,y\n")).shape == (0, 2)
    points = read_points_csv(write(tmp_path, "q.csv", "x,y\r\n1.5,-2\r\n"))
    np.testing.assert_array_equal(points, [[1.5, -2.0]])
    polygons = read_footprint_json(write(tmp_path, "f.json", json.dumps(SQUARE)))
    assert len(polygons) == 1 and polygons[0].shape == (4, 2) and polygons[0].dtype == np.float64
    assert isinstance(load_footprint(write(tmp_path, "f.json", json.dumps(SQUARE))), radhar.Footprint)


def test_input_error_design(tmp_path: Path) -> None:
    with pytest.raises(InputError) as info:
        read_paths_csv(write(tmp_path, "p.csv", "v,omega,horizon\n1,0,4\n1,0,0\n"))
    e = info.value
    assert isinstance(e, ValueError) and not isinstance(e, OSError)
    assert (e.file, e.line, e.column, e.where) == (str(tmp_path / "p.csv"), 3, None, "field horizon")
    assert str(pickle.loads(pickle.dumps(e))) == str(e)
    with pytest.raises(InputFileError) as missing:
        read_points_csv(tmp_path / "nope.csv")
    assert isinstance(missing.value, InputError) and isinstance(missing.value, OSError)
    assert missing.value.filename == str(tmp_path / "nope.csv") and missing.value.errno is not None
    with pytest.raises(
        radhar.GeometryError, match=r"f\.json: line 1, column 13: polygon is self-intersecting"
    ):
        load_footprint(write(tmp_path, "f.json", '{"polygon": [[0, 0], [2, 2], [2, 0], [0, 2.5]]}'))


# -------------------------------------------------------------------------------- map check


@pytest.mark.skipif(not shared_maps(), reason="no shared maps (set RADHAR_DATA)")
@pytest.mark.parametrize("as_json", [False, True], ids=["text", "json"])
def test_map_check_shared_maps(capsys: pytest.CaptureFixture[str], as_json: bool) -> None:
    for yaml in shared_maps():
        assert cli.main(["map", "check", str(yaml), *(["--json"] if as_json else [])]) == 0, yaml
        out = capsys.readouterr().out
        width, height = pgm_size(yaml)
        if not as_json:
            assert f"{width} x {height} cells" in out and "occupied" in out and "unknown" in out
            continue
        doc = json.loads(out)
        assert (doc["width"], doc["height"]) == (width, height)
        assert doc["source"] == str(yaml) and doc["resolution"] > 0 and len(doc["origin"]) == 3
        assert doc["size_m"][0] == pytest.approx(width * doc["resolution"], abs=1e-6)
        fractions = [doc[f"{k}_fraction"] for k in ("occupied", "free", "unknown")]
        assert all(0 <= f <= 1 for f in fractions) and sum(fractions) <= 1 + 1e-5


def pgm_size(yaml: Path) -> tuple[int, int]:
    """Width and height from the header of the PGM the YAML names (read independently of the core)."""
    image = next(
        line.split(":", 1)[1].strip() for line in yaml.read_text().splitlines() if line.startswith("image")
    )
    tokens: list[bytes] = []
    for line in (yaml.parent / image).read_bytes().split(b"\n"):
        tokens += line.split(b"#")[0].split()
        if len(tokens) >= 3:
            return int(tokens[1]), int(tokens[2])
    raise AssertionError(f"{image}: no PGM header")


def map_yaml(folder: Path, name: str, **fields: object) -> str:
    doc = {"image": "ok.pgm", "resolution": 0.05, "origin": "[1.0, -2.0, 0.5]", "negate": 0}
    doc.update({"occupied_thresh": 0.65, "free_thresh": 0.196}, **fields)
    return write(folder, name, "".join(f"{k}: {v}\n" for k, v in doc.items()))


def test_map_check_small_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # 4 × 3 pixels: per row free, occupied, unknown, free.
    (tmp_path / "ok.pgm").write_bytes(b"P5\n4 3\n255\n" + bytes([254, 0, 205, 254] * 3))
    yaml = map_yaml(tmp_path, "ok.yaml")
    assert cli.main(["map", "check", yaml, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert (doc["width"], doc["height"], doc["resolution"]) == (4, 3, 0.05)
    assert doc["origin"] == {"x": 1.0, "y": -2.0, "yaw": 0.5}
    assert doc["size_m"] == [0.2, 0.15] and doc.get("mode", "trinary") == "trinary"
    assert (doc["occupied_fraction"], doc["free_fraction"], doc["unknown_fraction"]) == (0.25, 0.5, 0.25)
    assert cli.main(["map", "check", yaml]) == 0
    out = capsys.readouterr().out
    assert "4 x 3 cells, 0.20 m x 0.15 m" in out and "x 1.000 m, y -2.000 m, yaw 0.500 rad" in out


@pytest.mark.parametrize(
    ("fields", "image", "expected"),
    [
        ({"image": "missing.pgm"}, None, "missing.pgm"),
        ({"occupied_thresh": 1.5}, None, "occupied_thresh"),
        ({"free_thresh": 0.9}, None, "free_thresh"),
        ({"image": "cut.pgm"}, b"P5\n4 3\n255\n\x00\x00\x00", "truncated"),
        ({"mode": "weird"}, None, "mode"),
    ],
    ids=["missing-image", "bad-occupied-thresh", "free-above-occupied", "truncated-pgm", "bad-mode"],
)
def test_map_check_broken_maps(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    fields: dict[str, object],
    image: bytes | None,
    expected: str,
) -> None:
    (tmp_path / "ok.pgm").write_bytes(b"P5\n4 3\n255\n" + bytes(12))
    if image is not None:
        (tmp_path / str(fields["image"])).write_bytes(image)
    yaml = map_yaml(tmp_path, "broken.yaml", **fields)
    line = run_error(capsys, ["map", "check", yaml], status=1)
    assert str(tmp_path) in line and expected in line


def test_map_check_missing_yaml(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert str(tmp_path / "nope.yaml") in run_error(
        capsys, ["map", "check", str(tmp_path / "nope.yaml")], status=1
    )


# ------------------------------------------------------------------------------ the command


def test_version_and_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"radhar {radhar.__version__}"
    assert cli.main(["collide", "--help"]) == 0
    assert "--resolution" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        ([], "give a command: collide, map, scenario, run, log, learn, bench, drive, ros"),
        (["map"], "give a command: check"),
        (["bench", "--suite", "nope"], "nope"),
        (["fly"], "invalid choice"),
        (["collide", "--points", "p.csv"], "--paths"),
        (
            ["map", "check", "m.yaml", "--bogus"],
            "unrecognized arguments: --bogus (see 'radhar map check --help')",
        ),
    ],
)
def test_usage_errors(capsys: pytest.CaptureFixture[str], argv: list[str], expected: str) -> None:
    assert expected in run_error(capsys, argv)


def test_keyboard_interrupt_is_quiet(
    scene: dict[str, str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupt(path: str) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "read_points_csv", interrupt)
    assert cli.main(collide_args(scene)) == 130
    assert capsys.readouterr().err == ""


def test_bench_collision_dispatch(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[object] = []
    fake = types.ModuleType("radhar.bench.collision")
    fake.add_arguments = lambda p: p.add_argument("--repeats", type=int, default=1)  # type: ignore[attr-defined]
    fake.main = lambda args: seen.append(args.repeats) or 7  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "radhar.bench.collision", fake)
    assert cli.main(["bench", "collision", "--repeats", "5"]) == 7
    assert seen == [5]
    assert "unrecognized arguments: --bogus" in run_error(capsys, ["bench", "collision", "--bogus"])


def test_bench_collision_not_installed(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "radhar.bench.collision", None)  # makes the import fail
    assert (
        run_error(capsys, ["bench", "collision"]) == "radhar: error: the collision benchmark is not installed"
    )


# ------------------------------------------------------------------- the installed script

SCRIPT = Path(sys.executable).with_name("radhar")


@pytest.mark.skipif(not SCRIPT.exists(), reason="the radhar script is not installed beside this Python")
def test_installed_script(scene: dict[str, str], tmp_path: Path) -> None:
    ok = subprocess.run(
        [str(SCRIPT), *collide_args(scene, "--json")], check=False, capture_output=True, text=True, timeout=60
    )
    assert ok.returncode == 0, ok.stderr
    assert len(json.loads(ok.stdout)["free_time"]) == 4
    bad_paths = write(tmp_path, "bad.csv", "v,omega,horizon\n1,0,4\n1,0,0\n")
    for argv, status in [
        (collide_args(dict(scene, paths=bad_paths)), 2),
        (collide_args(scene, resolution="nan"), 2),
        (["map", "check", str(tmp_path / "nope.yaml")], 1),
    ]:
        run = subprocess.run([str(SCRIPT), *argv], check=False, capture_output=True, text=True, timeout=60)
        assert run.returncode == status, run.stderr
        assert run.stdout == "" and "Traceback" not in run.stderr
        assert run.stderr.count("\n") == 1 and run.stderr.startswith("radhar: error: ")
