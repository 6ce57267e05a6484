"""Errors point at the right place (issue 20, item 4): the file, the line and the field
the user must fix, for values the core refuses after parsing too."""

from __future__ import annotations

from pathlib import Path

import pytest
import radhar
from radhar import cli
from radhar.bench import suite
from radhar.io.episode_log import EpisodeLogError

DOCKING = Path(radhar.sim.SCENARIO_DIR) / "docking.yaml"


def test_a_bad_time_limit_is_reported_at_its_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "neg.yaml"
    path.write_text(DOCKING.read_text().replace("time_limit: 45", "time_limit: -5"))
    line = 1 + path.read_text().splitlines().index("time_limit: -5")
    assert line == 19
    assert cli.main(["scenario", "check", str(path)]) == 2
    assert f"neg.yaml: line {line}, field time_limit: -5 must be a positive" in capsys.readouterr().err


def test_an_unknown_policy_is_reported_under_its_field(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(
        "radhar_suite: 1\nname: s\nscenarios: [docking]\n"
        "drivers: [expert, {name: slow, group: starter, params: {reaction_time: 0.5}}]\n"
        "policies: [warp_drive]\n"
    )
    with pytest.raises(suite.SuiteError, match=r"s\.yaml: policies\[0\]: .*warp_drive"):
        suite.load_suite(path)


def _paths(tmp_path: Path, row: str) -> list[str]:
    paths = tmp_path / "p.csv"
    paths.write_text(f"v,omega,horizon\n0.5,0.1,4\n{row}\n")
    points = tmp_path / "pts.csv"
    points.write_text("x,y\n1,1\n")
    return ["collide", "--paths", str(paths), "--points", str(points)]


def test_a_huge_turn_rate_names_the_file_and_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(_paths(tmp_path, "0.5,1e300,4")) == 2
    err = capsys.readouterr().err
    assert "p.csv: line 3: path 1 needs more than 2^64 pose steps" in err
    assert "travels 3.20" in err and "e300 m" in err and len(err) < 400


@pytest.mark.parametrize(("row", "words"), [("1e308,0,4", "drives inf m"), ("0.5,0,1e9", "drives 5e+08 m")])
def test_a_far_path_is_blamed_not_the_resolution(
    tmp_path: Path, row: str, words: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(_paths(tmp_path, row)) == 2
    err = capsys.readouterr().err
    assert f"p.csv: line 3: path 1 {words} (|v| × horizon)" in err
    assert not err.startswith("radhar: error: --resolution")


def test_the_cli_keeps_the_episode_logs_topic_and_index() -> None:
    e = EpisodeLogError("drive.mcap", "field pose: not a list", topic="/radhar/tick", index=41)
    assert cli._os_message(e) == "drive.mcap: /radhar/tick message 41: field pose: not a list"
    assert cli._os_message(FileNotFoundError(2, "No such file or directory", "x.csv")) == (
        "x.csv: No such file or directory"
    )


def test_a_world_map_naming_a_text_file_does_not_echo_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    notes = tmp_path / "notes.txt"
    notes.write_text("SECRET line one and more words " * 100)
    path = tmp_path / "s.yaml"
    path.write_text(DOCKING.read_text().replace("  bounds: [-1.0, -2.5, 5.0, 2.5]", "  map: notes.txt"))
    assert cli.main(["scenario", "check", str(path)]) != 0
    err = capsys.readouterr().err
    assert "notes.txt: malformed YAML: the document is the string" in err
    # 3099: YAML drops the trailing space.
    assert "(3099 characters)" in err and err.count("SECRET") <= 2 and len(err) < 300
