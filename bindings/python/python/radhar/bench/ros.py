"""``radhar bench ros``: the ``radhar_assist`` node's latency and decision rate on a real
ROS 2 graph (Fast DDS, localhost).

The node runs as its own process, pinned to one core (the last this process may use),
with its defaults (one scanner on ``scan``, policy ``safety_limiter``) and
``cmd_vel_stamped``. This process, on another core where there is one, plays the chair:
it publishes ``odom``, ``joy`` and 682-beam scans taken from the simulated elevator
drive. Two figures per decision: the node's own latency, from its scan callback to the
publication of the command (written by the node to its ``record``), which the target
is about; and the round trip, from the scan's publication here to the arrival here of
the ``cmd_vel`` that carries its stamp (both DDS hops and both processes' executors: an
upper bound, and what this shared machine's scheduling spreads most). Two phases:
``--decisions`` scans at ``--hz`` (50 Hz), then as fast as the node answers (each scan
published when the last one's command arrived) for ``--seconds``: the decision rate it
sustains. Target: the node's p99 ≤ 5 ms at 50 Hz on one core.

JSON (``--json``)::

    {"node_latency_ms": {"median", "p99", "max"}, "latency_ms": {"median", "p99", "max"},
     "decisions", "missed", "hz",
     "sustained_hz", "machine": {"cpu", "node_cpu"}}
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from radhar.bench.collision import cpu_name
from radhar.io.outputs import check_folder

#: Target at the 99th percentile [ms].
TARGET_P99_MS = 5.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Adds the benchmark's options to ``p``."""
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--out", type=Path, help="also write ros.json into this folder")
    p.add_argument("--force", action="store_true", help="overwrite results already in --out")
    p.add_argument("--decisions", type=int, default=1500, help="timed decisions at --hz (default 1500)")
    p.add_argument("--hz", type=float, default=50.0, help="scan rate of the first phase [Hz] (default 50)")
    p.add_argument("--seconds", type=float, default=5.0, help="length of the as-fast-as-it-answers phase [s]")


def _scans(n: int) -> list[np.ndarray]:
    """`n` ranges of the simulated elevator drive's front-left scanner [m]."""
    from radhar import sim

    ep = sim.make_episode("elevator", driver="expert", seed=0)
    out: list[np.ndarray] = []
    while len(out) < n and ep.status == "running":
        rec = ep.step()
        out += [
            np.asarray(s["ranges"], np.float32) for s in rec.get("scans", []) if s["name"] == "front_left"
        ]
    return out


def _answer(got: dict[int, float], key: int) -> float:
    """When the command stamped `key` [ns] arrived (0: not yet). The node stamps with the
    decision's time in seconds (a float), so its nanoseconds may differ by one."""
    for d in (0, -1, 1):
        if key + d in got:
            return got[key + d]
    return 0.0


def _node_latency(record: Path, timed: set[int]) -> np.ndarray:
    """The node's own latencies [ms] of the decisions on the scans stamped `timed` [ns]:
    from its scan callback to its command's publication, as its record says."""
    out = []
    for line in record.read_text().splitlines():
        row = json.loads(line)
        if row.get("kind") != "assist" or row.get("latency_us") is None:
            continue
        key = round(row["t"] * 1e9)
        if any(key + d in timed for d in (0, -1, 1)):
            out.append(row["latency_us"] / 1e3)
    if not out:
        raise RuntimeError(f"the node recorded none of the timed decisions in {record}")
    return np.asarray(out)


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Runs the benchmark; returns the results dict."""
    if args.decisions < 1000 or not (args.hz > 0 and args.seconds > 0):
        raise ValueError("--decisions must be at least 1000, --hz and --seconds positive")
    from radhar.ros import require_ros

    require_ros()
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import Joy, LaserScan

    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    node_cpu = cpus[-1] if cpus else None
    if len(cpus) > 1 and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, set(cpus[:-1]))
    domain = random.Random(os.getpid()).randint(1, 100)
    # The node writes each decision, with its own latency, to this record.
    scratch = tempfile.TemporaryDirectory(prefix="radhar-bench-ros-")
    record = Path(scratch.name) / "decisions.jsonl"
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}

    # preexec_fn runs before this process starts rclpy's threads.
    node_proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from radhar.cli import main; sys.exit(main())",
         "ros", "assist", "--ros-args", "-p", "cmd_vel_stamped:=true", "-p", "scan_timeout:=1.0",
         "-p", f"record:={record}"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    if node_cpu is not None:
        os.sched_setaffinity(node_proc.pid, {node_cpu})  # before it has started its threads
    ranges = _scans(200)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("radhar_bench_chair", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    # Stamps as integer nanoseconds: a stamp summed from float steps of 0.02 s can land
    # a hair below a whole second and be written as nanosec = 10⁹, which the node reads
    # as the next second (17 of 1000 commands were lost to that).
    sent: dict[int, float] = {}
    got: dict[int, float] = {}

    def on_cmd(m: Any) -> None:
        got.setdefault(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, time.perf_counter())

    node.create_subscription(TwistStamped, "cmd_vel", on_cmd, 1000)
    pub_scan = node.create_publisher(LaserScan, "scan", 10)
    pub_odom = node.create_publisher(Odometry, "odom", 10)
    pub_joy = node.create_publisher(Joy, "joy", 10)
    state = {"i": 0}
    period_ns = 20_000_000  # the stamps' spacing: a 50 Hz drive

    def publish() -> int:
        i = state["i"]
        state["i"] += 1
        key = (i + 1) * period_ns
        odom = Odometry()
        odom.header.stamp.sec, odom.header.stamp.nanosec = divmod(key, 10**9)
        odom.header.frame_id, odom.child_frame_id = "odom", "base_link"
        odom.pose.pose.orientation.w = 1.0
        pub_odom.publish(odom)
        joy = Joy()
        joy.header.stamp = odom.header.stamp
        joy.axes = [0.0, 0.3]
        pub_joy.publish(joy)
        scan = LaserScan()
        scan.header.stamp, scan.header.frame_id = odom.header.stamp, "base_link"
        scan.angle_min, scan.angle_increment = -2.0943951023931953, 4.1887902047863905 / 681
        scan.angle_max = scan.angle_min + 681 * scan.angle_increment
        scan.range_min, scan.range_max = 0.02, 5.6
        scan.ranges = ranges[i % len(ranges)]
        sent[key] = time.perf_counter()
        pub_scan.publish(scan)
        return key

    try:
        deadline = time.monotonic() + 60
        while node.count_subscribers("/scan") == 0 or node.count_publishers("/cmd_vel") == 0:
            if node_proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(
                    f"the node did not start: {node_proc.stderr.read() if node_proc.stderr else ''}"
                )
            ex.spin_once(timeout_sec=0.05)
        # Warm up (the first decisions build the memory), then the timed phase at --hz.
        for _ in range(50):
            publish()
            end = time.perf_counter() + 1.0 / args.hz
            while (left := end - time.perf_counter()) > 0:
                ex.spin_once(timeout_sec=left)
        sent.clear()
        got.clear()
        start = time.perf_counter()
        for k in range(args.decisions):
            publish()
            end = start + (k + 1) / args.hz
            while (left := end - time.perf_counter()) > 0:
                ex.spin_once(timeout_sec=left)
        settle = time.perf_counter() + 0.5
        while time.perf_counter() < settle:
            ex.spin_once(timeout_sec=0.05)
        lat = np.array([(_answer(got, k) - t0) * 1e3 for k, t0 in sent.items() if _answer(got, k) > 0])
        missed = len(sent) - lat.size
        timed = set(sent)
        # As fast as it answers.
        sent.clear()
        got.clear()
        n, start = 0, time.perf_counter()
        while time.perf_counter() - start < args.seconds:
            key = publish()
            wait_until = time.perf_counter() + 0.2
            while _answer(got, key) == 0 and time.perf_counter() < wait_until:
                ex.spin_once(timeout_sec=0.01)
            n += _answer(got, key) > 0
        sustained = n / (time.perf_counter() - start)
    finally:
        ex.shutdown(timeout_sec=1)
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        node_proc.send_signal(2)
        try:
            node_proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            node_proc.kill()
            node_proc.wait(timeout=5)
    if lat.size == 0:
        raise RuntimeError("no command came back")
    node_lat = _node_latency(record, timed)
    scratch.cleanup()
    return {
        "latency_ms": {
            "median": float(np.median(lat)),
            "p99": float(np.percentile(lat, 99)),
            "max": float(lat.max()),
        },
        "node_latency_ms": {
            "median": float(np.median(node_lat)),
            "p99": float(np.percentile(node_lat, 99)),
            "max": float(node_lat.max()),
        },
        "decisions": int(lat.size),
        "missed": int(missed),
        "hz": args.hz,
        "sustained_hz": sustained,
        "machine": {"cpu": cpu_name(), "node_cpu": node_cpu},
    }


def main(args: argparse.Namespace) -> int:
    """``radhar bench ros``."""
    if args.out is not None:
        check_folder(args.out, ("ros.json",), force=args.force)
    res = run(args)
    if args.out is not None:
        (args.out / "ros.json").write_text(json.dumps(res, indent=2) + "\n")
    if args.json:
        print(json.dumps(res))
        return 0
    lat, node = res["latency_ms"], res["node_latency_ms"]
    print(f"radhar_assist on ROS 2 (Fast DDS, localhost), node pinned to CPU {res['machine']['node_cpu']}")
    print(
        f"in the node, scan arrival -> its cmd_vel published, {res['decisions']} decisions at {res['hz']:g} Hz: "
        f"median {node['median']:.2f} ms, p99 {node['p99']:.2f} ms, max {node['max']:.2f} ms "
        f"(target p99 <= {TARGET_P99_MS:g} ms)"
    )
    print(
        f"round trip, scan published -> its cmd_vel received here (both DDS hops; "
        f"{res['missed']} without a command): median {lat['median']:.2f} ms, p99 {lat['p99']:.2f} ms, "
        f"max {lat['max']:.2f} ms"
    )
    print(f"sustained decision rate (each scan after the last one's command): {res['sustained_hz']:.0f} Hz")
    print(f"cpu {res['machine']['cpu']}")
    return 0
