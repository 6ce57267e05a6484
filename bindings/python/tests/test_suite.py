"""The benchmark suite (radhar.bench.suite): definition, errors, repeatability across
worker counts and engines (a local Ray cluster), Table I, results files and the CLI."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from radhar import cli, sim
from radhar.bench import suite

#: A Python driver for the suite: full ahead with a slight left turn.
DRIVER_PY = """
class Ahead:
    def __init__(self, speed=0.6):
        self.speed = speed
        self.seed = None

    def reset(self, seed):
        self.seed = seed

    def act(self, record):
        return (self.speed, 0.05)


if __name__ == "__main__":
    raise SystemExit("imported as a script: the suite must not run this")
"""


def _has_policy(name: str) -> bool:
    try:
        sim.make_episode("docking", config={"policy": name})
    except ValueError:
        return False
    return True


def _write(path: Path, text: str) -> Path:
    path.write_text(textwrap.dedent(text))
    return path


def _tiny(tmp_path: Path, extra: str = "") -> Path:
    """Two short scenarios, two drivers, two policies, one seed: 8 episodes."""
    return _write(
        tmp_path / "tiny.yaml",
        """\
        radhar_suite: 1
        name: tiny
        scenarios: [elevator, docking]
        drivers: [expert, {name: slow, group: starter, params: {reaction_time: 0.5}}]
        policies: [none, {name: limiter, config: {policy: safety_limiter}}]
        seeds: 1
        """
        + textwrap.dedent(extra),
    )


# ------------------------------------------------------------------------------ definition


def test_builtin_suites_are_listed_and_the_default_covers_everything() -> None:
    assert {"default", "elevator", "quick"} <= set(suite.suite_names())
    if not (_has_policy("haptic") and _has_policy("visual")):
        pytest.skip("this build of the core has no haptic/visual policies yet")
    s = suite.load_suite("default")
    assert [sc.name for sc in s.scenarios] == sim.scenario_names()
    assert [d.name for d in s.drivers] == list(sim.DRIVER_GROUPS)
    assert {"none", "safety_limiter", "plan_assist", "haptic", "visual", "haptic+safety_limiter"} <= {
        p.name for p in s.policies
    }
    assert s.table1 is not None and s.table1["seeds"] == list(range(10))
    jobs = suite.expand(s)
    grid = len(s.scenarios) * len(s.drivers) * len(s.policies) * len(s.seeds)
    assert len(jobs) == grid + 30
    assert len({j.key for j in jobs}) == len(jobs)
    assert suite.load_suite("elevator").table1 is not None


def test_expand_order_and_custom_entries(tmp_path: Path) -> None:
    s = suite.load_suite(_tiny(tmp_path))
    jobs = suite.expand(s)
    assert [j.index for j in jobs] == list(range(8))
    assert jobs[0].key == "grid/-/elevator/expert/none/0"
    assert jobs[1].policy == "limiter" and json.loads(jobs[1].config)["policy"] == "safety_limiter"
    slow = json.loads(jobs[2].driver_params)
    assert slow["reaction_time"] == 0.5 and slow["name"] == "slow"
    assert slow["aim_noise"] == sim.driver_params("starter")["aim_noise"]


@pytest.mark.parametrize(
    ("body", "field", "words"),
    [
        ("scenarios: [elevator]\ndrivers: [expert]\npolicies: [none]\nbogus: 1\n", "bogus", "unknown key"),
        (
            "scenarios: [elevator]\ndrivers: [experts]\npolicies: [none]\n",
            "drivers[0]",
            "unknown driver group",
        ),
        (
            "scenarios: [elevator, atlantis]\ndrivers: [expert]\npolicies: [none]\n",
            "scenarios[1]",
            "unknown scenario",
        ),
        ("scenarios: [elevator]\ndrivers: [expert]\npolicies: [none, teleport]\n", "policies[1]", "teleport"),
        (
            "scenarios: [elevator]\ndrivers: [{name: x, group: expert, params: {wings: 2}}]\npolicies: [none]\n",
            "drivers[0].params.wings",
            "unknown driver parameter",
        ),
        (
            "scenarios: [elevator]\ndrivers: [{name: x, group: expert, colour: red}]\npolicies: [none]\n",
            "drivers[0].colour",
            "unknown key",
        ),
        (
            "scenarios: [elevator]\ndrivers: [expert]\npolicies: [{name: p, config: {polcy: none}}]\n",
            "policies[0].config.polcy",
            "unknown configuration key",
        ),
        ("scenarios: [elevator]\ndrivers: [expert]\npolicies: [none]\nseeds: 0\n", "seeds", "at least one"),
        (
            "scenarios: [elevator]\ndrivers: [{name: x, class: 'nowhere.py:X'}]\npolicies: [none]\n",
            "drivers[0].class",
            "no such file",
        ),
        (
            "scenarios: [elevator]\ndrivers: [expert]\npolicies: [none]\ntable1: {runs: 0}\n",
            "table1.runs",
            "",
        ),
        (
            "scenarios: [elevator]\ndrivers: [expert]\npolicies: [none]\nconfig: {haptic: {max_force: -1}}\n",
            "config: ",
            "max_force",
        ),
        ("scenarios: [elevator]\ndrivers: [expert]\npolicies: [none]\n  x: [\n", "line 6, column 3", "YAML"),
    ],
)
def test_bad_suite_names_file_and_field(tmp_path: Path, body: str, field: str, words: str) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text("radhar_suite: 1\nname: bad\n" + body)
    with pytest.raises(suite.SuiteError) as e:
        suite.load_suite(f)
    assert str(f) in str(e.value)
    assert field in str(e.value)
    assert words in str(e.value)


def test_bad_suite_from_the_cli_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text("radhar_suite: 1\nname: bad\nscenarios: [elevator]\ndrivers: [nobody]\npolicies: [none]\n")
    assert cli.main(["bench", "--suite", str(f), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("radhar: error: ") and "drivers[0]" in err and "Traceback" not in err
    assert cli.main(["bench", "--suite", "no-such-suite"]) == 2
    assert "no such suite" in capsys.readouterr().err


# ---------------------------------------------------------------------------- aggregation


def test_table1_times_means_and_nulls() -> None:
    def row(cond: str, seed: int, ok: bool, t: float, coll: int = 0) -> dict[str, object]:
        return {
            "part": "table1",
            "condition": cond,
            "seed": seed,
            "success": ok,
            "completion_time": t if ok else None,
            "duration": t,
            "collisions": coll,
        }

    rows = [row("type1", 1, True, 12.0), row("type1", 0, True, 10.0), row("type1", 2, False, 60.0, 2)]
    rows += [row("type2", 0, True, 9.0), row("type2", 1, False, 30.0, 1)]
    rows += [row("type3", 0, False, 50.0, 1)]
    t = suite.table1(rows)
    assert t["type1"]["times"] == [10.0, 12.0, 60.0]
    assert t["type1"]["succeeded"] == [True, True, False]
    assert t["type1"]["successes"] == 2 and t["type1"]["collisions"] == 2
    assert t["type1"]["mean"] == 11.0 and t["type1"]["stdev"] == pytest.approx(2**0.5)
    assert t["type2"]["mean"] == 9.0 and t["type2"]["stdev"] is None
    assert t["type3"]["mean"] is None and t["type3"]["stdev"] is None and t["type3"]["successes"] == 0


def test_summary_success_and_means() -> None:
    rows = [
        {
            "driver": "a",
            "policy": "p",
            "success": True,
            "completion_time": 4.0,
            "collisions": 0,
            "effort": 1.0,
        },
        {
            "driver": "a",
            "policy": "p",
            "success": False,
            "completion_time": None,
            "collisions": 2,
            "effort": 3.0,
        },
        {
            "driver": "b",
            "policy": "p",
            "success": True,
            "completion_time": 6.0,
            "collisions": 0,
            "effort": None,
        },
    ]
    s = suite.summarise(rows, ("driver", "policy"))
    assert [(r["driver"], r["runs"], r["successes"]) for r in s] == [("a", 2, 1), ("b", 1, 1)]
    assert s[0]["completion_time"] == 4.0 and s[0]["effort"] == 2.0 and s[0]["collisions"] == 2
    assert s[0]["collided"] == 1 and s[1]["effort"] is None


# -------------------------------------------------------------------------- repeatability


def test_same_numbers_with_one_or_two_workers(tmp_path: Path) -> None:
    s = suite.load_suite(_tiny(tmp_path))
    one = suite.run_suite(s, workers=1)
    two = suite.run_suite(s, workers=2)
    assert one.doc["rows"] == two.doc["rows"]
    assert one.doc["summary"] == two.doc["summary"]
    assert one.doc["digest"] == two.doc["digest"]
    assert [r["key"] for r in one.doc["rows"]] == [j.key for j in suite.expand(s)]
    assert all(len(one.trajectories[k]) > 0 for k in one.trajectories)
    for k, t in one.trajectories.items():
        assert (t == two.trajectories[k]).all()
    assert {"wall_s", "episodes", "episodes_per_s_per_core", "workers"} <= set(one.doc["timing"])
    assert two.doc["timing"]["workers"] == 2


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def test_ray_cluster_gives_the_same_numbers(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # A private, single-machine test cluster: no token authentication (set before Ray
    # is imported, which reads it).
    monkeypatch.setenv("RAY_AUTH_MODE", "disabled")
    ray = pytest.importorskip("ray", reason="Ray is not installed (pip install ray)")
    try:
        from ray._private.authentication_test_utils import reset_auth_token_state
    except ImportError:  # a Ray without token authentication
        pass
    else:
        reset_auth_token_state()  # in case Ray read the mode before
    ray_bin = Path(sys.executable).with_name("ray")
    if not ray_bin.exists():
        pytest.skip(f"no ray command beside {sys.executable}")
    port = _free_port()
    temp = Path("/tmp") / f"ray-radhar-{port}"  # short: Ray's socket paths must fit
    head = subprocess.Popen(
        [
            str(ray_bin),
            "start",
            "--head",
            "--block",
            "--num-cpus",
            "2",
            "--port",
            str(port),
            "--node-ip-address",
            "127.0.0.1",
            "--include-dashboard=false",
            "--disable-usage-stats",
            "--temp-dir",
            str(temp),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
        env={**os.environ, "RAY_AUTH_MODE": "disabled"},
    )
    try:
        address = f"127.0.0.1:{port}"
        deadline = time.monotonic() + 60
        while True:  # the head is up when a driver can connect
            try:
                ray.init(address=address, log_to_driver=False, logging_level="ERROR")
                ray.shutdown()
                break
            except (ConnectionError, TimeoutError):
                if head.poll() is not None or time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        s = suite.load_suite(_tiny(tmp_path))
        on_ray = suite.run_suite(s, engine="ray", ray_address=address)
        local = suite.run_suite(s, workers=1)
        assert on_ray.doc["timing"]["engine"] == "ray" and on_ray.doc["timing"]["workers"] == 2
        assert on_ray.doc["rows"] == local.doc["rows"]
        assert on_ray.doc["digest"] == local.doc["digest"]
    finally:
        if ray.is_initialized():
            ray.shutdown()
        # The head and the processes it started (its own session): Ctrl-C stops them all
        # in a second or two (SIGTERM takes half a minute), SIGKILL if they hang.
        os.killpg(head.pid, signal.SIGINT)
        try:
            head.wait(20)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
            head.wait()
        shutil.rmtree(temp, ignore_errors=True)


# ------------------------------------------------------------------------- results and CLI


def test_cli_runs_a_user_suite_and_writes_results(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "my_driver.py").write_text(DRIVER_PY)
    table1 = "table1: {runs: 2}\n" if _has_policy("haptic") and _has_policy("visual") else ""
    moments = (
        "report:\n  moments:\n    - {scenario: docking, driver: expert, policy: safety_limiter, seed: 0,"
        " fractions: [0.5]}\n"
    )
    path = tmp_path / "user.yaml"
    path.write_text(
        textwrap.dedent(
            """\
        radhar_suite: 1
        name: user
        description: a user's own driver and policy
        scenarios: [docking]
        drivers: [expert, {name: ahead, class: "my_driver.py:Ahead", args: {speed: 0.4}}]
        policies: [none, {name: careful, config: {policy: safety_limiter}}]
        seeds: [3]
        """
        )
        + table1
        + moments
    )
    out = tmp_path / "out"
    assert cli.main(["bench", "--suite", str(path), "--out", str(out), "--quiet", "--workers", "2"]) == 0
    printed = capsys.readouterr().out
    assert "episodes/s per core" in printed and "careful" in printed
    doc = json.loads((out / "suite.json").read_text())
    n = 4 + (6 if table1 else 0)
    assert doc["episodes"] == n and len(doc["rows"]) == n
    assert doc["versions"]["radhar"] and doc["versions"]["numpy"] and doc["versions"]["python"]
    assert len(doc["scenario_files"]["docking"]["sha256"]) == 64
    assert doc["suite"]["sha256"] and doc["suite"]["definition"]["drivers"][1]["args"] == {"speed": 0.4}
    assert {"wall_s", "episodes", "episodes_per_s_per_core", "workers"} <= set(doc["timing"])
    ahead = [r for r in doc["rows"] if r["driver"] == "ahead"]
    assert [r["seed"] for r in ahead] == [3, 3] and all("success" in r for r in ahead)
    if table1:
        assert set(doc["table1"]) == {"type1", "type2", "type3"}
        for c in doc["table1"].values():
            assert {"times", "successes", "collisions", "mean", "stdev"} <= set(c) and len(c["times"]) == 2
    with open(out / "suite.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == n and rows[0]["key"] == doc["rows"][0]["key"]
    assert float(rows[0]["path_length"]) == doc["rows"][0]["path_length"]  # exact, repr
    html = (out / "report.html").read_text()
    assert html.count("<img") >= 4 and "Force fields and posteriors" in html
    assert (out / "trajectories.npz").stat().st_size > 0
