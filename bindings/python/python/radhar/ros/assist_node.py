"""The ``radhar_assist`` node: :class:`radhar.Assistance` on a ROS 2 graph.

In: each scanner's ``sensor_msgs/LaserScan`` (``scan`` by default), ``odom``
(``nav_msgs/Odometry``) and ``joy`` (``sensor_msgs/Joy``). Every valid scan triggers a
decision: one :meth:`radhar.Assistance.update` at the time of its newest input (the
latest stamp among the scans and the odometry) on the latest of every input, and its
command is published at once, so that a scan's command leaves as soon as it is computed;
the decision rate is the scanners' combined rate. Each scan is placed at the odometry pose
nearest its stamp (of the last 64), so that the chair's motion since it was taken is
carried by the local grid.

Out (names relative, so they remap): ``cmd_vel`` (``geometry_msgs/Twist``, or
``TwistStamped`` with ``cmd_vel_stamped``; stamped with the decision's time),
``haptic_force`` (``geometry_msgs/Vector3Stamped``: x the forward, y the turn force of
the haptic guidance [N]), ``plan`` (``nav_msgs/Path``: the recognised plan's arc in the
robot frame, under ``plan_assist``), ``reach`` (``sensor_msgs/LaserScan``: the
visual-guidance free reach [m] per direction around the chair, -π to π, so that RViz and
Foxglove draw it), ``limit`` (``std_msgs/String``: what the limiter did: free, slowed,
deflected, blocked, ...; ``braking`` in the safe state) and ``/diagnostics``.

Safe state: a scanner or the odometry silent for longer than its timeout, or the
joystick for longer than its own (timed on the computer's steady clock, from each
message's arrival), and the node stops deciding: a watchdog at ``rate`` publishes a
braking ramp from the last command to zero (at ``brake_decel`` and
``brake_turn_decel``; each command is what the ramp reaches one period later, the time it
is in force) and an ERROR diagnostic that names the silent input. It never publishes a
command computed from stale data. A message that cannot be acted on (NaN ranges, a
wrong size, a frame it was not told about) is dropped and counted
(``/diagnostics``).
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections import Counter, deque
from collections.abc import Sequence
from typing import IO, Any

import numpy as np

import radhar

from . import ParameterError, require_ros
from .messages import Dropped, joy_deflection, odom_reading, scan_reading, stamp_key
from .settings import AssistSettings, build_assistance, declare_and_read

__all__ = ["AssistNode", "braking_ramp", "main", "plan_poses"]

NODE_NAME = "radhar_assist"


def braking_ramp(
    start: tuple[float, float], elapsed: float, decel: float, turn_decel: float
) -> tuple[float, float]:
    """The braking ramp's command `elapsed` [s] after it began from `start` (v [m/s],
    ω [rad/s]): both fall together, linearly, to zero after the longer of |v|/`decel`
    and |ω|/`turn_decel` [s]."""
    v, w = start
    span = max(abs(v) / decel, abs(w) / turn_decel)
    if span <= 0.0 or elapsed >= span:
        return (0.0, 0.0)
    k = 1.0 - max(elapsed, 0.0) / span
    return (v * k, w * k)


def plan_poses(v: float, omega: float, horizon: float, step: float = 0.1) -> np.ndarray:
    """The arc of a plan (v [m/s], ω [rad/s] for `horizon` [s]) from the robot frame's
    origin, every `step` [s]: rows (x [m], y [m], yaw [rad])."""
    t = np.append(np.arange(0.0, horizon, step), horizon)
    yaw = omega * t
    if abs(omega) < 1e-9:
        x, y = v * t, np.zeros_like(t)
    else:
        x, y = v / omega * np.sin(yaw), v / omega * (1.0 - np.cos(yaw))
    return np.c_[x, y, yaw]


class AssistNode:
    """The node's state and callbacks around one rclpy `node` (see the module doc)."""

    def __init__(self, node: Any, settings: AssistSettings) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Twist, TwistStamped, Vector3Stamped
        from nav_msgs.msg import Odometry, Path
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import Joy, LaserScan
        from std_msgs.msg import String

        self.node = node
        self.s = settings
        self.assist, self.table = build_assistance(settings)
        self.paths = self.table.paths.array
        n = len(settings.scanners)
        self.scans: list[dict[str, Any] | None] = [None] * n
        self.scan_keys: list[tuple[int, int] | None] = [None] * n
        self.scan_arrival: list[float | None] = [None] * n
        self.odom: Any = None
        # Recent odometry, to place each scan at the odometry pose nearest its stamp (the
        # local grid carries it to the pose now).
        self.odom_history: deque[tuple[float, tuple[int, int], Any]] = deque(maxlen=64)
        self.scan_pose_keys: list[tuple[int, int] | None] = [None] * n
        self.odom_key: tuple[int, int] | None = None
        self.odom_arrival: float | None = None
        self.joy: tuple[float, float] | None = None
        self.joy_key: tuple[int, int] | None = None
        self.joy_arrival: float | None = None
        self.dropped: Counter[str] = Counter()
        self.decisions = 0
        self.last_command = (0.0, 0.0)
        self.safe_since: float | None = None  # steady time [s] the ramp starts from
        self.safe_from = (0.0, 0.0)
        self.safe_reason = "starting: no input yet"
        self.last_out: dict[str, Any] = {}
        self.resets = 0
        self.record: IO[str] | None = open(settings.record, "w") if settings.record else None  # noqa: SIM115
        self._last_diag = 0.0

        self.pub_cmd = node.create_publisher(
            TwistStamped if settings.cmd_vel_stamped else Twist, "cmd_vel", 10
        )
        self._twist_stamped = TwistStamped
        self._twist = Twist
        self.pub_force = node.create_publisher(Vector3Stamped, "haptic_force", 10)
        self._vec = Vector3Stamped
        self.pub_plan = node.create_publisher(Path, "plan", 10)
        self.pub_reach = node.create_publisher(LaserScan, "reach", 10)
        self._scan_msg = LaserScan
        self.pub_limit = node.create_publisher(String, "limit", 10)
        self._string = String
        self.pub_diag = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        for k, sc in enumerate(settings.scanners):
            node.create_subscription(
                LaserScan, sc.topic, lambda m, k=k: self.on_scan(k, m), qos_profile_sensor_data
            )
        node.create_subscription(Odometry, "odom", self.on_odom, qos_profile_sensor_data)
        node.create_subscription(Joy, "joy", self.on_joy, qos_profile_sensor_data)
        from rclpy.clock import Clock, ClockType

        # The watchdog runs on the steady clock: it must fire when a simulator's /clock stops too.
        node.create_timer(
            1.0 / settings.rate, self.on_watchdog, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    # ------------------------------------------------------------------ inputs

    def _drop(self, topic: str, e: Dropped) -> None:
        self.dropped[e.reason] += 1
        total = sum(self.dropped.values())
        if total <= 10 or total % 100 == 0:
            self.node.get_logger().warning(f"dropped a message on {topic} ({total} so far): {e}")

    def on_scan(self, k: int, msg: Any) -> None:
        arrival = time.monotonic()
        sc = self.s.scanners[k]
        try:
            scan = scan_reading(msg, frame_id=sc.frame_id, mount=sc.mount)
        except Dropped as e:
            self._drop(sc.topic, e)
            return
        nearest = min(self.odom_history, key=lambda o: abs(o[0] - scan["t"]), default=None)
        if nearest is not None:
            scan["pose"] = nearest[2].pose
            self.scan_pose_keys[k] = nearest[1]
        self.scans[k] = scan
        self.scan_keys[k] = stamp_key(msg.header.stamp)
        self.scan_arrival[k] = arrival
        self.decide(arrival)

    def on_odom(self, msg: Any) -> None:
        arrival = time.monotonic()
        try:
            self.odom = odom_reading(msg, base_frame=self.s.base_frame)
        except Dropped as e:
            self._drop("odom", e)
            return
        self.odom_key = stamp_key(msg.header.stamp)
        self.odom_arrival = arrival
        self.odom_history.append((self.odom.t, self.odom_key, self.odom))

    def on_joy(self, msg: Any) -> None:
        arrival = time.monotonic()
        try:
            self.joy = joy_deflection(msg, self.s.joy)
        except Dropped as e:
            self._drop("joy", e)
            return
        self.joy_key = stamp_key(msg.header.stamp)
        self.joy_arrival = arrival

    def silent(self, now: float) -> str:
        """Which input is missing or silent for longer than its timeout at steady time
        `now` [s] ("" when every one is fresh)."""
        for sc, a in zip(self.s.scanners, self.scan_arrival):
            if a is None:
                return f"no scan yet on {sc.topic}"
            if now - a > self.s.scan_timeout:
                return f"no scan on {sc.topic} for {now - a:.2f} s (timeout {self.s.scan_timeout} s)"
        if self.odom_arrival is None:
            return "no odometry yet"
        if now - self.odom_arrival > self.s.odom_timeout:
            return f"no odometry for {now - self.odom_arrival:.2f} s (timeout {self.s.odom_timeout} s)"
        if self.joy_arrival is None:
            return "no joystick yet"
        if now - self.joy_arrival > self.s.joy_timeout:
            return f"no joystick for {now - self.joy_arrival:.2f} s (timeout {self.s.joy_timeout} s)"
        return ""

    def _deadline(self) -> float:
        """When the first input went (or goes) silent, on the steady clock [s]."""
        times = [a + self.s.scan_timeout for a in self.scan_arrival if a is not None]
        if self.odom_arrival is not None:
            times.append(self.odom_arrival + self.s.odom_timeout)
        if self.joy_arrival is not None:
            times.append(self.joy_arrival + self.s.joy_timeout)
        return min(times) if len(times) == len(self.scan_arrival) + 2 else time.monotonic()

    # ------------------------------------------------------------------ decisions

    def decide(self, arrival: float) -> None:
        """One decision on the latest inputs, triggered by a scan that arrived at steady
        time `arrival` [s]; in the safe state, none (the watchdog brakes)."""
        reason = self.silent(arrival)
        if reason:
            self._enter_safe(reason, arrival)
            return
        odom, joy = self.odom, self.joy
        assert joy is not None  # silent() said every input is there
        t = max([odom.t] + [s["t"] for s in self.scans if s is not None])
        out = self.assist.update(t, odom.pose, joy, self.scans, velocity=odom.velocity)
        if out["status"] == "invalid_input" and out["error"].startswith("time went backwards"):
            # The inputs' clock jumped back (a simulator or a bag started again): a new drive.
            self.resets += 1
            self.node.get_logger().warning(f"{out['error']}: starting afresh")
            self.assist.reset()
            out = self.assist.update(t, odom.pose, joy, self.scans, velocity=odom.velocity)
        command = (float(out["command"][0]), float(out["command"][1]))
        if self.safe_since is not None:
            self.node.get_logger().info(f"inputs back after: {self.safe_reason}")
            self.safe_since = None
            self.safe_reason = ""
            self._publish_diagnostics(force=True)
        self._publish_command(command, t)
        # The node's latency: from the scan's callback to its command's publication.
        latency_us = (time.monotonic() - arrival) * 1e6
        self.decisions += 1
        self.last_out = out
        self.last_command = command
        self._publish_outputs(out, t)
        if self.record is not None:
            self._record("assist", t, command, out, latency_us)

    def _enter_safe(self, reason: str, now: float) -> None:
        if self.safe_since is None:
            self.safe_since = min(self._deadline(), now)
            self.safe_from = self.last_command
            self.safe_reason = reason
            self.node.get_logger().error(f"safe state, braking to a stop: {reason}")
            self._publish_diagnostics(force=True)
        else:
            self.safe_reason = reason

    def on_watchdog(self) -> None:
        now = time.monotonic()
        reason = self.silent(now)
        if reason:
            self._enter_safe(reason, now)
        if self.safe_since is not None:
            assert self.safe_since is not None
            # The command in force until the next watchdog tick: the ramp one period on.
            elapsed = now - self.safe_since + 1.0 / self.s.rate
            command = braking_ramp(self.safe_from, elapsed, self.s.brake_decel, self.s.brake_turn_decel)
            t = self.node.get_clock().now().nanoseconds * 1e-9
            self._publish_command(command, t)
            self.last_command = command
            limit = self._string()
            limit.data = "braking"
            self.pub_limit.publish(limit)
            if self.record is not None:
                self._record("safe", t, command, None)
        self._publish_diagnostics()

    # ------------------------------------------------------------------ outputs

    def _stamp(self, t: float) -> Any:
        from builtin_interfaces.msg import Time

        sec = math.floor(t)
        return Time(sec=int(sec), nanosec=min(round((t - sec) * 1e9), 999_999_999))

    def _publish_command(self, command: tuple[float, float], t: float) -> None:
        if self.s.cmd_vel_stamped:
            msg = self._twist_stamped()
            msg.header.stamp = self._stamp(t)
            msg.header.frame_id = self.s.base_frame
            tw = msg.twist
        else:
            msg = self._twist()
            tw = msg
        tw.linear.x, tw.angular.z = command
        self.pub_cmd.publish(msg)

    def _publish_outputs(self, out: dict[str, Any], t: float) -> None:
        stamp = self._stamp(t)
        f = self._vec()
        f.header.stamp, f.header.frame_id = stamp, self.s.base_frame
        f.vector.x, f.vector.y = float(out["force"][0]), float(out["force"][1])
        self.pub_force.publish(f)
        limit = self._string()
        limit.data = out["limit"] or ("braking" if out["status"] != "assisting" else "none")
        self.pub_limit.publish(limit)
        if self.pub_plan.get_subscription_count() and out["plan"] is not None:
            self.pub_plan.publish(self._plan_msg(int(out["plan"]), stamp))
        if self.pub_reach.get_subscription_count():
            screen = out["screen"]
            if not screen:
                screen = radhar.visual_guidance(self.table.paths, out["free_time"], self.s.reach_sectors)
            self.pub_reach.publish(self._reach_msg(np.asarray(screen, dtype=np.float32), stamp))

    def _plan_msg(self, k: int, stamp: Any) -> Any:
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Path

        v, w, horizon = (float(x) for x in self.paths[k])
        msg = Path()
        msg.header.stamp, msg.header.frame_id = stamp, self.s.base_frame
        for x, y, yaw in plan_poses(v, w, horizon):
            p = PoseStamped()
            p.header = msg.header
            p.pose.position.x, p.pose.position.y = float(x), float(y)
            p.pose.orientation.z, p.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
            msg.poses.append(p)
        return msg

    def _reach_msg(self, reach: np.ndarray, stamp: Any) -> Any:
        n = reach.size
        msg = self._scan_msg()
        msg.header.stamp, msg.header.frame_id = stamp, self.s.base_frame
        # Sector s covers [-π + s·2π/n, -π + (s+1)·2π/n): its ray is at its middle.
        msg.angle_increment = 2 * math.pi / n
        msg.angle_min = -math.pi + msg.angle_increment / 2
        msg.angle_max = msg.angle_min + (n - 1) * msg.angle_increment
        msg.range_min = 0.0
        msg.range_max = float(max(reach.max(initial=0.0), 0.01))
        msg.ranges = reach.tolist()
        return msg

    def _publish_diagnostics(self, force: bool = False) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        now = time.monotonic()
        if not force and now - self._last_diag < 1.0 / self.s.diagnostics_rate:
            return
        self._last_diag = now
        st = DiagnosticStatus()
        st.name = f"{NODE_NAME}: assistance"
        st.hardware_id = "radhar"
        if self.safe_since is not None:
            st.level, st.message = DiagnosticStatus.ERROR, f"braking to a stop: {self.safe_reason}"
        elif self.last_out.get("status", "assisting") != "assisting":
            st.level = DiagnosticStatus.WARN
            st.message = f"{self.last_out['status']}: {self.last_out['why']} {self.last_out['error']}".strip()
        elif self.dropped:
            st.level, st.message = (
                DiagnosticStatus.WARN,
                f"assisting; dropped {sum(self.dropped.values())} messages",
            )
        else:
            st.level, st.message = DiagnosticStatus.OK, "assisting"
        values = {
            "policy": self.s.policy,
            "decisions": str(self.decisions),
            "dropped": str(sum(self.dropped.values())),
            "status": str(self.last_out.get("status", "")),
            "why": str(self.last_out.get("why", "")),
            "limit": str(self.last_out.get("limit", "")),
            "restarts": str(self.resets),
        }
        values.update({f"dropped.{k}": str(n) for k, n in sorted(self.dropped.items())})
        st.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = [st]
        self.pub_diag.publish(msg)

    def _record(
        self,
        kind: str,
        t: float,
        command: tuple[float, float],
        out: dict[str, Any] | None,
        latency_us: float | None = None,
    ) -> None:
        assert self.record is not None
        row: dict[str, Any] = {"kind": kind, "t": t, "command": list(command)}
        if out is not None:
            row.update(
                latency_us=latency_us,
                odom=self.odom_key,
                joy=self.joy_key,
                scans=self.scan_keys,
                scan_poses=self.scan_pose_keys,
                status=out["status"],
                limit=out["limit"],
            )
        self.record.write(json.dumps(row) + "\n")

    def close(self) -> None:
        """Flushes the decision record."""
        if self.record is not None:
            self.record.close()
            self.record = None


def main(argv: Sequence[str] | None = None) -> int:
    """``radhar ros assist [--ros-args ...]``: runs the node until Ctrl-C or SIGTERM;
    returns 2 (a bad parameter, named) or 0."""
    require_ros()
    import signal

    import rclpy
    from rclpy.executors import ExternalShutdownException

    args = list(sys.argv[1:] if argv is None else argv)
    try:
        rclpy.init(args=["radhar", *args])
    except Exception as e:  # noqa: BLE001 - rclpy's RCLError (not importable before init): bad ROS arguments
        print(f"radhar ros assist: error: the ROS arguments {args}: {e}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    node = rclpy.create_node(NODE_NAME)
    assist: AssistNode | None = None
    try:
        try:
            settings = declare_and_read(node)
            assist = AssistNode(node, settings)
        except ParameterError as e:
            print(f"radhar ros assist: error: {e}", file=sys.stderr)
            return 2
        node.get_logger().info(
            f"ready: policy {settings.policy}, scanners "
            + ", ".join(f"{s.name} on {node.resolve_topic_name(s.topic)}" for s in settings.scanners)
        )
        print("radhar_assist: ready", flush=True)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if assist is not None:
            assist.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
