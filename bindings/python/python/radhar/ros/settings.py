"""The settings of the ``radhar_assist`` node: its ROS parameters, their defaults and checks.

Every setting is a ROS parameter, declared with its default so that the node runs with
none given: one scanner on ``scan`` at the origin of ``base_link`` facing forward, the
default chair and footprint, policy ``safety_limiter``. Each is checked at start; a bad
one raises :class:`radhar.ros.ParameterError` naming it, and so does a parameter the node
does not know (a misspelt name would otherwise be ignored silently).

Scanners: ``scanners`` lists their names (default ``["scan"]``); each name ``N`` has
``scanner.N.topic`` (default ``N``, relative, so it remaps), ``scanner.N.frame_id``
(default ``base_link``) and ``scanner.N.mount`` (x [m], y [m], yaw [rad] in the robot
frame, default ``[0, 0, 0]``).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import radhar

from . import ParameterError
from .messages import JoyAxes

__all__ = ["DEFAULTS", "AssistSettings", "ScannerSettings", "build_assistance", "declare_and_read"]

#: Every fixed parameter with its default and what it means (units in brackets).
DEFAULTS: dict[str, tuple[Any, str]] = {
    "policy": ("safety_limiter", "shared-control policy: components joined by + (none, safety_limiter, ...)"),
    "path_set": ("paper_1000", "path set: paper_1000, paper_200 or a CSV file v,omega,horizon"),
    "footprint": (
        "",
        "robot outline [[x, y], ...] [m] in the robot frame (Nav2's form); '' = the default chair",
    ),
    "max_speed": (1.0, "v_max [m/s]"),
    "max_reverse_speed": (0.6, "v_reverse_max [m/s]"),
    "max_turn_rate": (1.0, "omega_max [rad/s]"),
    "scan_timeout": (0.3, "a scanner silent this long brakes the chair [s]"),
    "odom_timeout": (0.3, "odometry silent this long brakes the chair [s]"),
    "joy_timeout": (0.5, "the joystick silent this long brakes the chair [s]"),
    "brake_decel": (1.2, "the safe state's braking ramp, speed [m/s^2]"),
    "brake_turn_decel": (2.0, "the safe state's braking ramp, turn rate [rad/s^2]"),
    "rate": (50.0, "watchdog rate: the safe state's commands and the timeout checks [Hz]"),
    "diagnostics_rate": (1.0, "/diagnostics while nothing changes [Hz]"),
    "scanners": (["scan"], "names of the scanners (each with scanner.NAME.topic, .frame_id, .mount)"),
    "base_frame": ("base_link", "the robot frame: odometry's child_frame_id, the frame of the outputs"),
    "joy_axis_forward": (1, "Joy.axes index of forward"),
    "joy_axis_turn": (0, "Joy.axes index of turn (left positive)"),
    "joy_sign_forward": (1.0, "+1 or -1: the sign of the forward axis"),
    "joy_sign_turn": (1.0, "+1 or -1: the sign of the turn axis"),
    "cmd_vel_stamped": (False, "publish geometry_msgs/TwistStamped instead of Twist"),
    "reach_sectors": (72, "directions of the visual-guidance reach [1]"),
    "config": ("", "more assistance settings as JSON (limiter, deflection, memory, haptic, assist, ...)"),
    "record": ("", "a file to write every decision to (JSON lines); '' = none"),
}

#: Parameters rclpy declares itself.
_ROS_OWN = {"use_sim_time", "start_type_description_service"}


@dataclass(frozen=True)
class ScannerSettings:
    """One scanner: its name, topic, frame and mount (x [m], y [m], yaw [rad])."""

    name: str
    topic: str
    frame_id: str
    mount: tuple[float, float, float]


@dataclass(frozen=True)
class AssistSettings:
    """The node's checked settings (see :data:`DEFAULTS`)."""

    policy: str = "safety_limiter"
    path_set: str = "paper_1000"
    footprint: str = ""
    limits: tuple[float, float, float] = (1.0, 0.6, 1.0)
    scan_timeout: float = 0.3
    odom_timeout: float = 0.3
    joy_timeout: float = 0.5
    brake_decel: float = 1.2
    brake_turn_decel: float = 2.0
    rate: float = 50.0
    diagnostics_rate: float = 1.0
    scanners: tuple[ScannerSettings, ...] = (ScannerSettings("scan", "scan", "base_link", (0.0, 0.0, 0.0)),)
    base_frame: str = "base_link"
    joy: JoyAxes = field(default_factory=JoyAxes)
    cmd_vel_stamped: bool = False
    reach_sectors: int = 72
    config: dict[str, Any] = field(default_factory=dict)
    record: str = ""

    @classmethod
    def from_values(cls, values: dict[str, Any]) -> AssistSettings:
        """Checks the parameter values `values` (names as in :data:`DEFAULTS`, plus
        ``scanner.N.*``; missing ones take their defaults)."""
        v = {k: d for k, (d, _) in DEFAULTS.items()}
        v.update(values)

        def positive(name: str) -> float:
            x = v[name]
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not (math.isfinite(x) and x > 0):
                raise ParameterError(name, f"must be a positive number, got {x!r}")
            return float(x)

        def text(name: str) -> str:
            if not isinstance(v[name], str):
                raise ParameterError(name, f"must be a string, got {v[name]!r}")
            return str(v[name])

        policy = text("policy")
        path_set = text("path_set")
        if path_set not in ("paper_1000", "paper_200") and not os.path.isfile(path_set):
            raise ParameterError("path_set", f"{path_set!r} is neither paper_1000, paper_200 nor a CSV file")
        footprint = text("footprint")
        if footprint:
            _footprint(footprint)
        names = v["scanners"]
        if (
            not isinstance(names, (list, tuple))
            or not names
            or not all(isinstance(n, str) and n for n in names)
        ):
            raise ParameterError("scanners", f"must be a non-empty list of names, got {names!r}")
        if len(set(names)) != len(names):
            raise ParameterError("scanners", f"names a scanner twice: {names!r}")
        scanners = []
        for n in names:
            topic = v.get(f"scanner.{n}.topic", n)
            frame = v.get(f"scanner.{n}.frame_id", "base_link")
            mount = v.get(f"scanner.{n}.mount", [0.0, 0.0, 0.0])
            if not isinstance(topic, str) or not topic:
                raise ParameterError(f"scanner.{n}.topic", f"must be a topic name, got {topic!r}")
            if not isinstance(frame, str) or not frame:
                raise ParameterError(f"scanner.{n}.frame_id", f"must be a frame name, got {frame!r}")
            if not (
                isinstance(mount, (list, tuple))
                and len(mount) == 3
                and all(isinstance(x, (int, float)) and math.isfinite(x) for x in mount)
            ):
                raise ParameterError(f"scanner.{n}.mount", f"must be [x, y, yaw] [m, m, rad], got {mount!r}")
            scanners.append(
                ScannerSettings(n, topic, frame, (float(mount[0]), float(mount[1]), float(mount[2])))
            )
        axes = []
        for name in ("joy_axis_forward", "joy_axis_turn"):
            a = v[name]
            if isinstance(a, bool) or not isinstance(a, int) or a < 0:
                raise ParameterError(name, f"must be an axis index >= 0, got {a!r}")
            axes.append(a)
        if axes[0] == axes[1]:
            raise ParameterError("joy_axis_turn", f"is the forward axis too ({axes[0]})")
        signs = []
        for name in ("joy_sign_forward", "joy_sign_turn"):
            if v[name] not in (1, -1, 1.0, -1.0) or isinstance(v[name], bool):
                raise ParameterError(name, f"must be 1 or -1, got {v[name]!r}")
            signs.append(float(v[name]))
        sectors = v["reach_sectors"]
        if isinstance(sectors, bool) or not isinstance(sectors, int) or not 1 <= sectors <= 3600:
            raise ParameterError("reach_sectors", f"must be a count in 1..3600, got {sectors!r}")
        stamped = v["cmd_vel_stamped"]
        if not isinstance(stamped, bool):
            raise ParameterError("cmd_vel_stamped", f"must be true or false, got {stamped!r}")
        config_text = text("config")
        config: dict[str, Any] = {}
        if config_text.strip():
            try:
                config = json.loads(config_text)
            except json.JSONDecodeError as e:
                raise ParameterError("config", f"is not JSON: {e}") from None
            if not isinstance(config, dict):
                raise ParameterError("config", "must be a JSON object of assistance settings")
            for own in ("policy", "limits", "stale_after"):
                if own in config:
                    raise ParameterError("config", f"sets {own!r}, which is a parameter of its own")
        record = text("record")
        if record:
            folder = os.path.dirname(os.path.abspath(record))
            if not os.path.isdir(folder) or not os.access(folder, os.W_OK):
                raise ParameterError(
                    "record", f"{record}: its folder {folder} does not exist or is not writable"
                )
        base = text("base_frame")
        if not base:
            raise ParameterError("base_frame", "must name the robot frame")
        settings = cls(
            policy=policy,
            path_set=path_set,
            footprint=footprint,
            limits=(positive("max_speed"), positive("max_reverse_speed"), positive("max_turn_rate")),
            scan_timeout=positive("scan_timeout"),
            odom_timeout=positive("odom_timeout"),
            joy_timeout=positive("joy_timeout"),
            brake_decel=positive("brake_decel"),
            brake_turn_decel=positive("brake_turn_decel"),
            rate=positive("rate"),
            diagnostics_rate=positive("diagnostics_rate"),
            scanners=tuple(scanners),
            base_frame=base,
            joy=JoyAxes(axes[0], axes[1], signs[0], signs[1]),
            cmd_vel_stamped=stamped,
            reach_sectors=sectors,
            config=config,
            record=record,
        )
        return settings

    def assistance_config(self) -> dict[str, Any]:
        """The settings of :class:`radhar.Assistance`: ``config`` with the policy, the
        chair's limits and the scans' staleness (the scan timeout) set."""
        return {
            **self.config,
            "policy": self.policy,
            "limits": list(self.limits),
            "stale_after": self.scan_timeout,
        }


def _footprint(text: str) -> radhar.Footprint:
    try:
        vertices = json.loads(text)
        fp = radhar.Footprint.from_vertices(np.asarray(vertices, dtype=np.float64))
    except (json.JSONDecodeError, ValueError, TypeError) as e:
        raise ParameterError("footprint", f"must be [[x, y], ...] in metres, a convex outline: {e}") from None
    return fp


def build_assistance(settings: AssistSettings) -> tuple[radhar.Assistance, radhar.CollisionTable]:
    """The assistance pipeline and its collision table for `settings` (the table takes
    about a second to build); a setting the core refuses raises ParameterError."""
    from radhar import sim

    if settings.path_set == "paper_1000" and not settings.footprint:
        table = sim.default_table()
    else:
        from radhar.cli import grid_for
        from radhar.io.tables import read_paths_csv

        if settings.path_set == "paper_1000":
            paths = radhar.PathSet.paper_1000()
        elif settings.path_set == "paper_200":
            paths = radhar.PathSet.paper_200()
        else:
            try:
                paths = radhar.PathSet(read_paths_csv(settings.path_set))
            except ValueError as e:
                raise ParameterError("path_set", str(e)) from None
        fp = _footprint(settings.footprint) if settings.footprint else radhar.Footprint.wheelchair()
        grid = radhar.GridSpec.paper() if not settings.footprint else grid_for(paths.array, fp, 0.02)
        table = radhar.CollisionTable.build(paths, [fp], grid)
    try:
        assist = radhar.Assistance(table, settings.assistance_config())
    except radhar.ConfigError as e:
        name = "policy" if "policy" in str(e) else "config"
        raise ParameterError(name, str(e)) from None
    return assist, table


def declare_and_read(node: Any) -> AssistSettings:
    """Declares every parameter on the rclpy `node` with its default, reads and checks
    them; raises ParameterError naming a bad or unknown one."""
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.exceptions import InvalidParameterTypeException, ParameterException

    values: dict[str, Any] = {}

    def declare(name: str, default: Any, doc: str) -> None:
        try:
            # Typed by the checks below (so that 1 is as good as 1.0), not by rclpy.
            p = node.declare_parameter(
                name, default, ParameterDescriptor(description=doc, dynamic_typing=True)
            )
        except InvalidParameterTypeException as e:
            raise ParameterError(name, f"has the wrong type ({e}); default {default!r}") from None
        except ParameterException as e:
            raise ParameterError(name, str(e)) from None
        values[name] = p.value

    for name, (default, doc) in DEFAULTS.items():
        declare(name, default, doc)
    names = values["scanners"]
    if isinstance(names, (list, tuple)):
        for n in names:
            if not isinstance(n, str) or not n:
                continue
            declare(f"scanner.{n}.topic", n, f"topic of scanner {n}")
            declare(f"scanner.{n}.frame_id", "base_link", f"frame_id of scanner {n}'s scans")
            declare(f"scanner.{n}.mount", [0.0, 0.0, 0.0], f"mount of scanner {n}: x [m], y [m], yaw [rad]")
    overrides = set(getattr(node, "_parameter_overrides", {}))
    unknown = sorted(
        overrides - set(values) - _ROS_OWN - {n for n in overrides if n.startswith("qos_overrides.")}
    )
    if unknown:
        known = ", ".join(sorted(DEFAULTS))
        raise ParameterError(
            unknown[0], f"is not a parameter of radhar_assist (parameters: {known}, scanner.NAME.*)"
        )
    return AssistSettings.from_values(values)
