"""ROS 2 messages read into the assistance's inputs, each checked: a message that cannot be
acted on raises :class:`Dropped` with the reason it is counted under.

The readers take the message objects duck-typed (rclpy's and the ``rosbags`` library's
classes have the same fields), so that the node and the bag converter read messages the
same way. Conventions: REP 103 (x forward, y left, yaw counter-clockwise), REP 105 frames,
and ``sensor_msgs/Joy`` with ``axes[1]`` forward positive and ``axes[0]`` turn left
positive by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "Dropped",
    "JoyAxes",
    "OdomReading",
    "joy_deflection",
    "odom_reading",
    "scan_reading",
    "stamp_key",
    "stamp_seconds",
    "yaw_of",
]


class Dropped(ValueError):
    """A message that is not acted on; ``reason`` is the short name it is counted under
    (``nan_range``, ``wrong_size``, ``unknown_frame``, ...), the text says more."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


def stamp_seconds(stamp: Any) -> float:
    """A ``builtin_interfaces/Time`` as seconds [s]."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def stamp_key(stamp: Any) -> tuple[int, int]:
    """A stamp as exact integers (sec, nanosec), to match messages by it."""
    return (int(stamp.sec), int(stamp.nanosec))


def yaw_of(q: Any) -> float:
    """Heading [rad] of a quaternion (x, y, z, w) about z."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def scan_reading(msg: Any, *, frame_id: str, mount: tuple[float, float, float]) -> dict[str, Any]:
    """A ``sensor_msgs/LaserScan`` as one scan of :meth:`radhar.Assistance.update`.

    Ranges below ``range_min`` or above ``range_max`` are no return (REP 117: a driver
    marks an invalid beam that way), ``inf`` is no return. Dropped: a frame other than
    `frame_id`, NaN or negative ranges, a beam count that does not fit the angles, bad
    geometry.
    """
    if msg.header.frame_id != frame_id:
        raise Dropped("unknown_frame", f"scan in frame {msg.header.frame_id!r}, expected {frame_id!r}")
    ranges = np.asarray(msg.ranges, dtype=np.float32)
    n = ranges.size
    a0, a1, inc = float(msg.angle_min), float(msg.angle_max), float(msg.angle_increment)
    rmin, rmax = float(msg.range_min), float(msg.range_max)
    if not all(math.isfinite(x) for x in (a0, a1, inc, rmin, rmax)) or inc == 0.0 or rmax <= 0.0:
        raise Dropped("bad_geometry", f"angles ({a0}, {a1}, {inc}) rad, ranges [{rmin}, {rmax}] m")
    expected = round((a1 - a0) / inc) + 1
    if n == 0 or abs(n - expected) > 1:
        raise Dropped("wrong_size", f"{n} ranges, but the angles give {expected}")
    if np.isnan(ranges).any():
        raise Dropped("nan_range", f"range {int(np.flatnonzero(np.isnan(ranges))[0])} is NaN")
    if (ranges < 0).any():
        raise Dropped("negative_range", f"range {int(np.flatnonzero(ranges < 0)[0])} is negative")
    out_of_range = ranges < rmin
    if out_of_range.any():
        ranges = np.where(out_of_range, np.float32(np.inf), ranges)
    t = stamp_seconds(msg.header.stamp)
    if not (math.isfinite(t) and t >= 0):
        raise Dropped("bad_stamp", f"stamp {t} s")
    return {"t": t, "ranges": ranges, "angle_min": a0, "increment": inc, "range_max": rmax, "mount": mount}


@dataclass(frozen=True)
class OdomReading:
    """One odometry message: the pose in the odometry frame [m, m, rad], the velocity
    (v [m/s], ω [rad/s]) and its time [s]."""

    t: float
    pose: tuple[float, float, float]
    velocity: tuple[float, float]


def odom_reading(msg: Any, *, base_frame: str) -> OdomReading:
    """A ``nav_msgs/Odometry`` of the robot frame `base_frame` (its ``child_frame_id``);
    dropped: another frame, or a non-finite pose or twist."""
    if msg.child_frame_id != base_frame:
        raise Dropped("unknown_frame", f"odometry of {msg.child_frame_id!r}, expected {base_frame!r}")
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    tw = msg.twist.twist
    values = (p.x, p.y, q.x, q.y, q.z, q.w, tw.linear.x, tw.angular.z)
    if not all(math.isfinite(v) for v in values):
        raise Dropped("not_finite", "odometry pose or twist")
    if abs(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1.0) > 1e-3:
        raise Dropped("bad_quaternion", f"orientation ({q.x}, {q.y}, {q.z}, {q.w}) is not a unit quaternion")
    t = stamp_seconds(msg.header.stamp)
    return OdomReading(t, (float(p.x), float(p.y), yaw_of(q)), (float(tw.linear.x), float(tw.angular.z)))


@dataclass(frozen=True)
class JoyAxes:
    """Which ``Joy.axes`` drive (forward, turn) and their signs (+1 or -1)."""

    forward: int = 1
    turn: int = 0
    forward_sign: float = 1.0
    turn_sign: float = 1.0


def joy_deflection(msg: Any, axes: JoyAxes) -> tuple[float, float]:
    """A ``sensor_msgs/Joy`` as the deflection (forward, turn) in [-1, 1] (turn > 0 is
    left); dropped: too few axes, non-finite or out-of-range values."""
    values = msg.axes
    need = max(axes.forward, axes.turn) + 1
    if len(values) < need:
        raise Dropped("wrong_size", f"{len(values)} joystick axes, need {need}")
    u = (axes.forward_sign * float(values[axes.forward]), axes.turn_sign * float(values[axes.turn]))
    if not all(math.isfinite(x) for x in u):
        raise Dropped("not_finite", f"joystick {u}")
    if not all(abs(x) <= 1.0 for x in u):
        raise Dropped("out_of_range", f"joystick {u} outside [-1, 1]")
    return u
