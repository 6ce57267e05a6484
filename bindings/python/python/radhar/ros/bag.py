"""``radhar ros bag2log BAG OUT``: a rosbag2 of a real chair's drive as a calibration log.

The bag (MCAP or SQLite storage, read with the ``rosbags`` library) holds the scanners'
``sensor_msgs/LaserScan``, ``nav_msgs/Odometry`` and ``sensor_msgs/Joy`` (and optionally
``cmd_vel``). The scanners, their frames and mounts, the joystick's axes and the chair's
limits come from the same parameter file the node ``radhar_assist`` runs with
(``--params``; the node's defaults without one). Every odometry message, once every
scanner and the joystick have spoken, is one tick of the log: the odometry pose (a real
chair knows no truer one: it is the log's ``pose`` too), its velocity, the latest
joystick, and every path's collision-free time (``plans``) from the latest scans through
the assistance's own perception (:class:`radhar.Assistance` under policy ``none``; each
scan placed at the odometry pose nearest its stamp). Messages are read in stamp order,
scans before odometry at the same stamp. A tick whose joystick or scans are older than
the node's timeouts is skipped (and counted); a bad message is dropped and counted, as
the node does.

The chair's motor response (acceleration, braking, motor lag) is not in a bag:
``radhar learn`` takes its defaults (:data:`radhar.learn.DEFAULT_CHAIR`).
"""

from __future__ import annotations

import argparse
import bisect
import dataclasses
import json
import math
import sys
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import radhar

from . import ParameterError
from .messages import Dropped, joy_deflection, odom_reading, scan_reading, stamp_seconds
from .settings import AssistSettings, build_assistance

__all__ = ["BagError", "convert", "main"]


class BagError(OSError):
    """A bag that cannot be read or holds too little: the message names the file."""


def _absolute(topic: str) -> str:
    return topic if topic.startswith("/") else "/" + topic


def convert(
    bag: str | Path,
    out: str | Path,
    settings: AssistSettings | None = None,
    *,
    odom_topic: str = "/odom",
    joy_topic: str = "/joy",
    cmd_vel_topic: str = "/cmd_vel",
) -> dict[str, Any]:
    """Converts `bag` into the calibration log `out` (overwritten); returns a summary
    ``{"ticks", "skipped": {reason: n}, "dropped": {reason: n}, "duration"}``."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from radhar.io.episode_log import EpisodeLogWriter
    from radhar.learn import DEFAULT_CHAIR

    s = settings or AssistSettings()
    scan_topics = {_absolute(sc.topic): k for k, sc in enumerate(s.scanners)}
    wanted = {*scan_topics, _absolute(odom_topic), _absolute(joy_topic), _absolute(cmd_vel_topic)}
    typestore = get_typestore(Stores.ROS2_JAZZY)
    dropped: Counter[str] = Counter()
    # (stamp [s], order, kind, payload): scans (0) before joystick (1) before odometry (2).
    events: list[tuple[float, int, str, Any]] = []
    try:
        with AnyReader([Path(bag)], default_typestore=typestore) as reader:
            connections = [c for c in reader.connections if c.topic in wanted]
            present = {c.topic for c in connections}
            missing = [
                t for t in [*scan_topics, _absolute(odom_topic), _absolute(joy_topic)] if t not in present
            ]
            if missing:
                topics = ", ".join(sorted(c.topic for c in reader.connections))
                raise BagError(f"{bag}: no messages on {', '.join(missing)} (the bag has: {topics})")
            for conn, _, raw in reader.messages(connections=connections):
                msg: Any = reader.deserialize(raw, conn.msgtype)
                try:
                    if conn.topic in scan_topics:
                        k = scan_topics[conn.topic]
                        sc = s.scanners[k]
                        r = scan_reading(msg, frame_id=sc.frame_id, mount=sc.mount)
                        events.append((r["t"], 0, "scan", (k, r)))
                    elif conn.topic == _absolute(odom_topic):
                        o = odom_reading(msg, base_frame=s.base_frame)
                        events.append((o.t, 2, "odom", o))
                    elif conn.topic == _absolute(joy_topic):
                        events.append((stamp_seconds(msg.header.stamp), 1, "joy", joy_deflection(msg, s.joy)))
                    else:
                        tw = msg.twist if hasattr(msg, "twist") else msg
                        t = stamp_seconds(msg.header.stamp) if hasattr(msg, "header") else None
                        events.append(
                            (t if t is not None else math.nan, 1, "cmd", (tw.linear.x, tw.angular.z))
                        )
                except Dropped as e:
                    dropped[e.reason] += 1
    except BagError:
        raise
    except Exception as e:  # noqa: BLE001 - rosbags' errors share no base class
        raise BagError(f"{bag}: cannot read the bag: {e}") from None
    # An unstamped Twist keeps its place in the bag's order: give it the last stamp before it.
    last = 0.0
    for i, (t, order, kind, payload) in enumerate(events):
        if math.isnan(t):
            events[i] = (last, order, kind, payload)
        else:
            last = t
    events.sort(key=lambda e: (e[0], e[1]))
    odoms = [e[3] for e in events if e[2] == "odom"]
    if len(odoms) < 2:
        raise BagError(f"{bag}: {len(odoms)} odometry messages; a drive needs many")
    odom_t = [o.t for o in odoms]

    def pose_at(t: float) -> tuple[float, float, float]:
        i = bisect.bisect_left(odom_t, t)
        near = [j for j in (i - 1, i) if 0 <= j < len(odoms)]
        return min((odoms[j] for j in near), key=lambda o: abs(o.t - t)).pose

    assist, table = build_assistance(dataclasses.replace(s, policy="none"))
    v_max, v_rev, w_max = s.limits
    scans: list[dict[str, Any] | None] = [None] * len(s.scanners)
    joy: tuple[float, float] | None = None
    joy_t = -math.inf
    cmd: tuple[float, float] | None = None
    skipped: Counter[str] = Counter()
    ticks = 0
    first_t: float | None = None
    last_t = 0.0
    meta = {
        "scenario": "rosbag",
        "source": str(bag),
        "seed": 0,
        "tick_hz": float(1.0 / max(np.median(np.diff(odom_t)), 1e-6)),
        "radhar_version": radhar.__version__,
        "policy": "recorded",
        "paths": table.paths.array.tolist(),
        "chair": {**DEFAULT_CHAIR, "v_max": v_max, "v_reverse_max": v_rev, "omega_max": w_max},
    }
    with EpisodeLogWriter(out, meta) as writer:
        for t, _, kind, payload in events:
            if kind == "scan":
                k, r = payload
                r["pose"] = pose_at(r["t"])
                scans[k] = r
                continue
            if kind == "joy":
                joy, joy_t = payload, t
                continue
            if kind == "cmd":
                cmd = payload
                continue
            o = payload
            if any(sc is None for sc in scans) or joy is None:
                skipped["before every input"] += 1
                continue
            if o.t - joy_t > s.joy_timeout:
                skipped["joystick silent"] += 1
                continue
            if any(o.t - sc["t"] > s.scan_timeout for sc in scans if sc is not None):
                skipped["scans silent"] += 1
                continue
            result = assist.update(o.t, o.pose, joy, scans, velocity=o.velocity)
            if result["status"] == "invalid_input":
                skipped[f"refused: {result['error']}"] += 1
                continue
            user = (joy[0] * (v_max if joy[0] >= 0 else v_rev), joy[1] * w_max)
            writer.write_tick(
                {
                    "t": o.t,
                    "pose": list(o.pose),
                    "odom": list(o.pose),
                    "velocity": list(o.velocity),
                    "joystick": list(joy),
                    "user_command": list(user),
                    "command": list(cmd) if cmd is not None else list(user),
                    "intended_plan": -1,
                    "status": "running",
                    "posture": "upright",
                    "people": [],
                    "plans": result["free_time"],
                }
            )
            ticks += 1
            first_t = o.t if first_t is None else first_t
            last_t = o.t
    return {
        "ticks": ticks,
        "duration": 0.0 if first_t is None else last_t - first_t,
        "skipped": dict(skipped),
        "dropped": dict(dropped),
    }


def main(argv: Sequence[str] | None = None) -> int:
    """``radhar ros bag2log``: parses `argv`, converts; returns the exit status."""
    p = argparse.ArgumentParser(prog="radhar ros bag2log", description=__doc__.split("\n\n")[0])
    p.add_argument("bag", metavar="BAG", help="the rosbag2 folder (or its .mcap file)")
    p.add_argument("out", metavar="OUT.mcap", help="the calibration log to write")
    p.add_argument(
        "--params", metavar="PARAMS.yaml", help="radhar_assist's parameter file (scanners, axes, limits)"
    )
    p.add_argument("--odom", default="/odom", help="odometry topic (default /odom)")
    p.add_argument("--joy", default="/joy", help="joystick topic (default /joy)")
    p.add_argument(
        "--cmd-vel", default="/cmd_vel", help="the executed command's topic, if recorded (default /cmd_vel)"
    )
    p.add_argument("--force", action="store_true", help="overwrite an existing OUT")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(sys.argv[1:] if argv is None else list(argv))
    from radhar.io.outputs import check_file

    check_file(args.out, force=args.force)
    if not Path(args.bag).exists():
        raise BagError(f"{args.bag}: no such bag")
    settings = AssistSettings()
    if args.params:
        import yaml  # type: ignore[import-untyped]

        try:
            doc = yaml.safe_load(Path(args.params).read_text())
            values = next(iter(doc.values()))["ros__parameters"]
        except (OSError, yaml.YAMLError, AttributeError, KeyError, StopIteration, TypeError) as e:
            raise ParameterError(
                "--params", f"{args.params}: not a ROS parameter file of radhar_assist ({e})"
            ) from None
        settings = AssistSettings.from_values(values)
    summary = convert(
        args.bag, args.out, settings, odom_topic=args.odom, joy_topic=args.joy, cmd_vel_topic=args.cmd_vel
    )
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{args.out}: {summary['ticks']} ticks over {summary['duration']:.1f} s")
        for what, counts in (("skipped", summary["skipped"]), ("dropped", summary["dropped"])):
            for reason, n in counts.items():
                print(f"  {what} {n}: {reason}")
    return 0
