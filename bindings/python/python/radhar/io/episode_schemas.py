"""JSON schemas of the episode-log topics (MCAP schema encoding ``jsonschema``).

Two kinds of schema live here:

* the shapes of Foxglove's well-known message types (``foxglove.PoseInFrame``,
  ``foxglove.PosesInFrame``, ``foxglove.FrameTransform``, ``foxglove.LaserScan``), written
  from their documented fields, so that Foxglove's 3D, plot and raw-message panels know
  the topics;
* radhar's own records (``radhar.EpisodeMeta``, ``radhar.Tick``, ``radhar.Event``), which
  carry the simulator's records losslessly.

:data:`SCHEMAS` maps each schema name to its JSON schema (a plain dict). See
:mod:`radhar.io.episode_log` for the topics and for the rule on non-finite numbers.
"""

from __future__ import annotations

from typing import Any

__all__ = ["EVENT", "NONFINITE_TOKENS", "SCAN", "SCHEMAS", "TICK"]

#: How ``radhar.Tick`` writes non-finite floats (only in ``plans`` and scan ``ranges``).
NONFINITE_TOKENS = ("NaN", "Infinity", "-Infinity")

Schema = dict[str, Any]


def _number(description: str) -> Schema:
    return {"type": "number", "description": description}


def _vector(n: int, description: str) -> Schema:
    return {
        "type": "array",
        "items": {"type": "number"},
        "minItems": n,
        "maxItems": n,
        "description": description,
    }


def _maybe(schema: Schema) -> Schema:
    """The schema or null (an optional tick field written as None)."""
    return {"anyOf": [schema, {"type": "null"}], "description": schema.get("description", "")}


_NONFINITE_NUMBER: Schema = {
    "anyOf": [{"type": "number"}, {"type": "string", "enum": list(NONFINITE_TOKENS)}],
}

_TIME: Schema = {
    "type": "object",
    "title": "foxglove.Time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
    },
    "required": ["sec", "nsec"],
}

_VECTOR3: Schema = {
    "type": "object",
    "title": "foxglove.Vector3",
    "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}},
    "required": ["x", "y", "z"],
}

_QUATERNION: Schema = {
    "type": "object",
    "title": "foxglove.Quaternion",
    "properties": {
        "x": {"type": "number"},
        "y": {"type": "number"},
        "z": {"type": "number"},
        "w": {"type": "number"},
    },
    "required": ["x", "y", "z", "w"],
}

_POSE: Schema = {
    "type": "object",
    "title": "foxglove.Pose",
    "properties": {"position": _VECTOR3, "orientation": _QUATERNION},
    "required": ["position", "orientation"],
}

POSE_IN_FRAME: Schema = {
    "type": "object",
    "title": "foxglove.PoseInFrame",
    "description": "A timestamped pose in a named frame",
    "properties": {"timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE},
    "required": ["timestamp", "frame_id", "pose"],
}

POSES_IN_FRAME: Schema = {
    "type": "object",
    "title": "foxglove.PosesInFrame",
    "description": "An array of timestamped poses in a named frame",
    "properties": {
        "timestamp": _TIME,
        "frame_id": {"type": "string"},
        "poses": {"type": "array", "items": _POSE},
    },
    "required": ["timestamp", "frame_id", "poses"],
}

FRAME_TRANSFORM: Schema = {
    "type": "object",
    "title": "foxglove.FrameTransform",
    "description": "The transform from a parent frame to a child frame",
    "properties": {
        "timestamp": _TIME,
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": _VECTOR3,
        "rotation": _QUATERNION,
    },
    "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"],
}

LASER_SCAN: Schema = {
    "type": "object",
    "title": "foxglove.LaserScan",
    "description": "A single scan from a planar laser range-finder; a null range is no return",
    "properties": {
        "timestamp": _TIME,
        "frame_id": {"type": "string"},
        "pose": _POSE,
        "start_angle": _number("Bearing of the first range [rad]"),
        "end_angle": _number("Bearing of the last range [rad]"),
        "ranges": {"type": "array", "items": {"type": ["number", "null"]}, "description": "[m]"},
        "intensities": {"type": "array", "items": {"type": "number"}},
    },
    "required": ["timestamp", "frame_id", "pose", "start_angle", "end_angle", "ranges", "intensities"],
}

_PATH_ROW = _vector(3, "One path of the set: v [m/s], omega [rad/s], horizon dt [s]")

EPISODE_META: Schema = {
    "type": "object",
    "title": "radhar.EpisodeMeta",
    "description": "What produced the episode; free-form, these keys are typical",
    "properties": {
        "scenario": {"type": "string"},
        "scenario_hash": {"type": "string"},
        "seed": {"type": "integer"},
        "tick_hz": _number("Control rate [Hz]"),
        "radhar_version": {"type": "string"},
        "driver": {"type": "object"},
        "policy": {"type": "string"},
        "paths": {"type": "array", "items": _PATH_ROW},
    },
}

SCAN: Schema = {
    "type": "object",
    "title": "radhar.Scan",
    "properties": {
        "name": {"type": "string", "pattern": "^[A-Za-z0-9_-]+$"},
        "t": _number("Time of the scan [s]"),
        "mount": _vector(3, "Scanner pose in the robot frame: x [m], y [m], theta [rad]"),
        "angle_min": _number("Bearing of the first range in the scanner frame [rad]"),
        "angle_increment": _number("Bearing step between ranges [rad]"),
        "range_max": _number("Largest range the scanner reports [m]"),
        "ranges": {
            "type": "array",
            "items": _NONFINITE_NUMBER,
            "description": "[m]; 'NaN', 'Infinity' or '-Infinity' where the scanner gave no return",
        },
    },
    "required": ["name", "t", "mount", "angle_min", "angle_increment", "range_max", "ranges"],
}

TICK: Schema = {
    "type": "object",
    "title": "radhar.Tick",
    "description": "One control tick of a radhar episode (SI units, robot frame x forward, y left)",
    "properties": {
        "t": _number("Simulation time [s]"),
        "pose": _vector(3, "True world pose: x [m], y [m], theta [rad]"),
        "odom": _vector(3, "Odometry estimate of the world pose: x [m], y [m], theta [rad]"),
        "velocity": _vector(2, "Chair velocity: v [m/s], omega [rad/s]"),
        "joystick": _vector(2, "Joystick deflection: forward, turn (> 0 left), each in [-1, 1]"),
        "user_command": _vector(2, "The driver's joystick mapped to a command: v [m/s], omega [rad/s]"),
        "command": _vector(2, "Executed command: v [m/s], omega [rad/s]"),
        "intended_plan": {"type": "integer", "minimum": -1, "description": "Path index, -1 for none"},
        "status": {"type": "string"},
        "posture": {"type": "string"},
        "people": {
            "type": "array",
            "items": _vector(4, "A person: x [m], y [m], vx [m/s], vy [m/s] in the world frame"),
        },
        "plans": _maybe(
            {
                "type": "array",
                "items": _NONFINITE_NUMBER,
                "description": "Collision-free time of each path [s]",
            }
        ),
        "posterior": _maybe(
            {
                "type": "array",
                "items": {"type": "number", "minimum": 0, "maximum": 1},
                "description": "Probability of each path",
            }
        ),
        "force": _maybe(_vector(2, "Haptic guidance's motor force on the joystick: forward, turn [N]")),
        "aim": _maybe(_vector(2, "Where the driver's hand aims the joystick: forward, turn in [-1, 1]")),
        "hand_force": _maybe(_number("The driver's hand force on the joystick [N]")),
        "scans": _maybe({"type": "array", "items": SCAN}),
        "perception_stale": _maybe({"type": "boolean", "description": "A scanner is overdue"}),
        "clearance": _maybe(_number("Clearance of the true footprint to the world and people [m]")),
        "goal": _maybe({"type": "integer", "minimum": 0, "description": "Index of the goal driven to"}),
        "occupied_cells": _maybe({"type": "integer", "minimum": 0, "description": "Cells of the local grid"}),
    },
    "required": [
        "t",
        "pose",
        "odom",
        "velocity",
        "joystick",
        "user_command",
        "command",
        "intended_plan",
        "status",
        "posture",
        "people",
    ],
}

EVENT: Schema = {
    "type": "object",
    "title": "radhar.Event",
    "description": "Something that happened in the episode (contact, goal, timeout, ...)",
    "properties": {
        "t": _number("Simulation time [s]"),
        "kind": {"type": "string", "minLength": 1},
        "x": _number("Chair position x in the world [m]"),
        "y": _number("Chair position y in the world [m]"),
        "speed": _number("Chair speed [m/s]"),
        "detail": {"type": "string"},
    },
    "required": ["t", "kind", "x", "y", "speed", "detail"],
}

#: Every schema the episode log writes, by MCAP schema name.
SCHEMAS: dict[str, Schema] = {
    "foxglove.PoseInFrame": POSE_IN_FRAME,
    "foxglove.PosesInFrame": POSES_IN_FRAME,
    "foxglove.FrameTransform": FRAME_TRANSFORM,
    "foxglove.LaserScan": LASER_SCAN,
    "radhar.EpisodeMeta": EPISODE_META,
    "radhar.Tick": TICK,
    "radhar.Event": EVENT,
}
