"""Limits of the readers and the benchmarks' numbers (issue 20, item 5): each small
hostile input of the issue is refused quickly, by an error that names the limit and
the file, without a traceback."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import pytest
import radhar
from radhar import cli
from radhar.bench import suite
from radhar.io import InputError, limits, load_footprint

DOCKING = Path(radhar.sim.SCENARIO_DIR) / "docking.yaml"


def _quick(started: float, budget: float = 5.0) -> None:
    assert time.monotonic() - started < budget, "took longer than the limit should allow"


# ------------------------------------------------------------------------------- nesting


def test_a_footprint_nested_1000_deep_names_the_limit(tmp_path: Path) -> None:
    path = tmp_path / "deep.json"
    path.write_text('{"polygon": ' + "[" * 1000 + "]" * 1000 + "}")
    with pytest.raises(InputError, match=r"deep\.json: line 1, column 76: nested deeper than 64 levels"):
        load_footprint(path)
    # 64 levels is within the limit (and then a plain structural error).
    path.write_text('{"polygon": ' + "[" * 63 + "]" * 63 + "}")
    with pytest.raises(InputError) as e:
        load_footprint(path)
    assert "nested deeper" not in str(e.value)


def test_json_depth_skips_strings() -> None:
    limits.check_json_depth('{"a": "' + "[" * 500 + '"}')
    with pytest.raises(limits.LimitError, match="line 2, column 65: nested deeper than 64"):
        limits.check_json_depth("\n" + "[" * 65)


def _suite(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text("radhar_suite: 1\nname: s\nscenarios: [docking]\npolicies: [none]\n" + body)
    return path


def test_a_suite_config_nested_2000_deep_names_the_limit(tmp_path: Path) -> None:
    path = _suite(tmp_path, "drivers: [expert]\nconfig: " + "{a: " * 2000 + "1" + "}" * 2000 + "\n")
    with pytest.raises(suite.SuiteError, match=r"s\.yaml: line 6, column \d+: nested deeper than 64 levels"):
        suite.load_suite(path)
    # Block style too.
    deep = "".join("  " * k + f"k{k}:\n" for k in range(100)) + "  " * 100 + "v: 1\n"
    path = _suite(
        tmp_path, "drivers: [expert]\nconfig:\n" + "".join("  " + ln + "\n" for ln in deep.splitlines())
    )
    with pytest.raises(suite.SuiteError, match="nested deeper than 64 levels"):
        suite.load_suite(path)


def test_a_yaml_alias_bomb_in_driver_args_is_refused_at_once(tmp_path: Path) -> None:
    lol = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for k in "bcdefghi":
        prev = chr(ord(k) - 1)
        lol.append(f"{k}: &{k} [" + ",".join([f"*{prev}"] * 9) + "]")
    bomb = "drivers:\n  - {name: x, class: 'd.py:D', args: {" + ", ".join(lol) + "}}\n"
    (tmp_path / "d.py").write_text("class D:\n    def act(self, r):\n        return (0.0, 0.0)\n")
    path = _suite(tmp_path, bomb)
    assert path.stat().st_size < 1000
    started = time.monotonic()
    with pytest.raises(
        suite.SuiteError, match=r"s\.yaml: line \d+, column \d+: expands to more than 100000 values"
    ):
        suite.load_suite(path)
    _quick(started)
    # A few aliases that stay small are fine.
    path = _suite(tmp_path, "drivers: [expert]\nconfig: &c {}\nreport: {moments: []}\nmax_time: 5\n")
    assert suite.load_suite(path).max_time == 5


@pytest.mark.parametrize(
    ("body", "message"),
    [
        # Found by the fuzz test (suite YAML, seed 2012): each was a traceback.
        ("seeds: 1000000000\n", r"seeds: at least one seed and at most 10000"),
        ("seeds: 100000000000000000000000000000\n", r"seeds: at least one seed and at most 10000"),
        ("seeds: [0, 9223372036854775808]\n", r"seeds: seeds are distinct integers in \[0, 2\^63\)"),
        ("table1: {runs: 1000000000}\n", r"table1\.runs: a number of runs from 1 to 10000"),
        ("seeds: !!float runs\n", r"not valid YAML: a value its tag cannot hold"),
        ("scenarios: [" + "e" * 5000 + "]\n", r"scenarios\[0\]: unknown scenario"),
    ],
)
def test_a_suite_s_numbers_tags_and_names_are_refused_by_name(
    tmp_path: Path, body: str, message: str
) -> None:
    path = _suite(tmp_path, "drivers: [expert]\n" + body)
    started = time.monotonic()
    with pytest.raises(suite.SuiteError, match=message):
        suite.load_suite(path)
    _quick(started)


def test_a_map_yaml_nested_100000_deep_is_refused_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "deep.yaml"
    path.write_text("image: " + "[" * 100_000 + "]" * 100_000 + "\n")
    started = time.monotonic()
    assert cli.main(["map", "check", str(path)]) == 1
    _quick(started)
    err = capsys.readouterr().err
    assert "deep.yaml:1:72: malformed YAML: nested deeper than 64 levels" in err
    assert "Traceback" not in err


def test_a_map_yaml_alias_bomb_is_refused_at_once(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # The fuzz test's map case 3501 (seed 2012): the billion laughs, its lines repeated
    # so that the YAML reader's own repetition limit (relative to the document's size)
    # came only after 1.9 GiB and 5 s.
    lines = ["bomb0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"bomb{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 10) + "]" for k in range(1, 10)]
    path = tmp_path / "bomb.yaml"
    path.write_text("image: map.pgm\nresolution: 0.05\n" + "\n".join(lines * 100) + "\n")
    started = time.monotonic()
    assert cli.main(["map", "check", str(path)]) == 1
    _quick(started)
    err = capsys.readouterr().err
    assert "bomb.yaml:4:13: malformed YAML: an alias (`*name`)" in err
    assert "Traceback" not in err


def test_a_scenario_nested_deep_is_refused_at_once(tmp_path: Path) -> None:
    path = tmp_path / "deep.yaml"
    path.write_text(DOCKING.read_text().replace("time_limit: 45", "time_limit: " + "[" * 100_000))
    started = time.monotonic()
    with pytest.raises(ValueError, match=r"deep\.yaml: line \d+, field \.: column 77: nested deeper than 64"):
        radhar.Scenario.load(path)
    _quick(started)


def test_a_big_scenario_file_is_refused_before_parsing(tmp_path: Path) -> None:
    path = tmp_path / "big.yaml"
    path.write_text(DOCKING.read_text() + "#" * (16 << 20) + "\n")
    with pytest.raises(
        ValueError, match=r"big\.yaml: field \.: \d+ bytes; a scenario file holds at most 16777216"
    ):
        radhar.Scenario.load(path)


# ---------------------------------------------------------------------- counts and sizes


def test_a_footprint_of_30000_vertices_is_refused_at_once(tmp_path: Path) -> None:
    n = 30_000
    ring = [[0.5 * math.cos(2 * math.pi * k / n), 0.5 * math.sin(2 * math.pi * k / n)] for k in range(n)]
    path = tmp_path / "big.json"
    path.write_text(json.dumps({"polygon": ring}))
    started = time.monotonic()
    with pytest.raises(
        radhar.GeometryError,
        match=r"big\.json: line 1, column 13: polygon has 30000 vertices; give at most 4096",
    ):
        load_footprint(path)
    _quick(started)
    # At the limit the check is still quick (it compares every pair of edges).
    n = 4096
    ring = [[0.5 * math.cos(2 * math.pi * k / n), 0.5 * math.sin(2 * math.pi * k / n)] for k in range(n)]
    started = time.monotonic()
    assert len(radhar.Footprint([ring]).polygons[0]) == n
    _quick(started)


def test_people_per_scenario(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    people = "people:\n" + "".join(
        f"  - {{name: p{k}, waypoints: [[0.0, 0.0], [1.0, 1.0]], speed: 1.0}}\n" for k in range(1001)
    )
    path = tmp_path / "crowd.yaml"
    path.write_text(DOCKING.read_text() + people)
    assert cli.main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert "crowd.yaml: line 20, field people: 1001 people; a scenario has at most 1000" in err
    path.write_text(DOCKING.read_text() + "people:\n" + "".join(people.splitlines(keepends=True)[1:1001]))
    assert len(radhar.Scenario.load(path).to_dict()["people"]) == 1000


def test_paths_and_grid_cells_name_their_limits() -> None:
    rows = [[0.5, 0.0, 1.0]] * 65_536
    with pytest.raises(ValueError, match="65536 paths exceed the limit of 65535"):
        radhar.PathSet(rows)
    with pytest.raises(ValueError, match=str(1 << 28)):
        radhar.GridSpec.covering(0.0001, -10.0, -10.0, 10.0, 10.0)


# ------------------------------------------------------------------ the benchmarks' numbers


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["sim", "--seconds", "nan"], "argument --seconds: nan: give a finite number > 0"),
        (["sim", "--seconds", "inf"], "argument --seconds: inf: give a finite number > 0"),
        (["sim", "--seconds", "-1"], "argument --seconds: -1: give a finite number > 0"),
        (["sim", "--seconds", "1e9"], "argument --seconds: 1e9 s: at most 86400 s"),
        (["sim", "--repeats", "0"], "argument --repeats: 0: give 1 or more"),
        (["sim", "--tick-hz", "0"], "argument --tick-hz: 0: give a finite number > 0"),
        (["collision", "--repeats", "0"], "argument --repeats: 0: give 1 or more"),
        (["collision", "--builds", "0"], "argument --builds: 0: give 1 or more"),
        (["recognition", "--repeats", "0"], "argument --repeats: 0: give 1 or more"),
        (["tick", "--ticks", "-5"], "argument --ticks: -5: give 1 or more"),
    ],
)
def test_bench_numbers_are_finite_and_positive(
    args: list[str], words: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(["bench", *args]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
