"""Output paths are checked before the work, and nothing is overwritten without --force."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from radhar import cli
from radhar.io.outputs import OutputError, check_file, check_folder


def test_check_file_refuses_what_cannot_be_written(tmp_path: Path) -> None:
    kept = tmp_path / "notes.csv"
    kept.write_text("mine\n")
    with pytest.raises(OutputError, match="exists already; --force") as e:
        check_file(kept)
    assert e.value.path == kept
    assert check_file(kept, force=True) == kept
    with pytest.raises(OutputError, match="does not exist"):
        check_file(tmp_path / "missing" / "m.json")
    with pytest.raises(OutputError, match="is a folder"):
        check_file(tmp_path)
    assert kept.read_text() == "mine\n", "a check writes nothing"


def test_check_folder_makes_the_folder_and_guards_its_results(tmp_path: Path) -> None:
    a_file = tmp_path / "passwd"
    a_file.write_text("root\n")
    with pytest.raises(OutputError, match="not a folder"):
        check_folder(a_file, ["suite.json"])
    made = check_folder(tmp_path / "a" / "b", ["suite.json"])
    assert made.is_dir()
    (made / "suite.json").write_text("{}")
    with pytest.raises(OutputError, match="suite.json already; --force"):
        check_folder(made, ["suite.csv", "suite.json"])
    assert check_folder(made, ["suite.json"], force=True) == made
    with pytest.raises(OutputError, match="cannot make"):
        check_folder(a_file / "under", ["x"])


def test_run_refuses_to_write_its_log_over_a_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from radhar import sim

    kept = tmp_path / "notes.csv"
    kept.write_text("mine\n")

    def no_episode(*a: object, **k: object) -> None:
        raise AssertionError("the episode ran before the output was checked")

    monkeypatch.setattr(sim, "run_episode", no_episode)
    assert cli.main(["run", "elevator", "--log", str(kept)]) == 2
    err = capsys.readouterr().err
    assert str(kept) in err and "--force" in err
    assert kept.read_text() == "mine\n"
    assert cli.main(["run", "elevator", "--log", str(tmp_path / "no" / "e.mcap")]) == 2
    assert "does not exist" in capsys.readouterr().err
    monkeypatch.undo()
    # With --force the episode runs and its log replaces the file.
    assert cli.main(["run", "elevator", "--log", str(kept), "--force", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"]
    assert kept.read_bytes().startswith(b"\x89MCAP"), "the log replaced the file"


def test_learn_checks_its_output_before_fitting(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from radhar import learn

    def no_fit(*a: object, **k: object) -> None:
        raise AssertionError("the fit ran before the output was checked")

    monkeypatch.setattr(learn, "fit", no_fit)
    cal = tmp_path / "cal.mcap"
    cal.write_bytes(b"not read")
    assert cli.main(["learn", str(cal), "--out", str(tmp_path / "missing" / "m.json")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_a_suite_checks_its_results_folder_before_the_episodes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from radhar.bench.suite import cli as suite_cli

    def no_run(*a: object, **k: object) -> None:
        raise AssertionError("the suite ran before its results folder was checked")

    # Where `radhar bench` looks run_suite up (radhar.bench.suite re-exports it).
    monkeypatch.setattr(suite_cli, "run_suite", no_run)
    a_file = tmp_path / "passwd"
    a_file.write_text("root\n")
    assert cli.main(["bench", "--suite", "quick", "--out", str(a_file), "--quiet"]) == 2
    assert "not a folder" in capsys.readouterr().err
    out = tmp_path / "res"
    out.mkdir()
    (out / "suite.json").write_text("{}")
    assert cli.main(["bench", "--suite", "quick", "--out", str(out), "--quiet"]) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "suite.json").read_text() == "{}"


def test_a_benchmark_keeps_its_results_unless_forced(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = [
        "bench",
        "tick",
        "--ticks",
        "100",
        "--scenario",
        "elevator",
        "--kernel",
        "portable",
        "--out",
        str(tmp_path),
    ]
    assert cli.main([*args, "--json"]) == 0
    first = (tmp_path / "tick.json").read_text()
    capsys.readouterr()
    assert cli.main(args) == 2
    assert "tick.json already" in capsys.readouterr().err
    assert (tmp_path / "tick.json").read_text() == first
    assert cli.main([*args, "--force", "--json"]) == 0
