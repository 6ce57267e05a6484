"""Episode logs as MCAP: write the simulator's records, read them back, replay them.

An episode log is an `MCAP <https://mcap.dev>`_ file whose messages are JSON
(``message_encoding`` ``"json"``) with JSON schemas (schema encoding ``"jsonschema"``, see
:mod:`radhar.io.episode_schemas`), so Foxglove opens it as it is. Every message's log
time (and publish time) is the simulation time ``t`` of its record in nanoseconds; the
meta message is at time 0. The writer closes a zstd-compressed MCAP chunk about every
megabyte of messages.

Topics
------
==================  ============================  ============================================
topic               schema                        content
==================  ============================  ============================================
``/episode/meta``   ``radhar.EpisodeMeta``        the meta dict, once, first
``/radhar/tick``    ``radhar.Tick``               every tick dict, losslessly (see below)
``/radhar/event``   ``radhar.Event``              every event dict
``/chair/pose``     ``foxglove.PoseInFrame``      true pose, frame ``world``
``/chair/odom``     ``foxglove.PoseInFrame``      odometry estimate, frame ``world``
``/tf``             ``foxglove.FrameTransform``   ``world`` → ``base_link`` (the true pose)
``/people``         ``foxglove.PosesInFrame``     people in ``world``, heading along velocity
``/scan/<name>``    ``foxglove.LaserScan``        each scan of the tick, frame ``base_link``,
                                                  ``pose`` = the scanner mount
==================  ============================  ============================================

Poses are planar: z = 0 and the orientation is the quaternion of the yaw theta,
(0, 0, sin(theta/2), cos(theta/2)). Foxglove timestamps are ``{"sec", "nsec"}``; a scan's
timestamp is its own ``t``, its log time the tick's. Laser scans have no intensities.

Records
-------
``meta`` is a free-form dict of JSON values (numpy scalars and arrays are converted);
when it has ``paths`` (rows ``[v, omega, dt]``), every tick's ``plans`` and ``posterior``
must have one entry per path and ``intended_plan`` must index one. A ``tick`` is the
core's tick record: its fields, their kinds, units, frames and bounds, and which are
required (the others may be absent or None) are the one list
``radhar::sim::TICK_FIELDS`` (``radhar._core.TICK_FIELDS``), from which both the schema
``radhar.Tick`` and this module's checks are built; a scan in ``scans`` is a dict with
``name``, ``t`` [s], ``mount`` ``[x, y, theta]`` in the robot frame, ``angle_min`` and
``angle_increment`` [rad], ``range_max`` [m] and ``ranges`` [m]. An ``event`` has ``t`` [s], ``kind`` (``"contact"``, ``"goal"``, ...), ``x``, ``y`` [m],
``speed`` [m/s] and ``detail`` (str). Arrays may be lists or numpy arrays.

Every number must be finite, except in ``plans`` and scan ``ranges``, where NaN and ±inf
mean "no contact within the horizon" / "no return". Ticks must come in time order (``t``
never decreases) and every ``t`` (tick, scan, event) must be ≥ 0. A bad record raises
:class:`EpisodeRecordError` (a ``ValueError``) naming the field, and nothing of it is
written.

Formats
-------
The meta message's ``radhar_log`` says the log's format (:data:`LOG_FORMAT`, set by the
writer and taken out of :attr:`EpisodeLog.meta` again by the reader, which gives it as
:attr:`EpisodeLog.log_format`); a log without it is format 1, as every log before it.
They differ only in how a tick's ``plans`` and ``posterior`` are written:

* format 2 (the default): packed, ``{"dtype": "<f4", "base64": "..."}``: the array's
  little-endian IEEE 754 bytes in base64 (RFC 4648, padded), so they read back bit for
  bit, NaN payloads and -0.0 included. ``plans`` are ``"<f4"`` (float32, what the core
  computes; ``"<f8"`` for a tick whose plans float32 does not hold bit for bit),
  ``posterior`` always ``"<f8"``. For 1000 paths that is about a third of the JSON's
  bytes, and the reader decodes them without parsing a number. Foxglove shows the
  field as a string;
* format 1 (``EpisodeLogWriter(..., log_format=1)``): JSON arrays of numbers, which
  Foxglove can plot, and older radhar reads.

The reader reads both, in any mix, and refuses a newer format.

Non-finite numbers
------------------
JSON has no NaN or infinity. On ``/radhar/tick`` a non-finite number in a JSON array
is written as the string ``"NaN"``, ``"Infinity"`` or ``"-Infinity"`` (the only places
it may appear are scan ``ranges`` and format 1's ``plans``, where every other entry is
a number, so the strings are unambiguous); the reader turns them back into floats.
That is lossless except for the payload bits of a NaN. Finite floats are written with
Python's shortest round-trip representation, so they read back bit for bit (float32
inputs read back as the float64 of the same value). On ``/scan/<name>`` (for Foxglove
only) a non-finite range is ``null``, "no return".

Reading back
------------
:meth:`EpisodeLog.open` gives back exactly what was written, in normalised form: lists
instead of numpy arrays or tuples, floats in float fields (an int ``0`` becomes
``0.0``), a missing optional field missing and a None one None (a NaN in a list is
``math.nan``; its payload bits are in :meth:`EpisodeLog.arrays`). Errors in a file
raise :class:`EpisodeLogError` (an ``OSError``) naming the file, and for a bad message
its topic, its 0-based index on that topic and the field.

The log keeps the big arrays (``plans``, ``posterior``, scan ``ranges``) as numpy, once:
:attr:`EpisodeLog.ticks` is a read-only list whose tick dicts are made when taken, a
fresh dict each time, with those arrays as lists of floats (some tens of µs for
1000 plans). Code that reads many ticks' plans should take :meth:`EpisodeLog.arrays`
instead: ``plans`` (M, N) float32 of the M ticks that have plans and ``plans_tick``,
their indices into ``ticks`` (and ``posterior``, ``posterior_tick``), the log's own
read-only arrays, at no cost; and :meth:`EpisodeLog.values` for a small field of
every tick.

Example::

    from radhar.io.episode_log import EpisodeLog, EpisodeLogWriter, replay

    with EpisodeLogWriter("run.mcap", {"scenario": "corridor", "seed": 7, "tick_hz": 20.0}) as log:
        log.write_tick({"t": 0.0, "pose": [0.0, 0.0, 0.0], "odom": [0.0, 0.0, 0.0],
                        "velocity": [0.0, 0.0], "joystick": [0.5, 0.0],
                        "user_command": [0.4, 0.0], "command": [0.4, 0.0],
                        "intended_plan": -1, "status": "ok", "posture": "upright",
                        "people": []})
        log.write_event({"t": 0.0, "kind": "goal", "x": 0.0, "y": 0.0, "speed": 0.0, "detail": ""})

    episode = EpisodeLog.open("run.mcap")
    arrays = episode.arrays()
    poses = arrays["pose"]                      # (n, 3) [m, m, rad]
    free = arrays["plans"]                      # (M, N) float32 [s], of ticks arrays["plans_tick"]
    for tick in replay(episode, speed=1.0):     # in real time
        ...

The file needs the ``mcap`` package (``pip install 'mcap>=1.1,<2'``).
"""

from __future__ import annotations

import base64
import binascii
import io
import json
import math
import numbers
import os
import re
import struct
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import IO, TYPE_CHECKING, Any, NoReturn, SupportsIndex, Union, overload

import numpy as np

try:
    from mcap.exceptions import McapError
    from mcap.records import Channel, Footer, Message, Schema
    from mcap.stream_reader import StreamReader
    from mcap.writer import CompressionType, Writer
except ImportError as _e:  # pragma: no cover - depends on the environment
    raise ImportError("radhar.io.episode_log needs the 'mcap' package: pip install 'mcap>=1.1,<2'") from _e

from radhar import _core

from .episode_schemas import EVENT, LOG_FORMAT, NONFINITE_TOKENS, PACKED_DTYPES, SCAN, SCHEMAS_BY_FORMAT
from .limits import loads_json

if TYPE_CHECKING:
    from typing_extensions import Self

__all__ = [
    "FRAME_CHAIR",
    "FRAME_WORLD",
    "LOG_FORMAT",
    "TOPIC_EVENT",
    "TOPIC_META",
    "TOPIC_ODOM",
    "TOPIC_PEOPLE",
    "TOPIC_POSE",
    "TOPIC_SCAN_PREFIX",
    "TOPIC_TF",
    "TOPIC_TICK",
    "EpisodeLog",
    "EpisodeLogError",
    "EpisodeLogWriter",
    "EpisodeRecordError",
    "replay",
    "summary",
]

#: What the functions accept as a file name.
PathLike = Union[str, "os.PathLike[str]"]

TOPIC_META = "/episode/meta"
TOPIC_TICK = "/radhar/tick"
TOPIC_EVENT = "/radhar/event"
TOPIC_POSE = "/chair/pose"
TOPIC_ODOM = "/chair/odom"
TOPIC_TF = "/tf"
TOPIC_PEOPLE = "/people"
#: Scan ``name`` goes to topic ``/scan/<name>``.
TOPIC_SCAN_PREFIX = "/scan/"

#: The world frame of poses, people and the transform's parent.
FRAME_WORLD = "world"
#: The robot frame (x forward, y left), the transform's child and the scans' frame.
FRAME_CHAIR = "base_link"

_MAGIC = b"\x89MCAP0\r\n"
#: The meta key of the log format (:data:`LOG_FORMAT`), written by the writer, taken
#: out of :attr:`EpisodeLog.meta` by the reader.
_FORMAT_KEY = "radhar_log"
_TOKEN_VALUE = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}
_SCAN_NAME = re.compile(r"^[A-Za-z0-9_-]+$")

# The record keys: the tick's from the core's one list of its fields (from which
# the schema is built too), the others from their schemas.
_TICK_REQUIRED = tuple(f[0] for f in _core.TICK_FIELDS if f[4])
_TICK_OPTIONAL = tuple(f[0] for f in _core.TICK_FIELDS if not f[4])
_SCAN_KEYS = tuple(SCAN["required"])
_EVENT_KEYS = tuple(EVENT["required"])

#: Which topic carries which schema (scan topics: ``foxglove.LaserScan``).
_TOPIC_SCHEMA = {
    TOPIC_META: "radhar.EpisodeMeta",
    TOPIC_TICK: "radhar.Tick",
    TOPIC_EVENT: "radhar.Event",
    TOPIC_POSE: "foxglove.PoseInFrame",
    TOPIC_ODOM: "foxglove.PoseInFrame",
    TOPIC_TF: "foxglove.FrameTransform",
    TOPIC_PEOPLE: "foxglove.PosesInFrame",
}


# --------------------------------------------------------------------------------------
# Errors


def _rebuild(cls: type[Exception], kwargs: dict[str, Any]) -> Exception:
    return cls(**kwargs)


class EpisodeRecordError(ValueError):
    """A record that does not fit its format: the message names the record and the field.

    ``record`` is ``"meta"``, ``"tick"`` or ``"event"``; ``field`` is the path of the bad
    value (``"pose[2]"``, ``"scans[0].ranges[5]"``; indices 0-based), empty when the
    record as a whole is wrong; ``reason`` says what is wrong.
    """

    def __init__(self, record: str, field: str, reason: str) -> None:
        self.record = record
        self.field = field
        self.reason = reason
        super().__init__(self.message)

    @property
    def message(self) -> str:
        """The whole message."""
        where = f" field {self.field!r}" if self.field else ""
        return f"{self.record}{where}: {self.reason}"

    def __str__(self) -> str:
        return self.message

    def __reduce__(self) -> tuple[Any, ...]:
        kwargs = {"record": self.record, "field": self.field, "reason": self.reason}
        return (_rebuild, (type(self), kwargs))


class EpisodeLogError(OSError):
    """An episode log that cannot be written or read: the message names the file and the fault.

    The message reads ``FILE: REASON`` or, for one bad message, ``FILE: TOPIC message
    INDEX: REASON`` (``INDEX`` 0-based, in file order on that topic; for ticks it is the
    index into :attr:`EpisodeLog.ticks`). The parts are attributes: ``file`` (also
    ``filename``), ``reason``, ``topic``, ``index`` and ``field`` (None when not known).
    """

    def __init__(
        self,
        file: PathLike,
        reason: str,
        *,
        topic: str | None = None,
        index: int | None = None,
        field: str | None = None,
        errno: int | None = None,
    ) -> None:
        self.file = os.fspath(file)
        self.reason = reason
        self.topic = topic
        self.index = index
        self.field = field
        super().__init__(self.message)
        self.filename = self.file
        self.errno = errno
        self.strerror = reason

    @property
    def message(self) -> str:
        """The whole message, the file first."""
        where = ""
        if self.topic is not None:
            where = f" {self.topic}" + (f" message {self.index}" if self.index is not None else "")
            where += ":"
        return f"{self.file}:{where} {self.reason}"

    def __str__(self) -> str:
        return self.message

    def __reduce__(self) -> tuple[Any, ...]:
        kwargs = {
            "file": self.file,
            "reason": self.reason,
            "topic": self.topic,
            "index": self.index,
            "field": self.field,
            "errno": self.errno,
        }
        return (_rebuild, (type(self), kwargs))


# --------------------------------------------------------------------------------------
# Checking and normalising records (shared by the writer and the reader)


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


class _Checker:
    """Checks one record and gives back its plain-JSON form (lists, floats, ints, strs).

    With ``decoded`` the record comes from a file: the non-finite tokens are accepted
    (and turned into floats) where non-finite numbers are allowed.
    """

    def __init__(self, record: str, *, decoded: bool) -> None:
        self.record = record
        self.decoded = decoded

    def fail(self, field: str, reason: str) -> EpisodeRecordError:
        return EpisodeRecordError(self.record, field, reason)

    def real(self, value: Any, field: str, *, finite: bool = True) -> float:
        if type(value) is float and (not finite or math.isfinite(value)):  # the common case, at once
            return value
        if not finite and self.decoded and isinstance(value, str) and value in _TOKEN_VALUE:
            return _TOKEN_VALUE[value]
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            return self._wrong_number(value, field, finite)
        try:
            x = float(value)
        except OverflowError:  # a JSON integer of hundreds of digits
            raise self.fail(field, f"out of the float range, got {_show(value)}") from None
        if finite and not math.isfinite(x):
            raise self.fail(field, f"must be finite, got {x}")
        return x

    def _wrong_number(self, value: Any, field: str, finite: bool) -> float:
        expected = "a number"
        if not finite and self.decoded:
            expected += " or one of " + ", ".join(repr(t) for t in NONFINITE_TOKENS)
        raise self.fail(field, f"expected {expected}, got {_show(value)}")

    def integer(self, value: Any, field: str) -> int:
        if type(value) is int:
            return value
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
            raise self.fail(field, f"expected an integer, got {_show(value)}")
        return int(value)

    def string(self, value: Any, field: str, *, nonempty: bool = False) -> str:
        if not isinstance(value, str):
            raise self.fail(field, f"expected a string, got {_show(value)}")
        if nonempty and not value:
            raise self.fail(field, "must not be empty")
        return str(value)

    def sequence(self, value: Any, field: str) -> list[Any]:
        if isinstance(value, np.ndarray):
            return list(value.tolist()) if value.ndim > 0 else [value.item()]
        if isinstance(value, (list, tuple)):
            return list(value)
        raise self.fail(field, f"expected a list or array, got {_show(value)}")

    def vector(self, value: Any, field: str, n: int, what: str) -> list[float]:
        if (
            type(value) is list
            and len(value) == n
            and all(type(v) is float and math.isfinite(v) for v in value)
        ):
            return list(value)  # the common case, at once
        items = self.sequence(value, field)
        if len(items) != n:
            raise self.fail(field, f"expected {n} numbers ({what}), got {len(items)}")
        return [self.real(v, f"{field}[{i}]") for i, v in enumerate(items)]

    def floats(self, value: Any, field: str, *, finite: bool, dtypes: tuple[str, ...]) -> np.ndarray:
        """A 1-D float array: a packed one (read from format 2), or a list or array of
        numbers checked at once. Its dtype is float32 where ``"<f4"`` is among `dtypes`
        and every value is a float32 (bit for bit), else float64; the error of a bad
        entry names it (``field[i]``)."""
        if self.decoded and isinstance(value, Mapping):
            arr = self.packed(value, field, dtypes)
        else:
            arr = self._float_array(value, field, finite)
            if "<f4" in dtypes and arr.dtype != np.float32:
                with np.errstate(over="ignore"):  # a float64 past float32's range stays float64
                    narrow = arr.astype(np.float32)
                # Bits, not values: -0.0, NaN payloads and all stay as they were.
                if np.array_equal(narrow.astype(np.float64).view(np.uint64), arr.view(np.uint64)):
                    arr = narrow
        if finite:
            bad = ~np.isfinite(arr)
            if bad.any():
                i = int(np.argmax(bad))
                raise self.fail(f"{field}[{i}]", f"must be finite, got {float(arr[i])}")
        return arr

    def _float_array(self, value: Any, field: str, finite: bool) -> np.ndarray:
        if isinstance(value, np.ndarray) and value.ndim == 1 and value.dtype.kind == "f":
            return value if value.dtype == np.float32 else value.astype(np.float64)
        if isinstance(value, list):
            kinds = set(map(type, value))  # at C speed: the types seen
            if kinds <= {float}:
                return np.array(value, dtype=np.float64)
            if kinds <= {float, str} and not finite and self.decoded:  # the tokens of non-finite numbers
                items = [_TOKEN_VALUE.get(v, v) if type(v) is str else v for v in value]
                if str not in set(map(type, items)):
                    return np.array(items, dtype=np.float64)
        # Anything else item by item, so that the error names the entry.
        items = self.sequence(value, field)
        return np.array(
            [self.real(v, f"{field}[{i}]", finite=finite) for i, v in enumerate(items)], np.float64
        )

    def packed(self, value: Mapping[str, Any], field: str, dtypes: tuple[str, ...]) -> np.ndarray:
        """The array of a packed field (format 2): ``{"dtype", "base64"}``."""
        dtype = value.get("dtype")
        if not isinstance(dtype, str) or dtype not in dtypes:
            expected = " or ".join(repr(d) for d in dtypes)
            raise self.fail(f"{field}.dtype", f"expected {expected}, got {_show(dtype)}")
        data = value.get("base64")
        if not isinstance(data, str):
            raise self.fail(f"{field}.base64", f"expected a base64 string, got {_show(data)}")
        try:
            raw = base64.b64decode(data, validate=True)
        except (binascii.Error, ValueError) as e:
            raise self.fail(f"{field}.base64", f"not base64 ({e})") from None
        size = np.dtype(dtype).itemsize
        if len(raw) % size:
            raise self.fail(
                f"{field}.base64",
                f"{len(raw)} bytes, not a whole number of {dtype} values ({size} bytes each)",
            )
        return np.frombuffer(raw, dtype=dtype)

    def mapping(self, value: Any, field: str) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(field, f"expected a dict, got {_show(value)}")
        return value

    def keys(
        self, record: Mapping[str, Any], field: str, required: Iterable[str], known: Iterable[str]
    ) -> None:
        prefix = f"{field}." if field else ""
        for key in required:
            if key not in record:
                raise self.fail(prefix + key, "missing (required)")
        if not self.decoded:
            allowed = set(known)
            for key in record:
                if key not in allowed:
                    raise self.fail(prefix + str(key), f"unknown field; known: {', '.join(known)}")

    def plain(self, value: Any, field: str) -> Any:
        """Any JSON value (numpy converted, tuples to lists, floats finite)."""
        if value is None or isinstance(value, (bool, str)):
            return value
        if isinstance(value, np.generic):
            value = value.item()
            if isinstance(value, (bool, str)):
                return value
        if isinstance(value, numbers.Integral):
            return int(value)
        if isinstance(value, numbers.Real):
            return self.real(value, field)
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if isinstance(value, (list, tuple)):
            return [self.plain(v, f"{field}[{i}]") for i, v in enumerate(value)]
        if isinstance(value, Mapping):
            out = {}
            for key, v in value.items():
                if not isinstance(key, str):
                    raise self.fail(field, f"keys must be strings, got {_show(key)}")
                out[key] = self.plain(v, f"{field}.{key}" if field else key)
            return out
        raise self.fail(field, f"not a JSON value: {type(value).__name__}")


def _check_meta(meta: Any, *, decoded: bool) -> dict[str, Any]:
    c = _Checker("meta", decoded=decoded)
    out: dict[str, Any] = c.plain(c.mapping(meta, ""), "")
    for key in ("scenario", "scenario_hash", "radhar_version", "policy"):
        if out.get(key) is not None:
            c.string(out[key], key)
    if out.get("seed") is not None:
        c.integer(out["seed"], "seed")
    if out.get("tick_hz") is not None and not c.real(out["tick_hz"], "tick_hz") > 0:
        raise c.fail("tick_hz", f"must be > 0, got {out['tick_hz']}")
    if out.get("driver") is not None:
        c.mapping(out["driver"], "driver")
    if not decoded and _FORMAT_KEY in out:
        raise c.fail(_FORMAT_KEY, "the log format, set by the writer (log_format=); leave it out of the meta")
    if out.get(_FORMAT_KEY) is not None:
        version = c.integer(out[_FORMAT_KEY], _FORMAT_KEY)
        if not 1 <= version <= LOG_FORMAT:
            raise c.fail(
                _FORMAT_KEY,
                f"log format {version}, but this radhar reads formats 1 to {LOG_FORMAT}"
                + (" (a newer radhar wrote it: update radhar)" if version > LOG_FORMAT else ""),
            )
    if out.get("paths") is not None:
        out["paths"] = [
            c.vector(row, f"paths[{i}]", 3, "v, omega, dt")
            for i, row in enumerate(c.sequence(out["paths"], "paths"))
        ]
    return out


def _n_paths(meta: Mapping[str, Any]) -> int | None:
    paths = meta.get("paths")
    return len(paths) if isinstance(paths, list) else None


def _check_scan(c: _Checker, value: Any, field: str) -> dict[str, Any]:
    scan = c.mapping(value, field)
    c.keys(scan, field, _SCAN_KEYS, _SCAN_KEYS)
    name = c.string(scan["name"], f"{field}.name", nonempty=True)
    if not _SCAN_NAME.match(name):
        raise c.fail(f"{field}.name", f"must be letters, digits, '_' or '-' (it names a topic), got {name!r}")
    out: dict[str, Any] = {
        "name": name,
        "t": c.real(scan["t"], f"{field}.t"),
        "mount": c.vector(scan["mount"], f"{field}.mount", 3, "x, y, theta in the robot frame"),
        "angle_min": c.real(scan["angle_min"], f"{field}.angle_min"),
        "angle_increment": c.real(scan["angle_increment"], f"{field}.angle_increment"),
        "range_max": c.real(scan["range_max"], f"{field}.range_max"),
        "ranges": c.floats(scan["ranges"], f"{field}.ranges", finite=False, dtypes=("<f4", "<f8")),
    }
    if out["t"] < 0:
        raise c.fail(f"{field}.t", f"must be >= 0, got {out['t']}")
    if not out["range_max"] > 0:
        raise c.fail(f"{field}.range_max", f"must be > 0, got {out['range_max']}")
    for key in scan:
        if key not in out:  # only when decoded: keep what a newer writer added
            out[key] = scan[key]
    return out


def _check_tick_field(c: _Checker, key: str, value: Any, field: tuple[Any, ...], n_paths: int | None) -> Any:
    """One tick field checked by its kind and bounds in the core's list of the tick
    record's fields (``radhar::sim::TICK_FIELDS``)."""
    _, kind, n, entries, _, lo, hi, _ = field
    if kind == "number":
        x = c.real(value, key)
        if lo is not None and x < lo:
            raise c.fail(key, f"must be >= {lo:g}, got {x}")
        if hi is not None and x > hi:
            raise c.fail(key, f"must be <= {hi:g}, got {x}")
        return x
    if kind == "vector":
        v = c.vector(value, key, n, entries)
        if lo is not None or hi is not None:
            low, high = -math.inf if lo is None else lo, math.inf if hi is None else hi
            for i, x in enumerate(v):
                if not low <= x <= high:
                    raise c.fail(f"{key}[{i}]", f"must be in [{low:g}, {high:g}], got {x}")
        return v
    if kind == "integer":
        i = c.integer(value, key)
        if lo is not None and i < lo:
            raise c.fail(key, f"must be >= {lo:g}, got {i}")
        return i
    if kind == "plan_index":
        plan = c.integer(value, key)
        if plan < -1 or (n_paths is not None and plan >= n_paths):
            limit = f"{n_paths - 1}" if n_paths is not None else "the last path"
            raise c.fail(key, f"must be -1 (none) or a path index 0..{limit}, got {plan}")
        return plan
    if kind == "text":
        return c.string(value, key)
    if kind == "flag":
        if not isinstance(value, bool):
            raise c.fail(key, f"must be true or false, got {_show(value)}")
        return value
    if kind == "people":
        return [c.vector(p, f"{key}[{i}]", 4, "x, y, vx, vy") for i, p in enumerate(c.sequence(value, key))]
    if kind == "plans":
        return c.floats(value, key, finite=False, dtypes=PACKED_DTYPES["plans"])
    if kind == "posterior":
        ps = c.floats(value, key, finite=True, dtypes=PACKED_DTYPES["posterior"]).astype(
            np.float64, copy=False
        )
        bad = ~((ps >= 0.0) & (ps <= 1.0))
        if bad.any():
            i = int(np.argmax(bad))
            raise c.fail(f"{key}[{i}]", f"must be a probability in [0, 1], got {float(ps[i])}")
        return ps
    if kind == "scans":
        scans = [_check_scan(c, s, f"{key}[{i}]") for i, s in enumerate(c.sequence(value, key))]
        names = [s["name"] for s in scans]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise c.fail(f"{key}[{i}].name", f"{name!r} appears twice in the tick")
        return scans
    raise AssertionError(f"tick field kind {kind!r} unknown to this module")  # pragma: no cover


def _check_tick(tick: Any, n_paths: int | None, *, decoded: bool) -> dict[str, Any]:
    c = _Checker("tick", decoded=decoded)
    tick = c.mapping(tick, "")
    c.keys(tick, "", _TICK_REQUIRED, _TICK_REQUIRED + _TICK_OPTIONAL)
    out: dict[str, Any] = {}
    # Required fields first, then the optional ones present, in the core's order.
    for field in _core.TICK_FIELDS:
        key, required = field[0], field[4]
        if not required and key not in tick:
            continue
        value = tick[key]
        if not required and value is None:
            out[key] = None
            continue
        out[key] = _check_tick_field(c, key, value, field, n_paths)
        counted = key in ("plans", "posterior") and n_paths is not None
        if counted and len(out[key]) != n_paths:
            raise c.fail(key, f"expected one entry per path of meta.paths ({n_paths}), got {len(out[key])}")
    for key in tick:
        if key not in out:  # only when decoded: keep what a newer writer added
            out[key] = tick[key]
    return out


def _check_event(event: Any, *, decoded: bool) -> dict[str, Any]:
    c = _Checker("event", decoded=decoded)
    event = c.mapping(event, "")
    c.keys(event, "", _EVENT_KEYS, _EVENT_KEYS)
    out: dict[str, Any] = {
        "t": c.real(event["t"], "t"),
        "kind": c.string(event["kind"], "kind", nonempty=True),
        "x": c.real(event["x"], "x"),
        "y": c.real(event["y"], "y"),
        "speed": c.real(event["speed"], "speed"),
        "detail": c.string(event["detail"], "detail"),
    }
    if out["t"] < 0:
        raise c.fail("t", f"must be >= 0, got {out['t']}")
    for key in event:
        if key not in out:
            out[key] = event[key]
    return out


# --------------------------------------------------------------------------------------
# Encoding


def _token(x: float) -> float | str:
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "Infinity" if x > 0 else "-Infinity"
    return x


def _tokens(values: np.ndarray) -> list[float | str]:
    """The array as a JSON list, its non-finite numbers as tokens."""
    out: list[Any] = values.tolist()
    return out if np.isfinite(values).all() else [_token(x) for x in out]


def _pack(values: np.ndarray, dtype: str) -> dict[str, str]:
    """Format 2's packed array: base64 of the little-endian bytes, the dtype named."""
    return {
        "dtype": dtype,
        "base64": base64.b64encode(values.astype(dtype, copy=False).tobytes()).decode("ascii"),
    }


def _tick_json(tick: Mapping[str, Any], log_format: int = LOG_FORMAT) -> dict[str, Any]:
    """The (checked) tick as its JSON message: plans and posterior packed (format 2) or
    lists (format 1), non-finite numbers of lists as tokens."""
    out = dict(tick)
    for key in ("plans", "posterior"):
        values = out.get(key)
        if values is None:
            continue
        if log_format >= 2:
            out[key] = _pack(values, "<f4" if values.dtype == np.float32 else "<f8")
        else:
            out[key] = _tokens(values)
    if out.get("scans") is not None:
        out["scans"] = [dict(s, ranges=_tokens(s["ranges"])) for s in out["scans"]]
    return out


def _dumps(value: Any) -> bytes:
    return json.dumps(value, allow_nan=False, separators=(",", ":")).encode("utf-8")


def _ns(t: float) -> int:
    return round(t * 1e9)


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _pose(x: float, y: float, theta: float) -> dict[str, Any]:
    return {
        "position": {"x": x, "y": y, "z": 0.0},
        "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(theta / 2), "w": math.cos(theta / 2)},
    }


def _foxglove_messages(tick: Mapping[str, Any], ns: int) -> list[tuple[str, str, dict[str, Any]]]:
    """(topic, schema, message) of the Foxglove views of one (checked) tick."""
    stamp = _stamp(ns)
    x, y, theta = tick["pose"]
    out: list[tuple[str, str, dict[str, Any]]] = [
        (
            TOPIC_POSE,
            "foxglove.PoseInFrame",
            {"timestamp": stamp, "frame_id": FRAME_WORLD, "pose": _pose(x, y, theta)},
        ),
        (
            TOPIC_ODOM,
            "foxglove.PoseInFrame",
            {"timestamp": stamp, "frame_id": FRAME_WORLD, "pose": _pose(*tick["odom"])},
        ),
        (
            TOPIC_TF,
            "foxglove.FrameTransform",
            {
                "timestamp": stamp,
                "parent_frame_id": FRAME_WORLD,
                "child_frame_id": FRAME_CHAIR,
                "translation": {"x": x, "y": y, "z": 0.0},
                "rotation": _pose(x, y, theta)["orientation"],
            },
        ),
        (
            TOPIC_PEOPLE,
            "foxglove.PosesInFrame",
            {
                "timestamp": stamp,
                "frame_id": FRAME_WORLD,
                "poses": [_pose(px, py, math.atan2(vy, vx)) for px, py, vx, vy in tick["people"]],
            },
        ),
    ]
    for scan in tick.get("scans") or []:
        ranges = scan["ranges"]
        out.append(
            (
                TOPIC_SCAN_PREFIX + scan["name"],
                "foxglove.LaserScan",
                {
                    "timestamp": _stamp(_ns(scan["t"])),
                    "frame_id": FRAME_CHAIR,
                    "pose": _pose(*scan["mount"]),
                    "start_angle": scan["angle_min"],
                    "end_angle": scan["angle_min"] + max(len(ranges) - 1, 0) * scan["angle_increment"],
                    "ranges": [r if math.isfinite(r) else None for r in ranges.tolist()],
                    "intensities": [],
                },
            )
        )
    return out


# --------------------------------------------------------------------------------------
# Writer


class EpisodeLogWriter:
    """Writes one episode as MCAP: the meta at once, then ticks and events as they come.

    Use it as a context manager: leaving the ``with`` block closes the file, also when an
    exception leaves it, so a log cut short by an error still holds every record written
    before. A file that was never closed (a killed process) has no MCAP footer and does
    not open.

    :param path: the file to create (overwritten if it exists).
    :param meta: the episode's meta dict (JSON values; see the module doc).
    :param log_format: the format to write (see the module doc): :data:`LOG_FORMAT`, or
        1 for ``plans`` and ``posterior`` as JSON arrays (for a calibration drive, a
        fifth more bytes and two to three times slower to open, but Foxglove can plot
        them, and older radhar reads only 1).
    :raises EpisodeRecordError: bad meta (nothing is created).
    :raises EpisodeLogError: the file cannot be created.
    :raises ValueError: a format this version does not write.
    """

    def __init__(self, path: PathLike, meta: Mapping[str, Any], *, log_format: int = LOG_FORMAT) -> None:
        self.path = os.fspath(path)
        if isinstance(log_format, bool) or log_format not in SCHEMAS_BY_FORMAT:
            known = ", ".join(str(f) for f in SCHEMAS_BY_FORMAT)
            raise ValueError(f"{self.path}: log_format must be one of {known}, got {log_format!r}")
        self.log_format = int(log_format)
        self._schemas = SCHEMAS_BY_FORMAT[self.log_format]
        self._meta = _check_meta(meta, decoded=False)
        self._n_paths = _n_paths(self._meta)
        self._last_t: float | None = None
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}
        self._sequence: Counter[str] = Counter()
        self._closed = False
        try:
            self._file: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed by close()
        except OSError as e:
            raise EpisodeLogError(self.path, f"cannot create: {e.strerror}", errno=e.errno) from e
        try:
            self._mcap = Writer(self._file, compression=CompressionType.ZSTD)
            version = self._meta.get("radhar_version")
            self._mcap.start(
                profile="", library=f"radhar {version}" if isinstance(version, str) else "radhar"
            )
            # Format 1 has no key: its files are byte for byte those of the versions before 2.
            written = self._meta if self.log_format == 1 else {_FORMAT_KEY: self.log_format, **self._meta}
            self._add([(TOPIC_META, "radhar.EpisodeMeta", written)], 0)
        except BaseException:
            self._closed = True
            self._file.close()
            raise

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._closed

    def write_tick(self, tick: Mapping[str, Any]) -> None:
        """Checks one tick and writes it (``/radhar/tick`` and its Foxglove views).

        :raises EpisodeRecordError: a missing or bad field, or ``t`` before the previous
            tick's; nothing of the tick is written.
        :raises ValueError: the writer is closed.
        """
        self._check_open()
        checked = _check_tick(tick, self._n_paths, decoded=False)
        if self._last_t is not None and checked["t"] < self._last_t:
            raise EpisodeRecordError(
                "tick", "t", f"{checked['t']} s is before the previous tick's {self._last_t} s (time order)"
            )
        ns = _ns(checked["t"])
        messages = [
            (TOPIC_TICK, "radhar.Tick", _tick_json(checked, self.log_format)),
            *_foxglove_messages(checked, ns),
        ]
        self._add(messages, ns)
        self._last_t = checked["t"]

    def write_event(self, event: Mapping[str, Any]) -> None:
        """Checks one event and writes it on ``/radhar/event``.

        :raises EpisodeRecordError: a missing or bad field; nothing is written.
        :raises ValueError: the writer is closed.
        """
        self._check_open()
        checked = _check_event(event, decoded=False)
        self._add([(TOPIC_EVENT, "radhar.Event", checked)], _ns(checked["t"]))

    def close(self) -> None:
        """Writes the MCAP summary and footer and closes the file; a second call does nothing."""
        if self._closed:
            return
        self._closed = True
        try:
            self._mcap.finish()
        finally:
            self._file.close()

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"{self.path}: the episode log writer is closed")

    def _channel(self, topic: str, schema: str) -> int:
        channel = self._channel_ids.get(topic)
        if channel is None:
            schema_id = self._schema_ids.get(schema)
            if schema_id is None:
                data = json.dumps(self._schemas[schema], separators=(",", ":")).encode("utf-8")
                schema_id = self._mcap.register_schema(name=schema, encoding="jsonschema", data=data)
                self._schema_ids[schema] = schema_id
            channel = self._mcap.register_channel(topic=topic, message_encoding="json", schema_id=schema_id)
            self._channel_ids[topic] = channel
        return channel

    def _add(self, messages: list[tuple[str, str, Any]], ns: int) -> None:
        encoded = [(topic, schema, _dumps(message)) for topic, schema, message in messages]
        for topic, schema, data in encoded:
            channel = self._channel(topic, schema)
            self._mcap.add_message(
                channel_id=channel, log_time=ns, data=data, publish_time=ns, sequence=self._sequence[topic]
            )
            self._sequence[topic] += 1


# --------------------------------------------------------------------------------------
# Reader


class _Raw:
    """One message as read: its topic, encoding, log time and bytes."""

    __slots__ = ("data", "encoding", "log_time", "topic")

    def __init__(self, topic: str, encoding: str, log_time: int, data: bytes) -> None:
        self.topic = topic
        self.encoding = encoding
        self.log_time = log_time
        self.data = data


def _read_raw(
    path: str, take: Callable[[_Raw], None], *, recover: bool = False
) -> tuple[int, dict[str, Any] | None]:
    """Hands every message of the file to `take`, in file order, as it is read (so that
    the file's messages are never all in memory); returns how many there were and
    None, or, with `recover`, for a file cut short or damaged (a writer killed, a power
    loss), those of the complete chunks before the cut and what was recovered:
    ``{"bytes": the file's size, "messages": messages kept, "reason": why the rest is
    lost}``. A chunk is checked whole (its CRC) before any of its messages is taken."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise EpisodeLogError(path, f"cannot read: {e.strerror}", errno=e.errno) from e
    if not data.startswith(_MAGIC):
        what = "empty" if not data else "no MCAP magic bytes at the start"
        raise EpisodeLogError(path, f"not an MCAP file ({what})")
    cut: str | None = None
    if len(data) < 2 * len(_MAGIC) or not data.endswith(_MAGIC):
        cut = f"truncated MCAP file ({len(data)} bytes, no footer at the end; was the writer closed?)"
        if not recover:
            raise EpisodeLogError(path, cut)
    channels: dict[int, Channel] = {}
    count = 0
    footer = False
    try:
        for record in StreamReader(io.BytesIO(data), validate_crcs=True).records:
            if isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is None:
                    raise EpisodeLogError(
                        path, f"corrupt MCAP file: message on unknown channel {record.channel_id}"
                    )
                count += 1
                take(_Raw(channel.topic, channel.message_encoding, record.log_time, record.data))
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Footer):
                footer = True
            elif isinstance(record, Schema):
                pass
    except (McapError, ValueError, struct.error, EOFError, MemoryError) as e:
        detail = str(e) or type(e).__name__
        if not recover:
            raise EpisodeLogError(path, f"corrupt or truncated MCAP file: {detail}") from e
        cut = cut or f"corrupt or truncated MCAP file: {detail}"
    except EpisodeLogError:
        raise
    except Exception as e:  # e.g. a zstd error in a damaged chunk
        if not recover:
            raise EpisodeLogError(path, f"corrupt MCAP file: {type(e).__name__}: {e}") from e
        cut = cut or f"corrupt MCAP file: {type(e).__name__}: {e}"
    if not footer and cut is None:
        cut = "truncated MCAP file: no footer record"
        if not recover:
            raise EpisodeLogError(path, cut)
    if cut is None:
        return count, None
    return count, {"bytes": len(data), "messages": count, "reason": cut}


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


class _Reading:
    """The records of a file as its messages come: the meta, the ticks and events
    checked one by one (a tick before the meta waits for it), the first error of each
    kind kept to be raised, in the order of the checks, once the file is read."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.topics: Counter[str] = Counter()
        self.meta: dict[str, Any] | None = None
        self.n_paths: int | None = None
        self.waiting: list[tuple[int, _Raw]] = []
        self.ticks: list[tuple[int, dict[str, Any]]] = []
        self.events: list[tuple[int, dict[str, Any]]] = []
        self.errors: dict[str, EpisodeLogError] = {}

    def take(self, message: _Raw) -> None:
        topic = message.topic
        index = self.topics[topic]
        self.topics[topic] += 1
        if topic == TOPIC_META and index == 0:
            self._guard(TOPIC_META, lambda: self._meta(message))
        elif topic == TOPIC_TICK:
            if self.meta is None and TOPIC_META not in self.errors:
                self.waiting.append((index, message))
            else:
                self._tick(index, message)
        elif topic == TOPIC_EVENT:
            self._guard(TOPIC_EVENT, lambda: self._event(index, message))

    def _guard(self, topic: str, step: Callable[[], None]) -> None:
        if topic not in self.errors:
            try:
                step()
            except EpisodeLogError as e:
                self.errors[topic] = e

    def _meta(self, message: _Raw) -> None:
        self.meta = _decode(self.path, TOPIC_META, 0, message, lambda v: _check_meta(v, decoded=True))
        self.n_paths = _n_paths(self.meta)
        waiting, self.waiting = self.waiting, []
        for index, tick in waiting:
            self._tick(index, tick)

    def _tick(self, index: int, message: _Raw) -> None:
        if self.meta is None:  # the meta is bad: its error is the file's
            return
        n_paths = self.n_paths

        def step() -> None:
            tick = _decode(
                self.path, TOPIC_TICK, index, message, lambda v: _check_tick(v, n_paths, decoded=True)
            )
            self.ticks.append((message.log_time, tick))

        self._guard(TOPIC_TICK, step)

    def _event(self, index: int, message: _Raw) -> None:
        event = _decode(self.path, TOPIC_EVENT, index, message, lambda v: _check_event(v, decoded=True))
        self.events.append((message.log_time, event))

    def raise_first_error(self) -> None:
        """The file's error, in the order of the checks: the meta (missing, more than
        one, bad), then the first bad tick, then the first bad event."""
        metas = self.topics[TOPIC_META]
        if not metas:
            raise EpisodeLogError(
                self.path, f"missing meta: no message on {TOPIC_META} (not a radhar episode log?)"
            )
        if metas > 1:
            raise EpisodeLogError(
                self.path, f"{metas} messages on {TOPIC_META}, expected one", topic=TOPIC_META
            )
        for topic in (TOPIC_META, TOPIC_TICK, TOPIC_EVENT):
            if topic in self.errors:
                raise self.errors[topic]


def _as_lists(tick: Mapping[str, Any]) -> dict[str, Any]:
    """A tick as the module doc promises it: a fresh dict, its arrays lists of floats."""
    out = dict(tick)
    for key in ("plans", "posterior"):
        values = out.get(key)
        if isinstance(values, np.ndarray):
            out[key] = _float_list(values)
    scans = out.get("scans")
    if scans:
        out["scans"] = [
            dict(s, ranges=_float_list(s["ranges"])) if isinstance(s.get("ranges"), np.ndarray) else s
            for s in scans
        ]
    return out


def _float_list(values: np.ndarray) -> list[float]:
    out: list[float] = values.tolist()
    # Every NaN the one math.nan, as format 1's reader gave: lists of them compare
    # equal (by identity) and NaN's payload bits are the arrays' business.
    return [math.nan if math.isnan(x) else x for x in out] if np.isnan(values).any() else out


def _read_only(*_: Any, **__: Any) -> NoReturn:
    raise TypeError(
        "EpisodeLog.ticks is read-only (the log keeps its arrays); take list(log.ticks) to change it"
    )


class _Ticks(list):  # type: ignore[type-arg]
    """:attr:`EpisodeLog.ticks`: a read-only list of tick dicts that keeps the big
    arrays (``plans``, ``posterior``, scan ``ranges``) as numpy and gives each tick out
    as :func:`_as_lists` makes it, when it is taken. The list's own items (what
    ``list.__iter__`` sees) are the stored ticks, arrays and all."""

    __slots__ = ("_stacks",)

    def __init__(self, ticks: Iterable[dict[str, Any]] = ()) -> None:
        super().__init__(ticks)
        self._stacks: dict[str, tuple[np.ndarray, np.ndarray] | None] = {}

    def stored(self) -> Iterator[dict[str, Any]]:
        """The stored ticks (arrays as numpy), without building their lists."""
        return super().__iter__()

    @overload
    def __getitem__(self, k: SupportsIndex) -> dict[str, Any]: ...
    @overload
    def __getitem__(self, k: slice) -> list[dict[str, Any]]: ...
    def __getitem__(self, k: SupportsIndex | slice) -> dict[str, Any] | list[dict[str, Any]]:
        if isinstance(k, slice):
            return [_as_lists(t) for t in super().__getitem__(k)]
        return _as_lists(super().__getitem__(k))

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return map(_as_lists, super().__iter__())

    def __reversed__(self) -> Iterator[dict[str, Any]]:
        return map(_as_lists, super().__reversed__())

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, list):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other))

    def __ne__(self, other: object) -> bool:
        equal = self.__eq__(other)
        return equal if equal is NotImplemented else not equal

    def __contains__(self, item: object) -> bool:
        return any(t == item for t in self)

    def __add__(self, other: list[dict[str, Any]]) -> list[dict[str, Any]]:  # type: ignore[override]
        return [*self, *other]

    def __repr__(self) -> str:
        return repr(list(self))

    def __reduce__(self) -> tuple[Any, ...]:
        return (_Ticks, (list(self.stored()),))

    def copy(self) -> list[dict[str, Any]]:
        """A plain list of the ticks."""
        return list(self)

    def index(self, *args: Any, **kwargs: Any) -> int:
        return list(self).index(*args, **kwargs)

    def count(self, item: Any) -> int:
        return sum(t == item for t in self)

    def __mul__(self, n: SupportsIndex) -> list[dict[str, Any]]:
        return list(self) * n

    __rmul__ = __mul__  # type: ignore[assignment]
    __setitem__ = __delitem__ = __iadd__ = __imul__ = _read_only  # type: ignore[assignment]
    append = extend = insert = pop = remove = clear = sort = reverse = _read_only  # type: ignore[assignment]

    def stack(self, key: str) -> tuple[np.ndarray, np.ndarray] | None:
        """``(values, ticks)``: the rows of `key` (``"plans"`` or ``"posterior"``) of every
        tick that has them, as one read-only (M, N) array, float64 for the posterior and
        float32 for plans unless some tick's need float64; and the (M,) int64 index of
        those ticks. None where no tick has `key`. Made once, then kept; each stored
        tick's row becomes a view of it, so that the values are held once.

        :raises ValueError: the ticks' rows differ in length (a log without meta.paths).
        """
        if key in self._stacks:
            return self._stacks[key]
        stored = list(self.stored())
        where = [k for k, t in enumerate(stored) if t.get(key) is not None]
        if not where:
            self._stacks[key] = None
            return None
        rows = [np.asarray(stored[k][key]) for k in where]
        lengths = {len(r) for r in rows}
        if len(lengths) > 1:
            first = next(k for k, r in zip(where, rows) if len(r) != len(rows[0]))
            raise ValueError(
                f"the {key} of ticks {where[0]} and {first} differ in length ({len(rows[0])}, "
                f"{len(stored[first][key])}): no (M, N) array (a log with meta.paths has one length)"
            )
        dtype = np.float64 if key == "posterior" or any(r.dtype != np.float32 for r in rows) else np.float32
        n = lengths.pop()
        values = np.empty((len(rows), n), dtype=dtype)
        for i, r in enumerate(rows):
            values[i] = r
        values.flags.writeable = False
        for i, k in enumerate(where):
            if isinstance(stored[k][key], np.ndarray):  # our own tick: hold the row once
                stored[k][key] = values[i]
        self._stacks[key] = (values, np.asarray(where, dtype=np.int64))
        return self._stacks[key]


class EpisodeLog:
    """A whole episode read back from its MCAP file.

    Attributes: ``path`` (str), ``meta`` (dict), ``ticks`` (list of tick dicts in time
    order), ``events`` (list of event dicts in time order), ``topics`` (message count
    of every topic in the file, Foxglove views included) and ``log_format`` (the
    file's format, see the module doc). The dicts are the normalised records that were
    written (see the module doc). ``ticks`` is read-only and keeps the big arrays as
    numpy (see :meth:`arrays`): each tick dict is made when it is taken, a fresh one
    each time, its ``plans``, ``posterior`` and scan ``ranges`` lists of floats.
    ``recovered`` is None for a whole file; for a cut one opened with
    ``recover=True``, what was kept and why the rest was lost (see :meth:`open`).
    """

    def __init__(
        self,
        path: PathLike,
        meta: dict[str, Any],
        ticks: list[dict[str, Any]],
        events: list[dict[str, Any]],
        topics: dict[str, int] | None = None,
        recovered: dict[str, Any] | None = None,
        *,
        log_format: int = LOG_FORMAT,
    ) -> None:
        self.path = os.fspath(path)
        self.meta = meta
        self.ticks: list[dict[str, Any]] = ticks if isinstance(ticks, _Ticks) else _Ticks(ticks)
        self.events = events
        self.topics = dict(topics) if topics is not None else {}
        self.recovered = recovered
        self.log_format = log_format

    @staticmethod
    def open(path: PathLike, *, recover: bool = False) -> EpisodeLog:
        """Reads and checks the whole file.

        With `recover`, a file cut short or damaged (its writer killed, a power loss)
        gives the ticks and events of its complete chunks before the cut (the writer
        closes a chunk about every megabyte, a few seconds of driving), and
        ``recovered`` says how many messages were kept, of a file of how many bytes,
        and why the rest was lost (``{"bytes", "messages", "reason"}``).

        :raises EpisodeLogError: the file cannot be read, is not MCAP, is truncated (or,
            with `recover`, cut before its first complete chunk), has no (or more than
            one) meta message, or holds a message that is not JSON or not a valid
            record (the message names topic, index and field).
        """
        name = os.fspath(path)
        reading = _Reading(name)
        count, recovered = _read_raw(name, reading.take, recover=recover)
        if recovered is not None and not count:
            raise EpisodeLogError(
                name, f"nothing to recover: cut before its first complete chunk ({recovered['reason']})"
            )
        reading.raise_first_error()
        assert reading.meta is not None  # else raise_first_error raised
        meta = reading.meta
        log_format = meta.pop(_FORMAT_KEY, None) or 1
        reading.ticks.sort(key=lambda pair: pair[0])
        reading.events.sort(key=lambda pair: pair[0])
        ticks = _Ticks(t for _, t in reading.ticks)
        for key in ("plans", "posterior"):
            try:
                ticks.stack(key)  # now, not in arrays(): the rows are then held once
            except ValueError:
                pass  # rows of different lengths: arrays() says so, the ticks are fine
        return EpisodeLog(
            name,
            meta,
            ticks,
            [e for _, e in reading.events],
            dict(reading.topics),
            recovered=recovered,
            log_format=log_format,
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """The ticks' fixed-size fields as numpy arrays, one row per tick, and the
        plans (and posteriors) of the ticks that have them.

        ``t`` (n,) [s]; ``pose`` and ``odom`` (n, 3) [m, m, rad]; ``velocity``,
        ``user_command`` and ``command`` (n, 2) [m/s, rad/s]; ``joystick`` (n, 2) in
        [-1, 1]; all float64; ``intended_plan`` (n,) int64. ``plans`` (M, N): the
        collision-free time of each of the N paths [s] (NaN or inf: no contact within
        the horizon) in the M ticks that have plans, float32 as the core computes them
        (float64 where a log holds plans that float32 does not), bit for bit as written;
        ``plans_tick`` (M,) int64: those ticks' indices into :attr:`ticks`. When some
        tick has one, ``posterior`` (M', N) float64 and ``posterior_tick`` (M',) the
        same way. ``plans`` and ``posterior`` are the log's own arrays, read-only (made
        once, at :meth:`open`; copy them to change them); N is ``len(meta["paths"])``
        where the meta has paths.

        :raises ValueError: ticks' plans (or posteriors) differ in length, which only a
            log without ``meta.paths`` can hold.
        """
        ticks = self.ticks if isinstance(self.ticks, _Ticks) else _Ticks(self.ticks)
        stored = list(ticks.stored())
        out: dict[str, np.ndarray] = {
            "t": np.array([t["t"] for t in stored], dtype=np.float64).reshape(-1),
        }
        for key, width in (
            ("pose", 3),
            ("odom", 3),
            ("velocity", 2),
            ("joystick", 2),
            ("user_command", 2),
            ("command", 2),
        ):
            out[key] = np.array([t[key] for t in stored], dtype=np.float64).reshape(-1, width)
        out["intended_plan"] = np.array([t["intended_plan"] for t in stored], dtype=np.int64).reshape(-1)
        n_paths = _n_paths(self.meta)
        plans = ticks.stack("plans")
        if plans is None:
            empty = np.empty((0, n_paths or 0), dtype=np.float32)
            empty.flags.writeable = False
            plans = (empty, np.empty(0, dtype=np.int64))
        out["plans"], out["plans_tick"] = plans
        posterior = ticks.stack("posterior")
        if posterior is not None:
            out["posterior"], out["posterior_tick"] = posterior
        return out

    def values(self, key: str) -> list[Any]:
        """Each tick's `key` (None where a tick has none), in tick order, without making
        the tick dicts: for the small fields (``goal``, ``status``, ``clearance``, ...)
        of a long log. ``plans`` and ``posterior`` are in :meth:`arrays`.

        :raises ValueError: `key` is ``plans``, ``posterior`` or ``scans``.
        """
        if key in ("plans", "posterior", "scans"):
            raise ValueError(f"values({key!r}): take arrays() for plans and posterior, ticks[k] for scans")
        ticks = self.ticks.stored() if isinstance(self.ticks, _Ticks) else iter(self.ticks)
        return [t.get(key) for t in ticks]

    def __len__(self) -> int:
        return len(self.ticks)

    def __repr__(self) -> str:
        return f"EpisodeLog({self.path!r}, ticks={len(self.ticks)}, events={len(self.events)})"


def _decode(path: str, topic: str, index: int, message: _Raw, check: Any) -> dict[str, Any]:
    if message.encoding != "json":
        raise EpisodeLogError(
            path, f"message encoding {message.encoding!r}, expected 'json'", topic=topic, index=index
        )
    try:
        value = loads_json(message.data.decode("utf-8"), parse_constant=_reject_constant)
    except UnicodeDecodeError as e:
        raise EpisodeLogError(
            path, f"malformed JSON: not UTF-8 ({e.reason})", topic=topic, index=index
        ) from e
    except json.JSONDecodeError as e:
        raise EpisodeLogError(
            path, f"malformed JSON: {e.msg} at line {e.lineno} column {e.colno}", topic=topic, index=index
        ) from e
    except ValueError as e:  # a number of too many digits; past MAX_DEPTH (LimitError)
        raise EpisodeLogError(path, f"malformed JSON: {e}", topic=topic, index=index) from e
    except RecursionError as e:  # pragma: no cover - excluded by MAX_DEPTH
        raise EpisodeLogError(path, "malformed JSON: nested too deeply", topic=topic, index=index) from e
    try:
        result: dict[str, Any] = check(value)
    except EpisodeRecordError as e:
        where = f"field {e.field!r}: " if e.field else ""
        raise EpisodeLogError(
            path,
            f"fails schema {_TOPIC_SCHEMA[topic]}: {where}{e.reason}",
            topic=topic,
            index=index,
            field=e.field,
        ) from e
    return result


# --------------------------------------------------------------------------------------
# Replay and summary


def replay(path_or_log: PathLike | EpisodeLog, *, speed: float | None = None) -> Iterator[dict[str, Any]]:
    """Yields the ticks of an episode in time order.

    :param path_or_log: an :class:`EpisodeLog` or the file to open.
    :param speed: None gives the ticks as fast as they are taken; a number > 0 paces them
        by simulation time divided by ``speed`` (1.0 = real time, 2.0 = twice as fast),
        against a clock that started at the first tick, so time spent by the consumer
        counts and the pace does not drift.
    :raises ValueError: ``speed`` is not a finite number > 0.
    :raises EpisodeLogError: the file cannot be read (raised by this call, not later).
    """
    if speed is not None and (
        isinstance(speed, bool)
        or not (isinstance(speed, numbers.Real) and math.isfinite(speed) and speed > 0)
    ):
        raise ValueError(f"speed must be None or a finite number > 0, got {speed!r}")
    log = path_or_log if isinstance(path_or_log, EpisodeLog) else EpisodeLog.open(path_or_log)
    return _paced(log.ticks, None if speed is None else float(speed))


def _paced(ticks: list[dict[str, Any]], speed: float | None) -> Iterator[dict[str, Any]]:
    start_wall = 0.0
    start_t: float | None = None
    for tick in ticks:
        if speed is not None:
            if start_t is None:
                start_t, start_wall = tick["t"], time.monotonic()
            else:
                delay = start_wall + (tick["t"] - start_t) / speed - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
        yield tick


def summary(path: PathLike, *, recover: bool = False) -> dict[str, Any]:
    """A short description of an episode log, for listings and the CLI.

    :returns: ``{"file", "ticks", "duration_s", "events": {kind: count}, "topics":
        {topic: count}, "scenario", "seed", "recovered"}``; ``duration_s`` is the last
        tick's ``t`` minus the first's (0.0 with fewer than two ticks); ``scenario`` and
        ``seed`` come from the meta, None when it has none; ``recovered`` is None for a
        whole file, else what a cut file gave with `recover` (see
        :meth:`EpisodeLog.open`).
    :raises EpisodeLogError: as :meth:`EpisodeLog.open`.
    """
    log = EpisodeLog.open(path, recover=recover)
    duration = log.ticks[-1]["t"] - log.ticks[0]["t"] if log.ticks else 0.0
    return {
        "file": log.path,
        "ticks": len(log.ticks),
        "duration_s": duration,
        "events": dict(Counter(e["kind"] for e in log.events)),
        "topics": dict(sorted(log.topics.items())),
        "scenario": log.meta.get("scenario"),
        "seed": log.meta.get("seed"),
        "recovered": log.recovered,
    }
