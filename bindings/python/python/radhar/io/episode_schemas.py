"""JSON schemas of the episode-log topics (MCAP schema encoding ``jsonschema``).

Two kinds of schema live here:

* the shapes of Foxglove's well-known message types (``foxglove.PoseInFrame``,
  ``foxglove.PosesInFrame``, ``foxglove.FrameTransform``, ``foxglove.LaserScan``), written
  from their documented fields, so that Foxglove's 3D, plot and raw-message panels know
  the topics;
* radhar's own records (``radhar.EpisodeMeta``, ``radhar.Tick``, ``radhar.Event``), which
  carry the simulator's records losslessly; ``radhar.Tick`` is built from the core's
  list of the tick record's fields (``radhar::sim::TICK_FIELDS``, ``_core.TICK_FIELDS``),
  the one definition of the record.

:data:`SCHEMAS` maps each schema name to its JSON schema (a plain dict) for the log
format this version writes (:data:`LOG_FORMAT`); :data:`SCHEMAS_BY_FORMAT` has those of
every format it writes. They differ only in ``radhar.Tick``'s ``plans`` and
``posterior``: JSON arrays in format 1, packed floats (:data:`PACKED_DTYPES`) in format
2. See :mod:`radhar.io.episode_log` for the topics, the formats and the rule on
non-finite numbers.
"""

from __future__ import annotations

from typing import Any

from radhar import _core

__all__ = [
    "EVENT",
    "LOG_FORMAT",
    "NONFINITE_TOKENS",
    "PACKED_DTYPES",
    "SCAN",
    "SCHEMAS",
    "SCHEMAS_BY_FORMAT",
    "TICK",
]

#: The episode-log format this version writes (the meta's ``radhar_log``; a log
#: without it is format 1): 1 has ``plans`` and ``posterior`` as JSON arrays, 2 as
#: packed little-endian floats in base64, a third of the bytes and no float parsing.
LOG_FORMAT = 2

#: How format 1's ``radhar.Tick`` writes non-finite floats (in ``plans`` and scan
#: ``ranges``; format 2 only in scan ``ranges``).
NONFINITE_TOKENS = ("NaN", "Infinity", "-Infinity")

#: The dtypes (numpy's names, little-endian) a packed tick field may have in format 2:
#: ``plans`` are the core's float32 (float64 only for values float32 does not hold),
#: ``posterior`` float64.
PACKED_DTYPES = {"plans": ("<f4", "<f8"), "posterior": ("<f8",)}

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
        "radhar_log": {
            "type": "integer",
            "minimum": 1,
            "description": "Episode-log format, set by the writer (2: plans and posterior packed "
            "as base64 of little-endian floats); a log without it is format 1 (JSON arrays)",
        },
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


def _entry_bound(x: float) -> float | int:
    """A bound as the schema writes it (0, not 0.0)."""
    return int(x) if float(x).is_integer() else x


def _packed(dtypes: tuple[str, ...], doc: str) -> Schema:
    """A float array of format 2: its values' bytes in base64 (RFC 4648, padded)."""
    return {
        "type": "object",
        "title": "radhar.PackedFloats",
        "description": f"{doc}; the array packed: base64 of its little-endian float bytes",
        "properties": {
            "dtype": {
                "type": "string",
                "enum": list(dtypes),
                "description": "numpy dtype of the values: '<f4' float32, '<f8' float64",
            },
            "base64": {
                "type": "string",
                "contentEncoding": "base64",
                "description": "the values' bytes, little-endian, in base64 (NaN and infinities as IEEE 754)",
            },
        },
        "required": ["dtype", "base64"],
    }


def _field_schema(
    kind: str, n: int, lo: float | None, hi: float | None, doc: str, log_format: int = LOG_FORMAT
) -> Schema:
    """The JSON schema of one tick field of the core's kind (``radhar::sim::TickKind``)
    in log format `log_format`. Bounds of integers and of probabilities are in the
    schema; those of reals only in the log's checks."""
    if log_format >= 2 and kind in PACKED_DTYPES:
        return _packed(PACKED_DTYPES[kind], doc)
    if kind == "number":
        return _number(doc)
    if kind == "vector":
        return _vector(n, doc)
    if kind in ("integer", "plan_index"):
        out: Schema = {"type": "integer"}
        if lo is not None:
            out["minimum"] = _entry_bound(lo)
        return {**out, "description": doc}
    if kind == "text":
        return {"type": "string", **({"description": doc} if doc else {})}
    if kind == "flag":
        return {"type": "boolean", "description": doc}
    if kind == "people":
        return {"type": "array", "items": _vector(4, doc)}
    if kind == "plans":
        return {"type": "array", "items": _NONFINITE_NUMBER, "description": doc}
    if kind == "posterior":
        bounds = {"minimum": _entry_bound(lo or 0.0), "maximum": _entry_bound(1.0 if hi is None else hi)}
        return {"type": "array", "items": {"type": "number", **bounds}, "description": doc}
    if kind == "scans":
        return {"type": "array", "items": SCAN}
    raise AssertionError(f"tick field kind {kind!r} unknown to this module")  # pragma: no cover


def _tick_schema(log_format: int = LOG_FORMAT) -> Schema:
    """``radhar.Tick`` of log format `log_format` from the core's one list of the tick
    record's fields (``radhar::sim::TICK_FIELDS``): an optional field is its schema or null."""
    properties: dict[str, Schema] = {}
    for name, kind, n, _entries, required, lo, hi, doc in _core.TICK_FIELDS:
        schema = _field_schema(kind, n, lo, hi, doc, log_format)
        properties[name] = schema if required else _maybe(schema)
    return {
        "type": "object",
        "title": "radhar.Tick",
        "description": "One control tick of a radhar episode (SI units, robot frame x forward, y left)",
        "properties": properties,
        "required": [f[0] for f in _core.TICK_FIELDS if f[4]],
    }


TICK: Schema = _tick_schema()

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

#: Every schema the episode log writes, by MCAP schema name (format :data:`LOG_FORMAT`).
SCHEMAS: dict[str, Schema] = {
    "foxglove.PoseInFrame": POSE_IN_FRAME,
    "foxglove.PosesInFrame": POSES_IN_FRAME,
    "foxglove.FrameTransform": FRAME_TRANSFORM,
    "foxglove.LaserScan": LASER_SCAN,
    "radhar.EpisodeMeta": EPISODE_META,
    "radhar.Tick": TICK,
    "radhar.Event": EVENT,
}

#: The schemas of each log format the writer can write (1: ``plans`` and ``posterior``
#: as JSON arrays, which Foxglove can plot; 2: packed).
SCHEMAS_BY_FORMAT: dict[int, dict[str, Schema]] = {
    1: {
        **SCHEMAS,
        "radhar.EpisodeMeta": {
            **EPISODE_META,
            "properties": {k: v for k, v in EPISODE_META["properties"].items() if k != "radhar_log"},
        },
        "radhar.Tick": _tick_schema(1),
    },
    LOG_FORMAT: SCHEMAS,
}
