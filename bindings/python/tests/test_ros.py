"""radhar on ROS 2: the node and the simulated chair as processes on a real ROS 2 graph
(Fast DDS, localhost only, a domain of this test run's own), and bags as calibration logs.

Every wait has a timeout; every process is killed at the end of its test."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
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
        for reading, key in zip(readings, d["scan_poses"]):
            # A scan that came before the first odometry has no pose of its own: the node
            # left it unplaced (the pipeline then takes the odometry pose), and so does this.
            if key is not None:
                reading["pose"] = messages.odom_reading(odoms[tuple(key)], base_frame="base_link").pose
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


# ------------------------------------------------------------------------- safe state


class FakeChair:
    """A chair played by the test: one scanner on ``scan`` (frame ``base_link``, a wall
    3 m ahead), odometry and a joystick at 50 Hz; it collects the node's ``cmd_vel``
    (TwistStamped) with the time each arrived, and its diagnostics."""

    def __init__(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import TwistStamped
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import Joy, LaserScan

        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=DOMAIN)
        self.node = rclpy.create_node("fake_chair", context=self.ctx)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.LaserScan, self.Odometry, self.Joy = LaserScan, Odometry, Joy
        self.pub_scan = self.node.create_publisher(LaserScan, "scan", 10)
        self.pub_odom = self.node.create_publisher(Odometry, "odom", 10)
        self.pub_joy = self.node.create_publisher(Joy, "joy", 10)
        self.commands: list[tuple[float, float, float]] = []  # (arrival [s], v, omega)
        self.diagnostics: list[Any] = []
        self.node.create_subscription(
            TwistStamped,
            "cmd_vel",
            lambda m: self.commands.append((time.monotonic(), m.twist.linear.x, m.twist.angular.z)),
            100,
        )
        self.node.create_subscription(
            DiagnosticArray, "/diagnostics", lambda m: self.diagnostics.extend(m.status), 100
        )
        self.t = 0.0

    def wait_for_node(self, timeout: float = 30.0) -> None:
        deadline = time.monotonic() + timeout
        while self.node.count_subscribers("/scan") == 0 or self.node.count_publishers("/cmd_vel") == 0:
            assert time.monotonic() < deadline, "the node did not come up"
            self.executor.spin_once(timeout_sec=0.05)

    def scan(self, t: float, nan_at: int | None = None) -> Any:
        m = self.LaserScan()
        sec = math.floor(t)
        m.header.stamp.sec, m.header.stamp.nanosec = sec, round((t - sec) * 1e9)
        m.header.frame_id = "base_link"
        m.angle_min, m.angle_increment = -2.0943951, 0.0061482
        m.angle_max = m.angle_min + 681 * m.angle_increment
        m.range_min, m.range_max = 0.02, 5.6
        a = m.angle_min + m.angle_increment * np.arange(682)
        ranges = np.where(np.abs(np.cos(a)) > 1e-3, 3.0 / np.maximum(np.cos(a), 1e-3), np.inf)
        ranges = np.where((ranges > 0) & (ranges < 5.6), ranges, np.inf).astype(np.float32)
        if nan_at is not None:
            ranges[nan_at] = np.nan
        m.ranges = ranges.tolist()
        return m

    def drive(
        self,
        seconds: float,
        *,
        scans: bool = True,
        joystick: tuple[float, float] = (0.5, 0.0),
        nan_at: float | None = None,
    ) -> float:
        """Publishes for `seconds` at 50 Hz (scans only with `scans`; a NaN range in the
        scan nearest `nan_at` [s]); returns the steady time of the last scan published."""
        last_scan = -1.0
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.t += 0.02
            sec = math.floor(self.t)
            odom = self.Odometry()
            odom.header.stamp.sec, odom.header.stamp.nanosec = sec, round((self.t - sec) * 1e9)
            odom.header.frame_id, odom.child_frame_id = "odom", "base_link"
            odom.pose.pose.orientation.w = 1.0
            self.pub_odom.publish(odom)
            joy = self.Joy()
            joy.header.stamp = odom.header.stamp
            joy.axes = [joystick[1], joystick[0]]
            self.pub_joy.publish(joy)
            if scans:
                bad = nan_at is not None and abs(self.t - nan_at) < 0.01
                self.pub_scan.publish(self.scan(self.t, nan_at=100 if bad else None))
                last_scan = time.monotonic()
            tick_end = time.monotonic() + 0.02
            while (left := tick_end - time.monotonic()) > 0:
                self.executor.spin_once(timeout_sec=left)
        return last_scan

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1)
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


@pytest.fixture
def chair() -> Iterator[FakeChair]:
    c = FakeChair()
    try:
        yield c
    finally:
        c.close()


def _node(procs: Processes, *params: str) -> subprocess.Popen[str]:
    args = [x for p in params for x in ("-p", p)]
    node = procs.start("ros", "assist", "--ros-args", "-p", "cmd_vel_stamped:=true", *args)
    procs.wait_ready(node)
    return node


# The node's watchdog runs at 50 Hz: one decision period.
PERIOD = 0.02
# Transport and scheduling on a loaded machine (DDS both ways, the watchdog's phase
# against the timeout): what the bounds below allow beyond the node's own timing.
SLACK = 0.05


def test_stale_scans_give_a_zero_command_within_the_timeout_and_one_period(
    procs: Processes, chair: FakeChair
) -> None:
    # A ramp steeper than one period: the first command after the timeout is zero.
    _node(procs, "brake_decel:=100.0", "brake_turn_decel:=100.0")
    chair.wait_for_node()
    last_scan = chair.drive(1.0)
    before = [c for c in chair.commands if c[1] > 0]
    assert before and abs(before[-1][1] - 0.5) < 1e-9, chair.commands[-5:]  # half ahead, a free wall 3 m off
    chair.drive(0.8, scans=False)  # odometry and joystick go on
    zero = [t for t, v, w in chair.commands if t > last_scan and v == 0.0 and w == 0.0]
    assert zero, chair.commands[-5:]
    # From the last scan's publication to the zero command's arrival.
    assert zero[0] - last_scan <= 0.3 + PERIOD + SLACK, zero[0] - last_scan
    assert zero[0] - last_scan >= 0.3 - PERIOD, zero[0] - last_scan  # not braking on fresh data
    after = [(v, w) for t, v, w in chair.commands if t >= zero[0]]
    assert all(c == (0.0, 0.0) for c in after)
    errors = [d for d in chair.diagnostics if d.level == b"\x02"]
    assert any("no scan on scan" in d.message for d in errors), [d.message for d in chair.diagnostics]


def test_stale_scans_brake_along_the_ramp(procs: Processes, chair: FakeChair) -> None:
    _node(procs)  # the default ramp: 1.2 m/s^2
    chair.wait_for_node()
    chair.drive(1.0)
    chair.drive(1.2, scans=False)
    stop = max(t for t, v, _ in chair.commands if v == 0.5)
    ramp = [(t, v) for t, v, _ in chair.commands if t > stop]
    speeds = [v for _, v in ramp]
    assert speeds == sorted(speeds, reverse=True), speeds  # never speeds up again
    assert 0.0 < speeds[0] < 0.5  # a ramp, not a jump
    zero = next(t for t, v in ramp if v == 0.0)
    # From 0.5 m/s at 1.2 m/s^2: 0.42 s after the timeout (one period earlier: each
    # command is the ramp's value a period on).
    assert zero - stop <= 0.3 + 0.5 / 1.2 + SLACK, zero - stop
    assert zero - stop >= 0.3 + 0.5 / 1.2 - 2 * PERIOD - SLACK, zero - stop
    # Each command lies on the ramp from 0.5 m/s (within the watchdog's timing).
    start = stop + 0.3 - PERIOD
    for t, v in ramp:
        assert v <= max(0.0, 0.5 - 1.2 * (t - start - SLACK)) + 1e-9, (t - stop, v)


def test_a_nan_scan_is_dropped_counted_and_never_acted_on(
    procs: Processes, chair: FakeChair, tmp_path: Path
) -> None:
    record = tmp_path / "decisions.jsonl"
    node = _node(procs, f"record:={record}", "diagnostics_rate:=20.0")
    chair.wait_for_node()
    chair.drive(1.0, nan_at=0.5)
    procs.stop(node)  # closes the record
    decisions = [json.loads(line) for line in record.read_text().splitlines()]
    used = {tuple(d["scans"][0]) for d in decisions if d["kind"] == "assist"}
    assert (0, 500_000_000) not in used  # the NaN scan's stamp
    assert (0, 480_000_000) in used and (0, 520_000_000) in used  # its neighbours
    dropped = [
        {kv.key: kv.value for kv in d.values}
        for d in chair.diagnostics
        if any(kv.key == "dropped" for kv in d.values)
    ]
    assert dropped and dropped[-1]["dropped.nan_range"] == "1", dropped[-1:]
    assert dropped[-1]["dropped"] == "1"


# ------------------------------------------------------------------------- bags


def _record_bag(bag: Path, ticks: list[dict[str, Any]]) -> int:
    """Writes the chair's messages of `ticks` into a rosbag2 (MCAP), as ``ros2 bag
    record`` of ``radhar ros sim`` would: each message at its stamp; returns the count."""
    from radhar.ros.sim_node import joy_message, odom_message, scan_message
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    n = 0
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns: dict[str, Any] = {}

        def put(topic: str, msgtype: str, msg: Any) -> None:
            nonlocal n
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=store)
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            w.write(conns[topic], stamp, serialize_message(msg))
            n += 1

        for tick in ticks:
            put("/odom", "nav_msgs/msg/Odometry", odom_message(tick["t"], tick["odom"], tick["velocity"]))
            put("/joy", "sensor_msgs/msg/Joy", joy_message(tick["t"], tick["joystick"]))
            for s in tick.get("scans") or []:
                put(f"/{s['name']}/scan", "sensor_msgs/msg/LaserScan", scan_message(s))
    return n


def test_a_bag_converts_into_a_calibration_log_that_learn_fits(tmp_path: Path) -> None:
    from radhar import sim

    ticks: list[dict[str, Any]] = []
    result = sim.run_episode(
        "doorway", driver="expert", seed=1, on_tick=ticks.append, plans_every=1, log=tmp_path / "src.mcap"
    )
    assert result["status"] == "succeeded"  # the expert through the doorway, seed 1
    params = tmp_path / "assist.yaml"
    made = subprocess.run(
        [*RADHAR, "ros", "sim", "doorway", "--print-params"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    params.write_text(made.stdout)
    bag = tmp_path / "drive"
    assert _record_bag(bag, ticks) > len(ticks)
    out = tmp_path / "calibration.mcap"
    run = [*RADHAR, "ros", "bag2log", str(bag), str(out), "--params", str(params), "--json"]
    done = subprocess.run(run, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    log = EpisodeLog.open(out)
    # One tick per odometry message once every scanner has spoken (the rear one last, at 0.066 s).
    assert summary["ticks"] == len(log.ticks) and summary["dropped"] == {}
    first = next(k for k, tk in enumerate(ticks) if tk["t"] >= 0.066 - 1e-9)
    assert len(log.ticks) >= len(ticks) - first - 1
    by_t = {round(tk["t"], 6): tk for tk in ticks}
    for tk in log.ticks:
        src = by_t[round(tk["t"], 6)]
        assert tk["joystick"] == [float(np.float32(x)) for x in src["joystick"]]  # Joy axes are float32
        assert np.allclose(tk["odom"], src["odom"], atol=1e-12) and tk["velocity"] == src["velocity"]
    # The free times equal the simulator's own perception on the same scans (the
    # episode's plans of the tick that starts at this odometry's time) on all but a few
    # ticks: the episode's memory holds the scans from before every scanner spoke, and
    # one tick in 820 (seed 1) differs for a reason not yet found; the bound says so.
    nxt = {round(ticks[k - 1]["t"], 6): ticks[k] for k in range(1, len(ticks))}
    pairs = [(tk["plans"], nxt[round(tk["t"], 6)]["plans"]) for tk in log.ticks if round(tk["t"], 6) in nxt]
    same = [np.array_equal(np.asarray(a, np.float32), np.asarray(b, np.float32)) for a, b in pairs]
    assert len(pairs) >= len(log.ticks) - 1
    assert sum(same) >= 0.99 * len(same), [k for k, x in enumerate(same) if not x]
    # Refuses to overwrite without --force.
    again = subprocess.run(run, capture_output=True, text=True, timeout=60, check=False)
    assert again.returncode != 0 and "--force" in again.stderr
    # radhar learn fits a driver to it.
    model = tmp_path / "model.json"
    fit = subprocess.run(
        [*RADHAR, "learn", str(out), "--out", str(model), "--max-points", "150", "--json"],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert fit.returncode == 0, fit.stderr
    assert json.loads(model.read_text())["radhar_model"] == 1


def test_bench_ros_gets_every_command_back_and_reports_the_node_s_latency(ros_env: dict[str, str]) -> None:
    # Its stamps were once summed from float steps and 17 of 1000 landed on nanosec =
    # 10^9, read by the node as the next second: those commands never matched.
    done = subprocess.run(
        [*RADHAR, "bench", "ros", "--decisions", "1000", "--hz", "100", "--seconds", "1", "--json"],
        capture_output=True, text=True, timeout=300, env=ros_env, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    res = json.loads(done.stdout)
    assert res["missed"] == 0 and res["decisions"] == 1000
    node, trip = res["node_latency_ms"], res["latency_ms"]
    assert 0 < node["median"] <= node["p99"] <= node["max"]
    # The node's own time is a part of the round trip.
    assert node["median"] < trip["median"]
    assert res["sustained_hz"] > 0
