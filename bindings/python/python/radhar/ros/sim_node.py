"""``radhar ros sim SCENARIO``: a simulated chair on a ROS 2 graph (node ``radhar_sim``).

Each simulator tick (100 Hz by default), paced to the wall clock (``--speed``): the
chair is driven by the latest ``cmd_vel`` (zero when none came for ``--cmd-timeout``
seconds: the motors stop), and the node publishes ``/clock`` (the simulated time),
``odom`` (``nav_msgs/Odometry``: the dead-reckoned pose in ``odom``, ``child_frame_id``
``base_link``, with the wheels' velocity), ``joy`` (the driver model's stick, ``axes[1]``
forward, ``axes[0]`` turn left) and each scan the tick's scanners took on
``<scanner>/scan`` (frame ``<scanner>``). With ``--driver joy`` a person drives: the
node reads ``joy`` instead of publishing it. ``--print-params`` prints the parameter file
that points ``radhar ros assist`` at these scanners. When the episode ends the node
prints its result as JSON (status and metrics) and exits.

Scans are stamped with the time they were taken, the odometry and the stick with the
time after the tick; every message of a tick leaves before the next tick.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Mapping, Sequence
from typing import Any

import radhar
from radhar import sim

from . import require_ros

__all__ = ["add_arguments", "assist_params", "main", "odom_message", "scan_message", "stamp"]

NODE_NAME = "radhar_sim"


def stamp(t: float) -> Any:
    """A ``builtin_interfaces/Time`` of `t` [s]."""
    from builtin_interfaces.msg import Time

    sec = math.floor(t)
    return Time(sec=int(sec), nanosec=min(round((t - sec) * 1e9), 999_999_999))


def scan_message(scan: Mapping[str, Any]) -> Any:
    """A scan of a tick record (``name``, ``t``, ``angle_min``, ``angle_increment``,
    ``range_max``, ``ranges``) as a ``sensor_msgs/LaserScan`` in the scanner's frame."""
    from sensor_msgs.msg import LaserScan

    msg = LaserScan()
    msg.header.stamp = stamp(scan["t"])
    msg.header.frame_id = scan["name"]
    n = len(scan["ranges"])
    msg.angle_min = float(scan["angle_min"])
    msg.angle_increment = float(scan["angle_increment"])
    msg.angle_max = msg.angle_min + (n - 1) * msg.angle_increment
    msg.range_min = 0.0
    msg.range_max = float(scan["range_max"])
    msg.ranges = [float(r) for r in scan["ranges"]]
    return msg


def odom_message(t: float, pose: Sequence[float], velocity: Sequence[float]) -> Any:
    """The odometry pose (x [m], y [m], θ [rad]) and velocity (v [m/s], ω [rad/s]) at
    `t` [s] as a ``nav_msgs/Odometry`` of ``base_link`` in ``odom``."""
    from nav_msgs.msg import Odometry

    msg = Odometry()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = "odom"
    msg.child_frame_id = "base_link"
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(pose[0]), float(pose[1])
    msg.pose.pose.orientation.z = math.sin(pose[2] / 2)
    msg.pose.pose.orientation.w = math.cos(pose[2] / 2)
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = float(velocity[0]), float(velocity[1])
    return msg


def joy_message(t: float, joystick: Sequence[float]) -> Any:
    """The stick (forward, turn) at `t` [s] as a ``sensor_msgs/Joy`` (``axes[1]``
    forward, ``axes[0]`` turn left)."""
    from sensor_msgs.msg import Joy

    msg = Joy()
    msg.header.stamp = stamp(t)
    msg.axes = [float(joystick[1]), float(joystick[0])]
    return msg


def assist_params(config: dict[str, Any]) -> str:
    """The ROS parameter file (YAML) that points ``radhar_assist`` at the scanners of an
    episode configuration `config` (their topics, frames and mounts) and the chair's limits."""
    import yaml  # type: ignore[import-untyped]

    chair = config["chair"]
    params: dict[str, Any] = {
        "scanners": [s["name"] for s in config["scanners"]],
        "max_speed": chair["v_max"],
        "max_reverse_speed": chair["v_reverse_max"],
        "max_turn_rate": chair["omega_max"],
    }
    for s in config["scanners"]:
        params[f"scanner.{s['name']}.topic"] = f"{s['name']}/scan"
        params[f"scanner.{s['name']}.frame_id"] = s["name"]
        m = s["mount"]
        params[f"scanner.{s['name']}.mount"] = [float(m["x"]), float(m["y"]), float(m["theta"])]
    return str(yaml.safe_dump({"radhar_assist": {"ros__parameters": params}}, sort_keys=False))


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Adds the command's options to `p`."""
    p.add_argument("scenario", metavar="SCENARIO", help="built-in name or scenario YAML")
    p.add_argument(
        "--driver", default="expert", help="driver group, or 'joy': a person's joy topic (default expert)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of every random source (default 0)")
    p.add_argument("--speed", type=float, default=1.0, help="simulated seconds per wall second (default 1)")
    p.add_argument(
        "--cmd-timeout",
        type=float,
        default=0.5,
        help="no cmd_vel for this long stops the motors [s] (default 0.5)",
    )
    p.add_argument("--cmd-vel-stamped", action="store_true", help="cmd_vel is geometry_msgs/TwistStamped")
    p.add_argument(
        "--wait",
        type=float,
        default=30.0,
        help="wait this long for a cmd_vel publisher before driving [s] (default 30)",
    )
    p.add_argument("--max-time", type=float, help="end after this much simulated time [s]")
    p.add_argument("--log", metavar="FILE.mcap", help="write the episode log (MCAP), the scans included")
    p.add_argument("--force", action="store_true", help="overwrite an existing --log file")
    p.add_argument(
        "--print-params", action="store_true", help="print the parameter file for radhar ros assist and exit"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """``radhar ros sim``: parses `argv` (ROS arguments after ``--ros-args``), runs the
    episode on the graph; returns 0 when it ran to its end."""
    args_in = list(sys.argv[1:] if argv is None else argv)
    ros_args = args_in[args_in.index("--ros-args") :] if "--ros-args" in args_in else []
    own = args_in[: len(args_in) - len(ros_args)]
    parser = argparse.ArgumentParser(prog="radhar ros sim", description=__doc__.split("\n\n")[0])
    add_arguments(parser)
    args = parser.parse_args(own)
    if not (math.isfinite(args.speed) and args.speed > 0):
        raise ValueError(f"--speed {args.speed} must be positive")
    if not (math.isfinite(args.cmd_timeout) and args.cmd_timeout > 0):
        raise ValueError(f"--cmd-timeout {args.cmd_timeout} must be positive")
    person = args.driver == "joy"
    if not person and args.driver not in sim.DRIVER_GROUPS:
        raise ValueError(f"--driver {args.driver!r}: a driver group ({', '.join(sim.DRIVER_GROUPS)}) or joy")
    scenario = sim.load_scenario(args.scenario)
    ep = sim.make_episode(scenario, driver="expert" if person else args.driver, seed=args.seed)
    config = json.loads(ep.config())
    if args.print_params:
        print(assist_params(config), end="")
        return 0
    writer = None
    if args.log:
        from radhar.io.outputs import check_file

        check_file(args.log, force=args.force)
    require_ros()
    import rclpy
    from geometry_msgs.msg import Twist, TwistStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Joy, LaserScan

    from .messages import Dropped, JoyAxes, joy_deflection

    rclpy.init(args=["radhar", *ros_args])
    node = rclpy.create_node(NODE_NAME)
    try:
        pub_clock = node.create_publisher(Clock, "/clock", 10)
        pub_odom = node.create_publisher(Odometry, "odom", 10)
        pub_joy = None if person else node.create_publisher(Joy, "joy", 10)
        pub_scan = {
            s["name"]: node.create_publisher(LaserScan, f"{s['name']}/scan", 10) for s in config["scanners"]
        }
        latest: dict[str, Any] = {
            "cmd": None,
            "cmd_at": -math.inf,
            "joy": None,
            "joy_at": -math.inf,
            "bad": 0,
        }

        def on_cmd(msg: Any) -> None:
            tw = msg.twist if args.cmd_vel_stamped else msg
            u = (float(tw.linear.x), float(tw.angular.z))
            if not all(math.isfinite(x) for x in u):
                latest["bad"] += 1
                return
            latest["cmd"], latest["cmd_at"] = u, time.monotonic()

        def on_joy(msg: Any) -> None:
            try:
                latest["joy"], latest["joy_at"] = joy_deflection(msg, JoyAxes()), time.monotonic()
            except Dropped:
                latest["bad"] += 1

        node.create_subscription(TwistStamped if args.cmd_vel_stamped else Twist, "cmd_vel", on_cmd, 10)
        if person:
            node.create_subscription(Joy, "joy", on_joy, 10)
        # Drive once the assistance listens (or after --wait), so that no tick is lost.
        deadline = time.monotonic() + args.wait
        while node.count_publishers(node.resolve_topic_name("cmd_vel")) == 0 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        chair = config["chair"]
        dt = 1.0 / float(config["tick_hz"])
        if args.log:
            from radhar.io.episode_log import EpisodeLogWriter

            writer = EpisodeLogWriter(
                args.log,
                {
                    "scenario": scenario.name,
                    "seed": int(args.seed),
                    "tick_hz": float(config["tick_hz"]),
                    "radhar_version": radhar.__version__,
                    "driver": {} if person else sim.driver_params(args.driver),
                    "policy": "ros",
                    "paths": sim.default_table().paths.array.tolist(),
                    "chair": chair,
                },
            )
        start = time.monotonic()
        status, ticks = "running", 0
        while status == "running" and (args.max_time is None or ep.time < args.max_time - 1e-9):
            now = time.monotonic()
            fresh = now - latest["cmd_at"] <= args.cmd_timeout
            v, w = latest["cmd"] if fresh and latest["cmd"] is not None else (0.0, 0.0)
            command = (
                min(max(v, -chair["v_reverse_max"]), chair["v_max"]),
                min(max(w, -chair["omega_max"]), chair["omega_max"]),
            )
            joystick = None
            if person:
                joystick = latest["joy"] if now - latest["joy_at"] <= 0.5 and latest["joy"] else (0.0, 0.0)
            record = ep.step(joystick=joystick, command=command)
            ticks += 1
            status = record["status"]
            t = float(record["t"])
            pub_clock.publish(Clock(clock=stamp(t)))
            pub_odom.publish(odom_message(t, record["odom"], record["velocity"]))
            if pub_joy is not None:
                pub_joy.publish(joy_message(t, record["joystick"]))
            for s in record.get("scans", []):
                pub_scan[s["name"]].publish(scan_message(s))
            if writer is not None:
                writer.write_tick({k: val for k, val in record.items() if k != "events"})
                for e in record["events"]:
                    writer.write_event(e)
            # Paced to the wall clock, taking cmd_vel while waiting.
            until = start + ticks * dt / args.speed
            while True:
                left = until - time.monotonic()
                rclpy.spin_once(node, timeout_sec=max(left, 0.0))
                if left <= 0:
                    break
        result = {
            "status": status,
            "ticks": ticks,
            "time": ep.time,
            "metrics": ep.metrics(),
            "bad_commands": latest["bad"],
        }
        print(json.dumps(result), flush=True)
    except KeyboardInterrupt:
        return 130
    finally:
        if writer is not None:
            writer.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
