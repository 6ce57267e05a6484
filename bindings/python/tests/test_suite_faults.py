"""The suite under faults (issue 20, item 1): a failing or hung Python driver is a row
with its error and the suite goes on; an interrupted suite keeps what it ran and
``--resume`` finishes it with the digest of an uninterrupted run."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from radhar import cli
from radhar.bench import journal, suite

#: Drivers that fail in every way the issue lists, and one that is merely slow.
DRIVERS_PY = """
import os
import time


class Raises:
    def __init__(self):
        self.n = 0

    def act(self, record):
        self.n += 1
        if self.n > 100:
            raise RuntimeError("boom after 100 ticks")
        return (0.5, 0.0)


class ReturnsNone:
    def act(self, record):
        return None


class ReturnsNan:
    def act(self, record):
        return (float("nan"), 0.0)


class OutOfRange:
    def act(self, record):
        return (5, 5)


class Picky:
    def __init__(self, gain):
        self.gain = gain

    def act(self, record):
        return (0.1, 0.0)


class Exits:
    def act(self, record):
        raise SystemExit(3)


class Dies:
    def act(self, record):
        os._exit(7)


class Sleeps:
    def act(self, record):
        time.sleep(3600)
        return (0.0, 0.0)


class Slow:
    def act(self, record):
        time.sleep(0.002)
        return (0.4, 0.02)
"""

#: driver name -> (class, args, error kind, words its message must hold)
FAILING = {
    "raises": ("Raises", {}, "exception", ["RuntimeError", "boom after 100 ticks"]),
    "none": ("ReturnsNone", {}, "bad_action", ["act returned None", "(forward, turn)"]),
    "nan": ("ReturnsNan", {}, "bad_action", ["act returned (nan, 0.0)", "finite and in [-1, 1]"]),
    "big": ("OutOfRange", {}, "bad_action", ["act returned (5.0, 5.0)", "finite and in [-1, 1]"]),
    "picky": ("Picky", {"nope": 1}, "exception", ["TypeError", "unexpected keyword argument 'nope'"]),
    "exits": ("Exits", {}, "exception", ["SystemExit", "called exit (3)"]),
    "dies": ("Dies", {}, "worker_died", ["worker process died", "exit code 7"]),
    "sleeps": ("Sleeps", {}, "timeout", ["wall-clock limit of 4 s", "killed"]),
}


def _suite_file(
    tmp_path: Path, drivers: list[str], extra: str = "", scenarios: str = "[docking]", seeds: int = 1
) -> Path:
    (tmp_path / "drivers.py").write_text(DRIVERS_PY)
    lines = []
    for d in drivers:
        if d in FAILING:
            cls, args, _, _ = FAILING[d]
            lines.append(f"  - {{name: {d}, class: 'drivers.py:{cls}', args: {json.dumps(args)}}}")
        elif d == "slow":
            lines.append("  - {name: slow, class: 'drivers.py:Slow'}")
        else:
            lines.append(f"  - {d}")
    path = tmp_path / "faults.yaml"
    path.write_text(
        textwrap.dedent(
            f"""\
            radhar_suite: 1
            name: faults
            scenarios: {scenarios}
            policies: [none]
            seeds: {seeds}
            """
        )
        + "drivers:\n"
        + "\n".join(lines)
        + "\n"
        + extra
    )
    return path


def test_failing_drivers_are_rows_with_their_errors_and_the_suite_goes_on(tmp_path: Path) -> None:
    s = suite.load_suite(_suite_file(tmp_path, ["expert", *FAILING], "episode_timeout: 4\n"))
    t0 = time.monotonic()
    res = suite.run_suite(s, workers=2)
    assert time.monotonic() - t0 < 60  # the sleeper was cut at 4 s, not waited for
    rows = {r["driver"]: r for r in res.doc["rows"]}
    assert list(rows) == ["expert", *FAILING]  # every episode, in the suite's order
    assert rows["expert"]["status"] != "error" and "error" not in rows["expert"]
    for name, (_, _, kind, words) in FAILING.items():
        r = rows[name]
        assert r["status"] == "error", name
        assert r["error_kind"] == kind, (name, r["error"])
        assert f"driver {name}, episode {r['key']}" in r["error"]
        for w in words:
            assert w in r["error"], (name, r["error"])
        assert "Some(" not in r["error"]  # no Rust debug text
        assert r["scenario"] == "docking" and r["policy"] == "none" and r["seed"] == 0
    # Counted, never dropped: in the rows, the failures, the summaries.
    assert res.doc["episodes"] == 1 + len(FAILING)
    assert res.doc["failed"] == len(FAILING)
    assert [f["driver"] for f in res.doc["failures"]] == list(FAILING)
    (by_policy,) = res.doc["summary"]["by_policy"]
    assert by_policy["runs"] == 1 + len(FAILING) and by_policy["errors"] == len(FAILING)
    assert by_policy["successes"] <= 1
    # The working episode is the one a suite without the failing drivers gives.
    alone = suite.run_suite(suite.load_suite(_suite_file(tmp_path, ["expert"])), workers=1)
    assert alone.doc["rows"][0] == rows["expert"]
    assert alone.doc["failed"] == 0 and alone.doc["summary"]["by_policy"][0]["errors"] == 0


def test_failures_show_in_the_written_results(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _suite_file(tmp_path, ["expert", "raises", "nan"])
    out = tmp_path / "out"
    assert cli.main(["bench", "--suite", str(path), "--out", str(out), "--quiet", "--workers", "1"]) == 0
    printed = capsys.readouterr().out
    assert "Episodes that failed (2 of 3" in printed and "2 episodes failed" in printed
    doc = json.loads((out / "suite.json").read_text())
    assert doc["failed"] == 2 and {f["driver"] for f in doc["failures"]} == {"raises", "nan"}
    html = (out / "report.html").read_text()
    assert "Episodes that failed: 2 of 3" in html and "boom after 100 ticks" in html
    csv_text = (out / "suite.csv").read_text()
    assert "boom after 100 ticks" in csv_text and ",error," in csv_text


def test_no_failure_same_digest_in_process_and_in_workers(tmp_path: Path) -> None:
    """The workers that can be killed change no number: the digest of the old path
    (one process, no limit) is the digest with a limit on two workers."""
    s = suite.load_suite(
        _suite_file(tmp_path, ["expert", "starter", "slow"], scenarios="[docking, elevator]")
    )
    plain = suite.run_suite(s, workers=1, episode_timeout=None)
    pooled = suite.run_suite(s, workers=2, episode_timeout=120)
    assert plain.doc["failed"] == 0 and pooled.doc["failed"] == 0
    assert pooled.doc["rows"] == plain.doc["rows"]
    assert pooled.doc["digest"] == plain.doc["digest"]
    assert all("error" not in r and "error_kind" not in r for r in plain.doc["rows"])


@pytest.mark.parametrize("value", ["nan", "inf", "0", "-3"])
def test_episode_timeout_must_be_positive_and_finite(
    tmp_path: Path, value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _suite_file(tmp_path, ["expert"])
    assert (
        cli.main(["bench", "--suite", str(path), "--out", str(tmp_path / "o"), "--episode-timeout", value])
        == 2
    )
    assert "--episode-timeout: a positive number of seconds" in capsys.readouterr().err
    bad = _suite_file(tmp_path, ["expert"], f"episode_timeout: {value if value != 'nan' else '.nan'}\n")
    with pytest.raises(
        suite.SuiteError, match=r"faults\.yaml: episode_timeout: the per-episode wall-clock limit"
    ):
        suite.load_suite(bad)


def test_the_cli_timeout_overrides_the_suite(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _suite_file(tmp_path, ["sleeps"])
    out = tmp_path / "o"
    args = ["bench", "--suite", str(path), "--out", str(out), "--quiet", "--no-report", "--json"]
    assert cli.main([*args, "--episode-timeout", "1.5"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["rows"][0]["error_kind"] == "timeout"
    assert "wall-clock limit of 1.5 s" in doc["rows"][0]["error"]
    assert doc["timing"]["episode_timeout_s"] == 1.5
    assert suite.load_suite(path).episode_timeout == suite.DEFAULT_EPISODE_TIMEOUT


# ------------------------------------------------------------------------------ resume


def _radhar() -> str:
    return str(Path(sys.executable).with_name("radhar"))


def _journal_rows(path: Path) -> int:
    try:
        return max(0, len(path.read_bytes().splitlines()) - 1)
    except FileNotFoundError:
        return 0


def _cut(tmp_path: Path, path: Path, out: Path, sig: int, after: int) -> subprocess.CompletedProcess[str]:
    """Runs the suite on one worker and sends `sig` once `after` episodes are in the journal."""
    proc = subprocess.Popen(
        [
            _radhar(),
            "bench",
            "--suite",
            str(path),
            "--out",
            str(out),
            "--quiet",
            "--no-report",
            "--workers",
            "1",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while _journal_rows(out / journal.JOURNAL_NAME) < after:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.02)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict]:
    """A suite of 8 episodes (a slow Python driver's and the core's) and its results,
    run without interruption: (suite file, results folder, suite.json)."""
    tmp_path = tmp_path_factory.mktemp("whole")
    path = _suite_file(tmp_path, ["expert", "slow"], seeds=4)
    whole = tmp_path / "whole"
    subprocess.run(
        [
            _radhar(),
            "bench",
            "--suite",
            str(path),
            "--out",
            str(whole),
            "--quiet",
            "--no-report",
            "--workers",
            "2",
        ],
        check=True,
        capture_output=True,
    )
    doc = json.loads((whole / "suite.json").read_text())
    assert doc["episodes"] == 8 and doc["failed"] == 0
    return path, whole, doc


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM, signal.SIGINT])
def test_an_interrupted_suite_keeps_what_it_ran_and_resumes_to_the_same_digest(
    tmp_path: Path, sig: int, uninterrupted: tuple[Path, Path, dict]
) -> None:
    path, whole, want = uninterrupted
    cut = tmp_path / "cut"
    done = _cut(tmp_path, path, cut, sig, after=2)
    assert done.returncode != 0
    if sig != signal.SIGKILL:  # Ctrl-C and SIGTERM say how to go on
        assert done.returncode == 130
        assert f"radhar bench --resume {cut}" in done.stderr
        assert "Traceback" not in done.stderr
    kept = _journal_rows(cut / journal.JOURNAL_NAME)
    assert 2 <= kept < 8
    assert not (cut / "suite.json").exists()

    res = subprocess.run(
        [_radhar(), "bench", "--resume", str(cut), "--quiet", "--no-report", "--json"],
        check=True,
        capture_output=True,
        text=True,
    )
    doc = json.loads(res.stdout)
    assert doc["timing"]["episodes_resumed"] == kept
    assert doc["episodes"] == 8
    assert doc["digest"] == want["digest"]
    assert doc["rows"] == want["rows"]
    assert _journal_rows(cut / journal.JOURNAL_NAME) == 8
    import numpy as np

    a, b = np.load(whole / "trajectories.npz"), np.load(cut / "trajectories.npz")
    assert sorted(a.files) == sorted(b.files)
    for k in a.files:
        assert np.array_equal(a[k], b[k])


def test_resume_refuses_another_suite_and_keeps_a_cut_last_line(tmp_path: Path) -> None:
    path = _suite_file(tmp_path, ["expert"], scenarios="[docking, elevator]")
    out = tmp_path / "o"
    s = suite.load_suite(path)
    first = suite.run_suite(s, workers=1, journal=out)
    jpath = out / journal.JOURNAL_NAME
    lines = jpath.read_bytes().splitlines(keepends=True)
    assert len(lines) == 3
    # Cut in the middle of the last episode's line, as SIGKILL or a power loss would.
    jpath.write_bytes(b"".join(lines[:2]) + lines[2][: len(lines[2]) // 2])
    again = suite.run_suite(s, workers=1, journal=out, resume=True)
    assert again.doc["timing"]["episodes_resumed"] == 1
    assert again.doc["digest"] == first.doc["digest"]
    # Nothing to run: the journal is whole.
    third = suite.run_suite(s, workers=1, journal=out, resume=True)
    assert third.doc["timing"]["episodes_resumed"] == 2 and third.doc["digest"] == first.doc["digest"]
    # Another suite's journal.
    s.seeds = [5]
    with pytest.raises(suite.SuiteError, match=r"episodes\.jsonl: written by another suite .*seeds differs"):
        suite.run_suite(s, workers=1, journal=out, resume=True)
    # Not a journal at all.
    jpath.write_text("hello\n")
    with pytest.raises(suite.SuiteError, match=r"episodes\.jsonl: line 1: not a radhar suite journal"):
        suite.run_suite(s, workers=1, journal=out, resume=True)


def test_resume_from_the_cli_takes_the_suite_from_the_journal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    assert cli.main(["bench", "--resume", str(empty)]) == 2
    assert "no journal here" in capsys.readouterr().err
    assert cli.main(["bench", "--resume", str(empty), "--suite", "quick"]) == 2
    assert "drop --suite" in capsys.readouterr().err
    # A fresh run into a folder that holds a journal needs --force.
    path = _suite_file(tmp_path, ["expert"])
    out = tmp_path / "o"
    out.mkdir()
    (out / journal.JOURNAL_NAME).write_text("{}\n")
    assert cli.main(["bench", "--suite", str(path), "--out", str(out), "--quiet"]) != 0
    assert "episodes.jsonl" in capsys.readouterr().err
    assert (out / journal.JOURNAL_NAME).read_text() == "{}\n"
