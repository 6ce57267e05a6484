"""radhar on ROS 2: the node and the simulated chair as processes on a real ROS 2 graph
(Fast DDS, localhost only, a domain of this test run's own), and bags as calibration logs.

Every wait has a timeout; every process is killed at the end of its test."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

rclpy = pytest.importorskip("rclpy", reason="ROS 2 Jazzy's Python packages: pip install 'radhar[ros]'")

from radhar.io.episode_log import EpisodeLog
from radhar.ros import messages
from radhar.ros.settings import AssistSettings, build_assistance

RADHAR = [sys.executable, "-c", "import sys; from radhar.cli import main; sys.exit(main())"]
# One domain per test run (0..101 are safe with the default ports), localhost only.
DOMAIN = 1 + (os.getpid() + int(time.time())) % 100


@pytest.fixture
def ros_env() -> dict[str, str]:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    return env


class Processes:
    """Processes started by a test; all killed at its end."""

    def __init__(self, env: dict[str, str]) -> None:
        self.env = env
        self.started: list[subprocess.Popen[str]] = []

    def start(self, *args: str, **kw: Any) -> subprocess.Popen[str]:
        p = subprocess.Popen(
            [*RADHAR, *args], env=self.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw
        )
        self.started.append(p)
        return p

    def wait_ready(self, p: subprocess.Popen[str], timeout: float = 60.0) -> None:
        """Waits until the node prints that it is ready."""
        deadline = time.monotonic() + timeout
        assert p.stdout is not None
        os.set_blocking(p.stdout.fileno(), False)
        seen = ""
        while time.monotonic() < deadline:
            line = p.stdout.readline()
            seen += line or ""
            if "ready" in seen:
                os.set_blocking(p.stdout.fileno(), True)
                return
            if p.poll() is not None:
                raise AssertionError(
                    f"the node ended ({p.returncode}): {p.stderr.read() if p.stderr else ''}"
                )
            time.sleep(0.05)
        raise AssertionError("the node did not start in time")

    def stop(self, p: subprocess.Popen[str], timeout: float = 15.0) -> tuple[str, str]:
        p.send_signal(2)
        try:
            return p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            return p.communicate(timeout=5)

    def close(self) -> None:
        for p in self.started:
            if p.poll() is None:
                p.kill()
                p.wait(timeout=10)


@pytest.fixture
def procs(ros_env: dict[str, str]) -> Iterator[Processes]:
    ps = Processes(ros_env)
    try:
        yield ps
    finally:
        ps.close()


# ------------------------------------------------------------------------- parameters


@pytest.mark.parametrize(
    ("override", "named"),
    [
        ("scan_timeout:=-1.0", "scan_timeout"),
        ("scan_timout:=0.3", "scan_timout"),
        ("policy:=3", "policy"),
        ("policy:=safety_limitr", "policy"),
        ("joy_sign_turn:=2.0", "joy_sign_turn"),
        ("scanner.scan.mount:=[1.0]", "scanner.scan.mount"),
        ("footprint:=[[0.0]]", "footprint"),
        ('config:=\'{"limiter": {"decel": -1}}\'', "config"),
    ],
)
def test_a_bad_parameter_refuses_to_start_with_its_name(procs: Processes, override: str, named: str) -> None:
    p = procs.start("ros", "assist", "--ros-args", "-p", override)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 2, (out, err)
    assert f"parameter {named!r}" in err, err
    assert "ready" not in out


# ------------------------------------------------------------------------- the elevator


def test_elevator_through_two_processes_gets_in_with_the_pipelines_commands(
    procs: Processes, tmp_path: Path
) -> None:
    params = tmp_path / "assist.yaml"
    made = subprocess.run(
        [*RADHAR, "ros", "sim", "elevator", "--print-params"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert made.returncode == 0, made.stderr
    params.write_text(made.stdout)
    record = tmp_path / "decisions.jsonl"
    node = procs.start(
        "ros", "assist", "--ros-args", "--params-file", str(params),
        "-p", f"record:={record}", "-p", "cmd_vel_stamped:=true",
    )  # fmt: skip
    procs.wait_ready(node)
    log = tmp_path / "sim.mcap"
    chair = procs.start("ros", "sim", "elevator", "--cmd-vel-stamped", "--log", str(log), "--wait", "30")
    out, err = chair.communicate(timeout=180)
    assert chair.returncode == 0, err
    result = json.loads(out.strip().splitlines()[-1])
    procs.stop(node)
    # The chair gets in, without touching the door posts.
    assert result["status"] == "succeeded", result
    assert result["metrics"]["collisions"] == 0
    decisions = [json.loads(line) for line in record.read_text().splitlines()]
    assisted = [d for d in decisions if d["kind"] == "assist"]
    # Three 10 Hz scanners: a decision on every scan (a few may be lost to best-effort QoS).
    assert len(assisted) >= 0.9 * result["time"] * 30, (len(assisted), result["time"])

    # The same inputs through the in-process pipeline: the messages the chair published
    # (rebuilt from its log by the chair's own code) read by the node's own code.
    from radhar.ros.sim_node import joy_message, odom_message, scan_message

    ep = EpisodeLog.open(log)
    scans: dict[tuple[str, tuple[int, int]], Any] = {}
    odoms: dict[tuple[int, int], Any] = {}
    joys: dict[tuple[int, int], Any] = {}
    for tick in ep.ticks:
        m = odom_message(tick["t"], tick["odom"], tick["velocity"])
        odoms[messages.stamp_key(m.header.stamp)] = m
        j = joy_message(tick["t"], tick["joystick"])
        joys[messages.stamp_key(j.header.stamp)] = j
        for s in tick.get("scans") or []:
            msg = scan_message(s)
            scans[(s["name"], messages.stamp_key(msg.header.stamp))] = msg
    import yaml

    values = yaml.safe_load(params.read_text())["radhar_assist"]["ros__parameters"]
    settings = AssistSettings.from_values(values)
    assist, _ = build_assistance(settings)
    for k, d in enumerate(assisted):
        odom = messages.odom_reading(odoms[tuple(d["odom"])], base_frame="base_link")
        joystick = messages.joy_deflection(joys[tuple(d["joy"])], settings.joy)
        readings = [
            messages.scan_reading(scans[(sc.name, tuple(key))], frame_id=sc.frame_id, mount=sc.mount)
            for sc, key in zip(settings.scanners, d["scans"])
        ]
        t = max([odom.t] + [s["t"] for s in readings])
        assert t == d["t"]
        out = assist.update(t, odom.pose, joystick, readings, velocity=odom.velocity)
        assert list(out["command"]) == d["command"], (k, d, out)
        assert out["status"] == d["status"]
    # And what the chair executed is what the node published (zero before the first).
    published = {tuple(d["command"]) for d in decisions}
    executed = [tuple(tick["command"]) for tick in ep.ticks]
    assert all(c in published or c == (0.0, 0.0) for c in executed)
    moving = [c for c in executed if c != (0.0, 0.0)]
    assert len(moving) > 0.5 * len(executed)
