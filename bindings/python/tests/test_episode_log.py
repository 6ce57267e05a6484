"""Episode logs as MCAP: round trip, Foxglove shapes, replay pacing, errors."""

from __future__ import annotations

import base64
import errno
import json
import math
import pickle
import re
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

pytest.importorskip("mcap")

from mcap.reader import make_reader
from mcap.writer import Writer
from radhar.io import episode_log
from radhar.io.episode_log import (
    EpisodeLog,
    EpisodeLogError,
    EpisodeLogWriter,
    EpisodeRecordError,
    replay,
    summary,
)
from radhar.io.episode_schemas import SCHEMAS

PATHS = [[1.0, 0.0, 2.0], [1.0, 0.5, 2.0], [0.5, -0.5, 2.0]]


def make_meta() -> dict[str, Any]:
    return {
        "scenario": "corridor",
        "scenario_hash": "abc123",
        "seed": np.int64(42),
        "tick_hz": 20.0,
        "radhar_version": "0.1.0",
        "driver": {"model": "tremor", "gain": np.float32(0.5), "tags": ("a", "b")},
        "policy": "shared",
        "paths": np.array(PATHS),
    }


def make_tick(k: int, **changes: Any) -> dict[str, Any]:
    tick: dict[str, Any] = {
        "t": 0.05 * k,
        "pose": [0.1 * k, 0.02 * k, 0.01 * k],
        "odom": np.array([0.1 * k + 0.001, 0.02 * k, 0.01 * k]),
        "velocity": (0.8, 0.1),
        "joystick": [0.75, -0.25],
        "user_command": [0.9, -0.2],
        "command": [0.8, 0.1],
        "intended_plan": np.int32(k % 3),
        "status": "ok",
        "posture": "upright",
        "people": [[3.0, 1.0, -0.5, 0.0], [4.0, -1.0, 0.0, 0.3]],
    }
    tick.update(changes)
    return tick


def full_tick(k: int) -> dict[str, Any]:
    return make_tick(
        k,
        plans=[1.5, math.inf, 0.25],
        posterior=np.array([0.2, 0.7, 0.1]),
        force=[0.5, -1.25],
        scans=[
            {
                "name": "front",
                "t": 0.05 * k - 0.01 if k else 0.0,
                "mount": [0.6, 0.0, 0.0],
                "angle_min": -1.5,
                "angle_increment": 0.5,
                "range_max": 8.0,
                "ranges": np.array([1.0, np.nan, np.inf, 2.5, -np.inf, 7.99], dtype=np.float32),
            },
            {
                "name": "rear_left",
                "t": 0.05 * k,
                "mount": [-0.3, 0.25, math.pi],
                "angle_min": 0.0,
                "angle_increment": 0.1,
                "range_max": 4.0,
                "ranges": [0.5, math.nan],
            },
        ],
    )


def make_event(t: float, kind: str = "contact") -> dict[str, Any]:
    return {"t": t, "kind": kind, "x": 1.25, "y": -0.5, "speed": 0.3, "detail": "left armrest"}


def same(a: Any, b: Any, where: str = "") -> None:
    """Equal values of equal types, NaN equal to NaN; fails naming the place."""
    assert type(a) is type(b), f"{where}: {type(a).__name__} != {type(b).__name__}"
    if isinstance(a, dict):
        assert a.keys() == b.keys(), f"{where}: keys {sorted(a)} != {sorted(b)}"
        for key in a:
            same(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, list):
        assert len(a) == len(b), f"{where}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and math.isnan(a):
        assert math.isnan(b), f"{where}: {a} != {b}"
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def write_log(path: Path, n: int = 5) -> list[dict[str, Any]]:
    ticks = [full_tick(k) if k % 2 == 0 else make_tick(k) for k in range(n)]
    with EpisodeLogWriter(path, make_meta()) as writer:
        for k, tick in enumerate(ticks):
            writer.write_tick(tick)
            if k == 2:
                writer.write_event(make_event(tick["t"]))
        writer.write_event(make_event(ticks[-1]["t"], "goal"))
    return ticks


def raw_mcap(path: Path, messages: list[tuple[str, int, bytes]]) -> None:
    """An MCAP file written with the plain mcap writer: (topic, log time [ns], bytes)."""
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        channels: dict[str, int] = {}
        for topic, ns, data in messages:
            if topic not in channels:
                schema_id = writer.register_schema("x", "jsonschema", b"{}")
                channels[topic] = writer.register_channel(topic, "json", schema_id)
            writer.add_message(channels[topic], ns, data, ns)
        writer.finish()


def dumps(value: Any) -> bytes:
    return json.dumps(value).encode()


# --------------------------------------------------------------------------------------
# A small validator for the subset of JSON Schema our schemas use


def validate(value: Any, schema: dict[str, Any], where: str = "$") -> None:
    if "anyOf" in schema:
        errors = []
        for option in schema["anyOf"]:
            try:
                validate(value, option, where)
                break
            except AssertionError as e:
                errors.append(str(e))
        else:
            raise AssertionError(f"{where}: matches no option: {errors}")
    types = schema.get("type")
    if types is not None:
        names = [types] if isinstance(types, str) else types
        checks = {
            "object": lambda v: isinstance(v, dict),
            "array": lambda v: isinstance(v, list),
            "string": lambda v: isinstance(v, str),
            "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
            "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
            "null": lambda v: v is None,
        }
        assert any(checks[name](value) for name in names), f"{where}: {value!r} is not {names}"
    if "enum" in schema:
        assert value in schema["enum"], f"{where}: {value!r} not in {schema['enum']}"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        assert value >= schema.get("minimum", -math.inf), f"{where}: {value} below minimum"
        assert value <= schema.get("maximum", math.inf), f"{where}: {value} above maximum"
    if isinstance(value, str):
        assert len(value) >= schema.get("minLength", 0), f"{where}: too short"
        if "pattern" in schema:
            assert re.search(schema["pattern"], value), f"{where}: {value!r} does not match"
    if isinstance(value, dict):
        for key in schema.get("required", []):
            assert key in value, f"{where}: missing {key}"
        for key, sub in schema.get("properties", {}).items():
            if key in value:
                validate(value[key], sub, f"{where}.{key}")
    if isinstance(value, list):
        assert len(value) >= schema.get("minItems", 0), f"{where}: too few items"
        assert len(value) <= schema.get("maxItems", math.inf), f"{where}: too many items"
        if "items" in schema:
            for i, item in enumerate(value):
                validate(item, schema["items"], f"{where}[{i}]")


# --------------------------------------------------------------------------------------
# Round trip


def expected_tick(tick: dict[str, Any]) -> dict[str, Any]:
    """The normalised form the reader gives back: lists of floats, ints, strs."""

    def floats(v: Any) -> Any:
        if isinstance(v, np.ndarray):
            v = v.tolist()
        if isinstance(v, (list, tuple)):
            return [floats(x) for x in v]
        return float(v)

    out: dict[str, Any] = {}
    for key, value in tick.items():
        if key in ("status", "posture") or value is None:
            out[key] = value
        elif key == "intended_plan":
            out[key] = int(value)
        elif key == "scans":
            out[key] = [{k: (v if k == "name" else floats(v)) for k, v in scan.items()} for scan in value]
        else:
            out[key] = floats(value)
    return out


def test_round_trip_meta_ticks_events(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    ticks = write_log(path)
    log = EpisodeLog.open(path)
    assert log.path == str(path)
    assert len(log) == len(ticks) == 5
    same(
        log.meta,
        {
            "scenario": "corridor",
            "scenario_hash": "abc123",
            "seed": 42,
            "tick_hz": 20.0,
            "radhar_version": "0.1.0",
            "driver": {"model": "tremor", "gain": 0.5, "tags": ["a", "b"]},
            "policy": "shared",
            "paths": PATHS,
        },
    )
    for k, (got, wrote) in enumerate(zip(log.ticks, ticks)):
        same(got, expected_tick(wrote), f"tick {k}")
    # the non-finite ranges come back as they were written, each kind in its place
    ranges = log.ticks[0]["scans"][0]["ranges"]
    assert math.isnan(ranges[1]) and ranges[2] == math.inf and ranges[4] == -math.inf
    assert ranges[5] == float(np.float32(7.99))  # float32 in, the same value out
    assert log.ticks[0]["plans"][1] == math.inf
    same(log.events, [make_event(0.1), make_event(0.2, "goal")])


def test_optional_fields_missing_or_none_stay_so(tmp_path: Path) -> None:
    path = tmp_path / "opt.mcap"
    with EpisodeLogWriter(path, {"scenario": "s"}) as writer:
        writer.write_tick(make_tick(0))
        writer.write_tick(make_tick(1, plans=None, posterior=None, force=None, scans=None))
        writer.write_tick(make_tick(2, scans=[], people=np.zeros((0, 4)), plans=[]))
    ticks = EpisodeLog.open(path).ticks
    assert not {"plans", "posterior", "force", "scans"} & ticks[0].keys()
    assert all(ticks[1][key] is None for key in ("plans", "posterior", "force", "scans"))
    assert ticks[2]["scans"] == [] and ticks[2]["people"] == [] and ticks[2]["plans"] == []


def test_finite_floats_read_back_bit_for_bit(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    values = [0.1, 1e-300, -0.0, 5e-324, 1.7976931348623157e308, *rng.normal(size=20).tolist()]
    path = tmp_path / "exact.mcap"
    with EpisodeLogWriter(path, {}) as writer:
        for k, v in enumerate(values):
            writer.write_tick(make_tick(k, pose=[v, -v, v], plans=[v], t=float(k) + abs(v) % 1))
    for k, tick in enumerate(EpisodeLog.open(path).ticks):
        for got in (*tick["pose"][::2], tick["plans"][0]):
            assert got.hex() == values[k].hex()
        assert math.copysign(1.0, tick["pose"][1]) == -math.copysign(1.0, values[k])


def test_arrays_shapes_and_values(tmp_path: Path) -> None:
    path = tmp_path / "arr.mcap"
    ticks = write_log(path, n=4)
    arrays = EpisodeLog.open(path).arrays()
    shapes = {key: value.shape for key, value in arrays.items()}
    assert shapes == {
        "t": (4,),
        "pose": (4, 3),
        "odom": (4, 3),
        "velocity": (4, 2),
        "joystick": (4, 2),
        "user_command": (4, 2),
        "command": (4, 2),
        "intended_plan": (4,),
        # ticks 0 and 2 have plans and posteriors (issue 21: arrays() gives them too)
        "plans": (2, 3),
        "plans_tick": (2,),
        "posterior": (2, 3),
        "posterior_tick": (2,),
    }
    assert arrays["intended_plan"].dtype == np.int64 and arrays["pose"].dtype == np.float64
    np.testing.assert_array_equal(arrays["t"], [t["t"] for t in ticks])
    np.testing.assert_array_equal(arrays["pose"], [t["pose"] for t in ticks])
    np.testing.assert_array_equal(arrays["odom"], np.array([t["odom"] for t in ticks]))
    np.testing.assert_array_equal(arrays["velocity"][2], [0.8, 0.1])
    np.testing.assert_array_equal(arrays["intended_plan"], [0, 1, 2, 0])


def test_arrays_of_an_empty_log(tmp_path: Path) -> None:
    path = tmp_path / "empty.mcap"
    EpisodeLogWriter(path, {"scenario": "nothing"}).close()
    log = EpisodeLog.open(path)
    assert len(log) == 0 and log.events == []
    arrays = log.arrays()
    assert arrays["t"].shape == (0,) and arrays["pose"].shape == (0, 3) and arrays["command"].shape == (0, 2)


# --------------------------------------------------------------------------------------
# Replay


def test_replay_yields_ticks_in_order_without_sleeping(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "r.mcap"
    write_log(path)

    def no_sleep(seconds: float) -> None:
        raise AssertionError("replay with speed=None must not sleep")

    monkeypatch.setattr(episode_log, "time", SimpleNamespace(sleep=no_sleep, monotonic=lambda: 0.0))
    assert [t["t"] for t in replay(path)] == [0.05 * k for k in range(5)]
    log = EpisodeLog.open(path)
    assert list(replay(log)) == log.ticks


def test_replay_paces_by_sim_time_over_speed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "r.mcap"
    with EpisodeLogWriter(path, {}) as writer:
        for t in (1.0, 1.1, 1.1, 1.4, 2.4):
            writer.write_tick(make_tick(0, t=t))
    clock = [100.0]
    sleeps: list[float] = []

    def fake_sleep(seconds: float) -> None:
        sleeps.append(seconds)
        clock[0] += seconds

    monkeypatch.setattr(episode_log, "time", SimpleNamespace(sleep=fake_sleep, monotonic=lambda: clock[0]))
    seen = []
    for tick in replay(path, speed=2.0):
        seen.append(tick["t"])
        if tick["t"] == 1.4:
            clock[0] += 0.2  # the consumer takes 0.2 s: the next sleep is that much shorter
    assert seen == [1.0, 1.1, 1.1, 1.4, 2.4]
    # due 0.05, 0.05, 0.2, 0.7 s after the first tick; the 0.2 s the consumer took counts
    assert sleeps == pytest.approx([0.05, 0.15, 0.5 - 0.2])


@pytest.mark.parametrize("speed", [0, -1.0, math.nan, math.inf, True])
def test_replay_rejects_bad_speed(tmp_path: Path, speed: float) -> None:
    path = tmp_path / "r.mcap"
    write_log(path, n=1)
    with pytest.raises(ValueError, match="speed"):
        replay(path, speed=speed)


# --------------------------------------------------------------------------------------
# The file as plain MCAP, and Foxglove shapes


def test_plain_mcap_reader_sees_schemas_topics_and_foxglove_shapes(tmp_path: Path) -> None:
    path = tmp_path / "fox.mcap"
    ticks = write_log(path, n=3)
    expected = {
        "/episode/meta": "radhar.EpisodeMeta",
        "/radhar/tick": "radhar.Tick",
        "/radhar/event": "radhar.Event",
        "/chair/pose": "foxglove.PoseInFrame",
        "/chair/odom": "foxglove.PoseInFrame",
        "/tf": "foxglove.FrameTransform",
        "/people": "foxglove.PosesInFrame",
        "/scan/front": "foxglove.LaserScan",
        "/scan/rear_left": "foxglove.LaserScan",
    }
    by_topic: dict[str, list[tuple[int, Any]]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary_ = reader.get_summary()
        assert summary_ is not None and summary_.statistics is not None
        assert summary_.statistics.message_count == 1 + 3 * 5 + 2 * 2 + 2
        for schema, channel, message in reader.iter_messages():
            assert schema is not None
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            assert schema.name == expected[channel.topic]
            schema_json = json.loads(schema.data)
            assert schema_json == SCHEMAS[schema.name]
            value = json.loads(message.data)
            validate(value, schema_json, channel.topic)
            by_topic.setdefault(channel.topic, []).append((message.log_time, value))
    assert set(by_topic) == set(expected)
    assert by_topic["/episode/meta"][0][0] == 0
    assert [ns for ns, _ in by_topic["/radhar/tick"]] == [round(t["t"] * 1e9) for t in ticks]

    ns, pose = by_topic["/chair/pose"][2]
    assert ns == 100_000_000
    x, y, theta = ticks[2]["pose"]
    assert pose == {
        "timestamp": {"sec": 0, "nsec": 100_000_000},
        "frame_id": "world",
        "pose": {
            "position": {"x": x, "y": y, "z": 0.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(theta / 2), "w": math.cos(theta / 2)},
        },
    }
    _, tf = by_topic["/tf"][2]
    assert (tf["parent_frame_id"], tf["child_frame_id"]) == ("world", "base_link")
    assert tf["translation"] == {"x": x, "y": y, "z": 0.0}
    _, people = by_topic["/people"][0]
    assert len(people["poses"]) == 2 and people["poses"][0]["position"] == {"x": 3.0, "y": 1.0, "z": 0.0}
    assert people["poses"][0]["orientation"]["w"] == pytest.approx(0.0, abs=1e-12)  # heading -x

    _, scan = by_topic["/scan/front"][1]  # the scans of tick 2
    assert scan["frame_id"] == "base_link"
    assert scan["timestamp"] == {"sec": 0, "nsec": 90_000_000}
    assert scan["pose"]["position"] == {"x": 0.6, "y": 0.0, "z": 0.0}
    assert scan["start_angle"] == -1.5 and scan["end_angle"] == -1.5 + 5 * 0.5
    assert scan["ranges"] == [1.0, None, None, 2.5, None, float(np.float32(7.99))]
    assert scan["intensities"] == []
    _, rear = by_topic["/scan/rear_left"][0]
    assert rear["pose"]["orientation"]["z"] == pytest.approx(1.0)

    # /radhar/tick carries the non-finite ranges as the documented tokens, and (format 2,
    # issue 21) plans and posterior packed: base64 of their little-endian bytes
    _, raw_tick = by_topic["/radhar/tick"][0]
    assert raw_tick["plans"] == {
        "dtype": "<f4",
        "base64": base64.b64encode(np.array([1.5, np.inf, 0.25], "<f4").tobytes()).decode(),
    }
    assert raw_tick["posterior"] == {
        "dtype": "<f8",
        "base64": base64.b64encode(np.array([0.2, 0.7, 0.1], "<f8").tobytes()).decode(),
    }
    assert raw_tick["scans"][0]["ranges"][1:5] == ["NaN", "Infinity", 2.5, "-Infinity"]
    assert by_topic["/episode/meta"][0][1]["radhar_log"] == 2


# --------------------------------------------------------------------------------------
# Summary


def test_summary(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    write_log(path)
    result = summary(path)
    assert result == {
        "file": str(path),
        "ticks": 5,
        "duration_s": pytest.approx(0.2),
        "events": {"contact": 1, "goal": 1},
        "topics": {
            "/chair/odom": 5,
            "/chair/pose": 5,
            "/episode/meta": 1,
            "/people": 5,
            "/radhar/event": 2,
            "/radhar/tick": 5,
            "/scan/front": 3,
            "/scan/rear_left": 3,
            "/tf": 5,
        },
        "scenario": "corridor",
        "seed": 42,
        "recovered": None,
    }
    json.dumps(result)  # plain data


def test_summary_without_scenario_or_ticks(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    EpisodeLogWriter(path, {}).close()
    result = summary(path)
    assert result["ticks"] == 0 and result["duration_s"] == 0.0
    assert result["scenario"] is None and result["seed"] is None and result["events"] == {}


# --------------------------------------------------------------------------------------
# Errors reading


def test_not_an_mcap_file(tmp_path: Path) -> None:
    path = tmp_path / "notes.mcap"
    path.write_text("just some text, no MCAP here\n")
    with pytest.raises(EpisodeLogError, match="not an MCAP file") as info:
        EpisodeLog.open(path)
    assert str(path) in str(info.value) and isinstance(info.value, OSError)
    assert info.value.filename == str(path)


def test_empty_and_missing_files(tmp_path: Path) -> None:
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(EpisodeLogError, match="not an MCAP file .empty."):
        EpisodeLog.open(empty)
    missing = tmp_path / "missing.mcap"
    with pytest.raises(EpisodeLogError, match="cannot read") as info:
        EpisodeLog.open(missing)
    assert info.value.errno == errno.ENOENT and str(missing) in str(info.value)


@pytest.mark.parametrize("fraction", [0.5, 0.9, 0.1])
def test_truncated_file(tmp_path: Path, fraction: float) -> None:
    path = tmp_path / "cut.mcap"
    write_log(path, n=20)
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * fraction)])
    with pytest.raises(EpisodeLogError, match="truncated") as info:
        EpisodeLog.open(path)
    assert str(info.value).startswith(f"{path}: ")


def test_corrupt_chunk_is_an_episode_log_error(tmp_path: Path) -> None:
    path = tmp_path / "bad.mcap"
    write_log(path, n=200)  # the chunk of messages is most of the file
    data = bytearray(path.read_bytes())
    middle = len(data) // 3
    data[middle : middle + 64] = bytes(64)
    path.write_bytes(bytes(data))
    with pytest.raises(EpisodeLogError, match="corrupt") as info:
        EpisodeLog.open(path)
    assert str(path) in str(info.value)


def test_malformed_json_names_topic_and_index(tmp_path: Path) -> None:
    path = tmp_path / "json.mcap"
    tick = json.loads(json.dumps(expected_tick(make_tick(0))))
    raw_mcap(
        path,
        [
            ("/episode/meta", 0, dumps({"scenario": "x"})),
            ("/radhar/tick", 0, dumps(tick)),
            ("/radhar/tick", 50_000_000, b'{"t": 0.05, "pose": [1, 2'),
        ],
    )
    with pytest.raises(EpisodeLogError, match="malformed JSON") as info:
        EpisodeLog.open(path)
    error = info.value
    assert (error.topic, error.index) == ("/radhar/tick", 1)
    assert str(error).startswith(f"{path}: /radhar/tick message 1: malformed JSON")


def test_bare_nan_is_not_json(tmp_path: Path) -> None:
    path = tmp_path / "nan.mcap"
    raw_mcap(path, [("/episode/meta", 0, b'{"tick_hz": NaN}')])
    with pytest.raises(EpisodeLogError, match="malformed JSON: NaN is not JSON"):
        EpisodeLog.open(path)


def test_deeply_nested_json_is_refused_before_parsing(tmp_path: Path) -> None:
    """5000 levels in a meta and in a tick: an EpisodeLogError naming the limit, not a RecursionError."""
    from radhar.io.limits import MAX_DEPTH

    path = tmp_path / "deep.mcap"
    raw_mcap(path, [("/episode/meta", 0, b'{"scenario": ' + b"[" * 5000 + b"]" * 5000 + b"}")])
    with pytest.raises(EpisodeLogError, match=f"nested deeper than {MAX_DEPTH} levels") as info:
        EpisodeLog.open(path, recover=True)
    assert (info.value.topic, info.value.index) == ("/episode/meta", 0)
    assert str(info.value).startswith(f"{path}: /episode/meta message 0: malformed JSON: line 1, column ")
    tick = json.loads(json.dumps(expected_tick(make_tick(0))))
    deep = dumps(tick)[:-1] + b', "x": ' + b"{" * 70 + b"}" * 70 + b"}"
    raw_mcap(path, [("/episode/meta", 0, dumps({})), ("/radhar/tick", 0, deep)])
    with pytest.raises(EpisodeLogError, match="nested deeper") as info:
        EpisodeLog.open(path)
    assert (info.value.topic, info.value.index) == ("/radhar/tick", 0)


def test_missing_meta(tmp_path: Path) -> None:
    path = tmp_path / "nometa.mcap"
    raw_mcap(path, [("/radhar/tick", 0, dumps(expected_tick(make_tick(0))))])
    with pytest.raises(EpisodeLogError, match="missing meta") as info:
        EpisodeLog.open(path)
    assert str(path) in str(info.value)


def test_two_metas(tmp_path: Path) -> None:
    path = tmp_path / "twometa.mcap"
    raw_mcap(path, [("/episode/meta", 0, b"{}"), ("/episode/meta", 1, b"{}")])
    with pytest.raises(EpisodeLogError, match="2 messages on /episode/meta"):
        EpisodeLog.open(path)


def test_record_failing_schema_names_field(tmp_path: Path) -> None:
    path = tmp_path / "schema.mcap"
    good = expected_tick(make_tick(0))
    bad = dict(expected_tick(make_tick(1)), pose=[0.0, "north", 0.0])
    missing = expected_tick(make_tick(2))
    del missing["status"]
    for broken, field in ((bad, "pose[1]"), (missing, "status")):
        raw_mcap(
            path,
            [
                ("/episode/meta", 0, b"{}"),
                ("/radhar/tick", 0, dumps(good)),
                ("/radhar/tick", 1, dumps(broken)),
            ],
        )
        with pytest.raises(EpisodeLogError, match="fails schema radhar.Tick") as info:
            EpisodeLog.open(path)
        assert (info.value.topic, info.value.index, info.value.field) == ("/radhar/tick", 1, field)
        assert f"field {field!r}" in str(info.value)
    raw_mcap(path, [("/episode/meta", 0, b"{}"), ("/radhar/event", 0, dumps({"t": 0.0, "kind": "goal"}))])
    with pytest.raises(
        EpisodeLogError, match="/radhar/event message 0: fails schema radhar.Event: field 'x'"
    ):
        EpisodeLog.open(path)
    raw_mcap(path, [("/episode/meta", 0, b"[1, 2]")])
    with pytest.raises(EpisodeLogError, match="/episode/meta message 0: fails schema radhar.EpisodeMeta"):
        EpisodeLog.open(path)


def test_reader_keeps_fields_a_newer_writer_added(tmp_path: Path) -> None:
    path = tmp_path / "newer.mcap"
    tick = dict(expected_tick(make_tick(0)), battery=0.8)
    raw_mcap(path, [("/episode/meta", 0, b"{}"), ("/radhar/tick", 0, dumps(tick))])
    assert EpisodeLog.open(path).ticks[0]["battery"] == 0.8


def test_errors_pickle() -> None:
    error = EpisodeLogError("f.mcap", "bad", topic="/radhar/tick", index=3, field="pose")
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is EpisodeLogError and str(copy) == str(error) and copy.field == "pose"
    record = EpisodeRecordError("tick", "pose[2]", "must be finite, got nan")
    assert str(pickle.loads(pickle.dumps(record))) == "tick field 'pose[2]': must be finite, got nan"


# --------------------------------------------------------------------------------------
# Errors writing


def test_tick_missing_a_key_raises_and_the_file_keeps_earlier_ticks(tmp_path: Path) -> None:
    path = tmp_path / "partial.mcap"
    bad = make_tick(3)
    del bad["joystick"]
    with pytest.raises(ValueError, match="'joystick'") as info, EpisodeLogWriter(path, make_meta()) as writer:
        for k in range(3):
            writer.write_tick(make_tick(k))
        writer.write_tick(bad)
    assert isinstance(info.value, EpisodeRecordError) and info.value.field == "joystick"
    assert writer.closed
    log = EpisodeLog.open(path)
    assert [t["t"] for t in log.ticks] == [0.0, 0.05, 0.1]


@pytest.mark.parametrize(
    ("change", "field", "reason"),
    [
        ({"pose": [0.0, 0.0]}, "pose", "expected 3 numbers"),
        ({"pose": [0.0, math.nan, 0.0]}, "pose[1]", "must be finite"),
        ({"velocity": [0.5, "fast"]}, "velocity[1]", "expected a number"),
        ({"command": [True, 0.0]}, "command[0]", "expected a number"),
        ({"joystick": [1.5, 0.0]}, "joystick[0]", r"in \[-1, 1\]"),
        ({"t": -1.0}, "t", ">= 0"),
        ({"t": math.inf}, "t", "must be finite"),
        ({"intended_plan": 1.0}, "intended_plan", "expected an integer"),
        ({"intended_plan": 3}, "intended_plan", "0..2"),
        ({"status": 3}, "status", "expected a string"),
        ({"people": [[1.0, 2.0, 0.0]]}, "people[0]", "expected 4 numbers"),
        ({"people": 5}, "people", "expected a list"),
        ({"plans": [1.0, 2.0]}, "plans", r"one entry per path of meta.paths \(3\)"),
        ({"posterior": [0.5, 1.5, 0.0]}, "posterior[1]", "probability"),
        ({"posterior": [0.5, math.nan, 0.0]}, "posterior[1]", "must be finite"),
        ({"force": [1.0, math.inf]}, "force[1]", "must be finite"),
        ({"posteriors": [1.0]}, "posteriors", "unknown field"),
        ({"scans": [{"name": "a/b"}]}, "scans[0].t", "missing"),
        ({"scans": "front"}, "scans", "expected a list"),
    ],
)
def test_bad_tick_raises_naming_the_field_and_writes_nothing(
    tmp_path: Path, change: dict[str, Any], field: str, reason: str
) -> None:
    path = tmp_path / "bad.mcap"
    with EpisodeLogWriter(path, make_meta()) as writer:
        writer.write_tick(full_tick(0))
        with pytest.raises(EpisodeRecordError, match=reason) as info:
            writer.write_tick(dict(full_tick(1), **change))
        assert info.value.field == field and f"'{field}'" in str(info.value)
        writer.write_tick(full_tick(2))
    log = EpisodeLog.open(path)
    assert [t["t"] for t in log.ticks] == [0.0, 0.1]
    assert log.topics["/chair/pose"] == 2 and log.topics["/scan/front"] == 2


def test_bad_scans(tmp_path: Path) -> None:
    scan = full_tick(0)["scans"][0]
    cases = [
        ({**scan, "name": "front/left"}, "scans[0].name", "letters"),
        ({**scan, "range_max": 0.0}, "scans[0].range_max", "> 0"),
        ({**scan, "t": -0.5}, "scans[0].t", ">= 0"),
        ({**scan, "mount": [0.0, math.nan, 0.0]}, "scans[0].mount[1]", "finite"),
        ({**scan, "ranges": [1.0, "far"]}, "scans[0].ranges[1]", "a number"),
        ({**scan, "intensity": []}, "scans[0].intensity", "unknown"),
    ]
    with EpisodeLogWriter(tmp_path / "s.mcap", {}) as writer:
        for bad, field, reason in cases:
            with pytest.raises(EpisodeRecordError, match=reason) as info:
                writer.write_tick(make_tick(0, scans=[bad]))
            assert info.value.field == field
        with pytest.raises(EpisodeRecordError, match="appears twice"):
            writer.write_tick(make_tick(0, scans=[scan, scan]))


def test_ticks_must_come_in_time_order(tmp_path: Path) -> None:
    with EpisodeLogWriter(tmp_path / "order.mcap", {}) as writer:
        writer.write_tick(make_tick(2))
        writer.write_tick(make_tick(2))  # the same time is fine
        with pytest.raises(EpisodeRecordError, match="before the previous tick"):
            writer.write_tick(make_tick(1))


def test_bad_event(tmp_path: Path) -> None:
    with EpisodeLogWriter(tmp_path / "ev.mcap", {}) as writer:
        with pytest.raises(EpisodeRecordError, match="'speed'"):
            writer.write_event({**make_event(0.0), "speed": math.nan})
        with pytest.raises(EpisodeRecordError, match="'kind': must not be empty"):
            writer.write_event({**make_event(0.0), "kind": ""})
        event = make_event(0.0)
        del event["detail"]
        with pytest.raises(EpisodeRecordError, match="'detail': missing"):
            writer.write_event(event)


def test_bad_meta_creates_no_file(tmp_path: Path) -> None:
    path = tmp_path / "meta.mcap"
    for meta, field in (
        ({"tick_hz": math.nan}, "tick_hz"),
        ({"paths": [[1.0, 0.0]]}, "paths[0]"),
        ({"seed": "seven"}, "seed"),
        ({"driver": {"when": object()}}, "driver.when"),
    ):
        with pytest.raises(EpisodeRecordError) as info:
            EpisodeLogWriter(path, meta)
        assert info.value.field == field
    assert not path.exists()


def test_write_after_close_and_unwritable_path(tmp_path: Path) -> None:
    writer = EpisodeLogWriter(tmp_path / "c.mcap", {})
    writer.close()
    writer.close()  # a second close does nothing
    with pytest.raises(ValueError, match="closed"):
        writer.write_tick(make_tick(0))
    with pytest.raises(EpisodeLogError, match="cannot create") as info:
        EpisodeLogWriter(tmp_path / "no" / "such" / "dir.mcap", {})
    assert info.value.errno == errno.ENOENT


# --------------------------------------------------------------------------------------
# Recordings cut short (a writer killed, a power loss)


@pytest.fixture(scope="module")
def long_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real episode's log of several chunks (the corridor, about 6 MB)."""
    from radhar import sim

    path = tmp_path_factory.mktemp("long") / "corridor.mcap"
    sim.run_episode("corridor", driver="expert", seed=0, log=path)
    return path


def test_a_cut_recording_gives_its_complete_chunks(
    long_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    whole = EpisodeLog.open(long_log)
    assert whole.recovered is None and len(whole.ticks) > 500
    data = long_log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    with pytest.raises(EpisodeLogError, match="truncated"):
        EpisodeLog.open(cut)  # strict by default: nothing is taken for whole that is not
    got = EpisodeLog.open(cut, recover=True)
    r = got.recovered
    assert r is not None and r["bytes"] == cut.stat().st_size and "truncated" in r["reason"]
    # What is kept is the episode's beginning, exactly as written, and most of what is there.
    n = len(got.ticks)
    assert 0.4 * len(whole.ticks) < n < len(whole.ticks)
    assert got.ticks == whole.ticks[:n] and got.meta == whole.meta
    assert got.events == [e for e in whole.events if e["t"] <= got.ticks[-1]["t"]]
    doc = episode_log.summary(cut, recover=True)
    assert doc["ticks"] == n and doc["recovered"] == r
    # The command line reads it with a warning, on stderr.
    from radhar import cli

    assert cli.main(["log", "summary", str(cut), "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["ticks"] == n
    assert "cut recording" in captured.err and str(cut) in captured.err
    # And learning from it says so.
    from radhar import learn

    with pytest.warns(UserWarning, match="cut recording"):
        assert len(learn._open_log(cut).ticks) == n


def test_a_damaged_chunk_keeps_the_chunks_before_it(long_log: Path, tmp_path: Path) -> None:
    whole = EpisodeLog.open(long_log)
    data = bytearray(long_log.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 64] = bytes(64)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(EpisodeLogError, match="corrupt"):
        EpisodeLog.open(bad)
    got = EpisodeLog.open(bad, recover=True)
    assert got.recovered is not None and "corrupt" in got.recovered["reason"]
    n = len(got.ticks)
    assert 0 < n < len(whole.ticks) and got.ticks == whole.ticks[:n]


def test_a_recording_cut_in_its_first_chunk_has_nothing_to_recover(long_log: Path, tmp_path: Path) -> None:
    cut = tmp_path / "early.mcap"
    cut.write_bytes(long_log.read_bytes()[:4000])
    with pytest.raises(EpisodeLogError, match="nothing to recover") as info:
        EpisodeLog.open(cut, recover=True)
    assert str(info.value).startswith(f"{cut}: ")


def test_the_tick_schema_and_checks_come_from_the_cores_one_list_of_fields() -> None:
    # Issue 18: the tick's fields were written in StepOutput, the binding's dict (which
    # renames guidance_force to force), the schema, the checks and a docstring.
    import hashlib

    from radhar import _core, sim
    from radhar.io.episode_schemas import TICK

    names = [f[0] for f in _core.TICK_FIELDS]
    assert list(TICK["properties"]) == names
    assert TICK["required"] == [f[0] for f in _core.TICK_FIELDS if f[4]]
    assert episode_log._TICK_REQUIRED + episode_log._TICK_OPTIONAL == tuple(names)
    # The schema format-1 log files carry is the same, byte for byte, as before the change;
    # format 2 (issue 21) changed only plans and posterior to packed arrays.
    from radhar.io.episode_schemas import SCHEMAS_BY_FORMAT

    text = json.dumps(SCHEMAS_BY_FORMAT[1]["radhar.Tick"], separators=(",", ":"))
    assert hashlib.sha256(text.encode()).hexdigest() == (
        "4c36c36aa99bd85f3de78898f43ba37051afd58762ca6dfb3e712ec09c6f10f8"
    )
    text = json.dumps(SCHEMAS["radhar.Tick"], separators=(",", ":"))
    assert hashlib.sha256(text.encode()).hexdigest() == (
        "b89f040f5535a4a39262d9c3492e549c36defeb9e454db362835b524d4ee7232"
    )
    v1, v2 = SCHEMAS_BY_FORMAT[1]["radhar.Tick"]["properties"], TICK["properties"]
    assert [k for k in names if v1[k] != v2[k]] == ["plans", "posterior"]
    # The episode's record has only fields of the list, every required one among them.
    ep = sim.make_episode("doorway")
    rec = ep.step(plans=True)
    keys = set(rec) - {"events"}
    assert keys <= set(names) and set(TICK["required"]) <= keys and "force" in keys
    # The bounds of the list are the checks' bounds.
    bad = {**rec, "t": 0.0, "hand_force": -0.5}
    with pytest.raises(episode_log.EpisodeRecordError, match="hand_force"):
        episode_log._check_tick({k: v for k, v in bad.items() if k != "events"}, None, decoded=False)


# --------------------------------------------------------------------------------------
# Format 2 (issue 21): plans and posterior packed, arrays kept as numpy


def packed(values: Any, dtype: str = "<f4") -> dict[str, str]:
    data = values if isinstance(values, bytes) else np.asarray(values, dtype).tobytes()
    return {"dtype": dtype, "base64": base64.b64encode(data).decode()}


def test_packed_round_trip_is_bit_for_bit(tmp_path: Path) -> None:
    # float32 plans with a NaN of its own payload, both infinities, subnormals, -0.0;
    # float64 posteriors with subnormals and -0.0
    nan = np.array([0x7FC01234], np.uint32).view(np.float32)[0]
    plans = np.array([nan, np.inf, -np.inf, 1e-45, -0.0, 3.4028235e38], np.float32)
    posterior = np.array([5e-324, -0.0, 1.0, 2.2250738585072014e-308, 0.5, 1 / 3])
    rng = np.random.default_rng(21)
    rows = [rng.random(6).astype(np.float32) for _ in range(3)]
    path = tmp_path / "bits.mcap"
    meta = {"paths": [[1.0, 0.0, 2.0]] * 6}
    with EpisodeLogWriter(path, meta) as writer:
        writer.write_tick(make_tick(0, plans=plans, posterior=posterior))
        writer.write_tick(make_tick(1))  # no plans
        for k, row in enumerate(rows, 2):
            writer.write_tick(make_tick(k, plans=row.tolist(), posterior=row.astype(np.float64) / 6))
    log = EpisodeLog.open(path)
    assert log.log_format == 2 and "radhar_log" not in log.meta
    arrays = log.arrays()
    assert arrays["plans"].dtype == np.float32 and arrays["plans"].shape == (4, 6)
    np.testing.assert_array_equal(arrays["plans_tick"], [0, 2, 3, 4])
    assert arrays["plans"][0].tobytes() == plans.tobytes()  # NaN payload and -0.0 too
    assert arrays["plans"][1:].tobytes() == np.stack(rows).tobytes()
    assert arrays["posterior"].dtype == np.float64 and arrays["posterior"][0].tobytes() == posterior.tobytes()
    np.testing.assert_array_equal(arrays["posterior_tick"], [0, 2, 3, 4])
    # The ticks' lists hold the same values (floats; NaN as math.nan)
    got = log.ticks[0]["plans"]
    assert type(got) is list and all(type(x) is float for x in got)
    assert math.isnan(got[0]) and got[1:] == plans[1:].astype(np.float64).tolist()
    assert math.copysign(1.0, got[4]) == -1.0 and got[3] == float(np.float32(1e-45))
    assert [x.hex() for x in log.ticks[0]["posterior"]] == [float(x).hex() for x in posterior]
    assert log.ticks[2]["plans"] == rows[0].astype(np.float64).tolist()
    assert "plans" not in log.ticks[1]


def test_plans_that_float32_does_not_hold_are_packed_as_float64(tmp_path: Path) -> None:
    path = tmp_path / "f8.mcap"
    with EpisodeLogWriter(path, {}) as writer:
        writer.write_tick(make_tick(0, plans=[0.1, 1e-300, 2.0]))  # not float32 values
        writer.write_tick(make_tick(1, plans=[0.5, 1.5, 2.0]))  # float32 values
    with open(path, "rb") as f:
        ticks = [
            json.loads(m.data) for _, c, m in make_reader(f).iter_messages() if c.topic == "/radhar/tick"
        ]
    assert [t["plans"]["dtype"] for t in ticks] == ["<f8", "<f4"]
    log = EpisodeLog.open(path)
    assert [x.hex() for x in log.ticks[0]["plans"]] == [x.hex() for x in (0.1, 1e-300, 2.0)]
    plans = log.arrays()["plans"]
    assert plans.dtype == np.float64 and plans[0].tolist() == [0.1, 1e-300, 2.0]


def test_format_1_is_written_on_request_and_reads_back_the_same(tmp_path: Path) -> None:
    """Format 1 (the JSON arrays of every log before issue 21) still reads, and the
    writer still writes it (Foxglove plots its plans)."""
    one, two = tmp_path / "one.mcap", tmp_path / "two.mcap"
    ticks = [full_tick(k) if k % 2 == 0 else make_tick(k) for k in range(5)]
    for path, log_format in ((one, 1), (two, 2)):
        with EpisodeLogWriter(path, make_meta(), log_format=log_format) as writer:
            for tick in ticks:
                writer.write_tick(tick)
    with open(one, "rb") as f:
        reader = make_reader(f)
        schemas = {s.name: json.loads(s.data) for s in reader.get_summary().schemas.values()}  # type: ignore[union-attr]
        raw = {c.topic: json.loads(m.data) for _, c, m in reader.iter_messages() if c.topic != "/radhar/tick"}
        f.seek(0)
        first = next(
            json.loads(m.data) for _, c, m in make_reader(f).iter_messages() if c.topic == "/radhar/tick"
        )
    from radhar.io.episode_schemas import SCHEMAS_BY_FORMAT

    assert schemas["radhar.Tick"] == SCHEMAS_BY_FORMAT[1]["radhar.Tick"]
    assert (
        "radhar_log" not in raw["/episode/meta"]
        and "radhar_log" not in schemas["radhar.EpisodeMeta"]["properties"]
    )
    assert first["plans"] == [1.5, "Infinity", 0.25] and first["posterior"] == [0.2, 0.7, 0.1]
    a, b = EpisodeLog.open(one), EpisodeLog.open(two)
    assert (a.log_format, b.log_format) == (1, 2)
    assert a.meta == b.meta and a.ticks == b.ticks and a.events == b.events
    for k, (got, wrote) in enumerate(zip(a.ticks, ticks)):
        same(got, expected_tick(wrote), f"tick {k}")
    for key, value in a.arrays().items():
        other = b.arrays()[key]
        assert value.dtype == other.dtype and value.tobytes() == other.tobytes(), key
    with pytest.raises(ValueError, match="log_format must be one of 1, 2"):
        EpisodeLogWriter(tmp_path / "three.mcap", {}, log_format=3)


def test_a_format_1_file_of_the_old_writer_reads(tmp_path: Path) -> None:
    """A fixture in the JSON of the writer before issue 21, made here message by message."""
    path = tmp_path / "old.mcap"
    tick = {
        **json.loads(json.dumps(expected_tick(make_tick(0)))),
        "plans": [1.5, "Infinity", "NaN"],
        "posterior": [0.25, 0.75, 0.0],
        "scans": [
            {"name": "front", "t": 0.0, "mount": [0.6, 0.0, 0.0], "angle_min": -1.5, "angle_increment": 0.5,
             "range_max": 8.0, "ranges": [1.0, "-Infinity", 2.0999999046325684]},
        ],
    }  # fmt: skip
    raw_mcap(
        path,
        [
            ("/episode/meta", 0, dumps({"scenario": "old", "paths": PATHS})),
            ("/radhar/tick", 0, dumps(tick)),
            ("/radhar/tick", 50_000_000, dumps({**tick, "t": 0.05, "plans": [0.1, 0.2, 0.3]})),
        ],
    )
    log = EpisodeLog.open(path)
    assert log.log_format == 1 and log.meta == {"scenario": "old", "paths": PATHS}
    first = log.ticks[0]
    assert first["plans"][:2] == [1.5, math.inf] and math.isnan(first["plans"][2])
    assert first["posterior"] == [0.25, 0.75, 0.0]
    assert first["scans"][0]["ranges"] == [1.0, -math.inf, 2.0999999046325684]
    assert log.ticks[1]["plans"] == [0.1, 0.2, 0.3]  # float64 values, exactly
    arrays = log.arrays()
    assert arrays["plans"].dtype == np.float64 and arrays["plans"][1].tolist() == [0.1, 0.2, 0.3]
    assert arrays["posterior"].tolist() == [[0.25, 0.75, 0.0], [0.25, 0.75, 0.0]]


def _packed_log(path: Path, tick_changes: dict[str, Any], meta: dict[str, Any] | None = None) -> None:
    tick = json.loads(json.dumps(expected_tick(make_tick(0))))
    good = {**tick, "plans": packed([1.0, 2.0, 3.0]), "posterior": packed([0.5, 0.5, 0.0], "<f8")}
    raw_mcap(
        path,
        [
            ("/episode/meta", 0, dumps(meta or {"radhar_log": 2, "paths": PATHS})),
            ("/radhar/tick", 0, dumps(good)),
            ("/radhar/tick", 1, dumps({**good, **tick_changes})),
        ],
    )


@pytest.mark.parametrize(
    ("change", "field", "reason"),
    [
        ({"plans": {"dtype": "<f4", "base64": "AAAA*AAA"}}, "plans.base64", "not base64"),
        ({"plans": {"dtype": "<f4", "base64": "AAAAAAA"}}, "plans.base64", "not base64"),  # bad padding
        ({"plans": packed(bytes(10))}, "plans.base64", "10 bytes, not a whole number"),
        (
            {"plans": {"dtype": "<f4", "base64": "AAAAAAAA"}},
            "plans.base64",
            r"6 bytes, not a whole number of <f4 values \(4 bytes",
        ),
        ({"plans": packed([1.0, 2.0])}, "plans", r"one entry per path of meta.paths \(3\), got 2"),
        ({"plans": {**packed([1.0, 2.0, 3.0]), "dtype": "<f2"}}, "plans.dtype", "'<f4' or '<f8'"),
        ({"plans": {"base64": ""}}, "plans.dtype", "got None"),
        ({"plans": {"dtype": "<f4", "base64": 12}}, "plans.base64", "expected a base64 string"),
        ({"plans": "AACAPw=="}, "plans", "expected a list or array"),
        ({"posterior": packed([0.5, 0.5, 0.0])}, "posterior.dtype", "expected '<f8', got '<f4'"),
        ({"posterior": packed([0.5, math.nan, 0.0], "<f8")}, "posterior[1]", "must be finite"),
        ({"posterior": packed([0.5, 0.5, 1.5], "<f8")}, "posterior[2]", "probability"),
        ({"posterior": packed([0.5, 0.5], "<f8")}, "posterior", "one entry per path"),
    ],
)
def test_a_bad_packed_field_names_the_field_and_the_message(
    tmp_path: Path, change: dict[str, Any], field: str, reason: str
) -> None:
    path = tmp_path / "bad.mcap"
    _packed_log(path, change)
    with pytest.raises(EpisodeLogError, match=reason) as info:
        EpisodeLog.open(path)
    error = info.value
    assert (error.topic, error.index, error.field) == ("/radhar/tick", 1, field)
    assert str(error).startswith(
        f"{path}: /radhar/tick message 1: fails schema radhar.Tick: field {field!r}: "
    )


def test_the_log_format_in_the_meta(tmp_path: Path) -> None:
    path = tmp_path / "f.mcap"
    for version, reason in ((3, "log format 3, but this radhar reads formats 1 to 2 .a newer radhar"),
                            (0, "log format 0"), ("2", "expected an integer")):  # fmt: skip
        _packed_log(path, {}, meta={"radhar_log": version})
        with pytest.raises(EpisodeLogError, match=reason) as info:
            EpisodeLog.open(path)
        assert (info.value.topic, info.value.field) == ("/episode/meta", "radhar_log")
    _packed_log(path, {}, meta={"radhar_log": 1, "paths": PATHS})  # packed in a format-1 file reads too
    assert EpisodeLog.open(path).log_format == 1
    with pytest.raises(EpisodeRecordError, match="set by the writer") as record:
        EpisodeLogWriter(tmp_path / "w.mcap", {"radhar_log": 2})
    assert record.value.field == "radhar_log"


def test_ticks_are_a_read_only_list_built_on_access(tmp_path: Path) -> None:
    path = tmp_path / "ro.mcap"
    write_log(path, n=4)
    log = EpisodeLog.open(path)
    ticks = log.ticks
    assert isinstance(ticks, list) and len(ticks) == 4 and bool(ticks)
    assert ticks[0] == ticks[0] and ticks[0] is not ticks[0]  # a fresh dict each time
    ticks[0]["plans"][0] = -1.0  # changes the copy, not the log
    assert ticks[0]["plans"][0] == 1.5 and log.arrays()["plans"][0, 0] == 1.5
    assert [t["t"] for t in reversed(ticks)] == [t["t"] for t in ticks][::-1]
    assert ticks[-1] in ticks and ticks.index(ticks[2]) == 2 and ticks.count(ticks[1]) == 1
    assert ticks.copy() == ticks == list(ticks) and type(ticks.copy()) is list
    for change in (
        lambda: ticks.append({}),
        lambda: ticks.pop(),
        lambda: ticks.sort(key=lambda t: t["t"]),
        lambda: ticks.__setitem__(0, {}),
        lambda: ticks.__delitem__(0),
    ):
        with pytest.raises(TypeError, match="read-only"):
            change()
    arrays = log.arrays()
    with pytest.raises(ValueError, match="read-only"):
        arrays["plans"][0, 0] = 0.0
    assert log.values("status") == [t["status"] for t in ticks] and log.values("force")[1] is None
    with pytest.raises(ValueError, match="arrays"):
        log.values("plans")
    copy = pickle.loads(pickle.dumps(log))
    assert copy.ticks == log.ticks and copy.arrays()["plans"].tobytes() == arrays["plans"].tobytes()


def test_arrays_of_plans_of_different_lengths_refuse(tmp_path: Path) -> None:
    path = tmp_path / "ragged.mcap"
    with EpisodeLogWriter(path, {}) as writer:  # no meta.paths: nothing fixes the length
        writer.write_tick(make_tick(0, plans=[1.0, 2.0]))
        writer.write_tick(make_tick(1, plans=[1.0]))
    log = EpisodeLog.open(path)
    assert log.ticks[1]["plans"] == [1.0]
    with pytest.raises(ValueError, match="plans of ticks 0 and 1 differ in length"):
        log.arrays()


def test_a_cut_packed_recording_keeps_its_arrays(long_log: Path, tmp_path: Path) -> None:
    whole = EpisodeLog.open(long_log)
    assert whole.log_format == 2
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(long_log.read_bytes()[: long_log.stat().st_size // 2])
    got = EpisodeLog.open(cut, recover=True)
    n = len(got.ticks)
    assert got.recovered is not None and 0 < n < len(whole.ticks)
    a, b = got.arrays(), whole.arrays()
    m = len(a["plans_tick"])
    assert m > 0 and a["plans_tick"].tolist() == b["plans_tick"][:m].tolist() and a["plans_tick"][-1] < n
    assert a["plans"].tobytes() == b["plans"][:m].tobytes()


def test_the_log_benchmark_prints_its_figures(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from radhar import cli

    argv = ["bench", "log", "--seconds", "0.3", "--repeats", "1", "--keep", str(tmp_path), "--json"]
    assert cli.main(argv) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["ticks"] == 30 and res["laps"] == 1 and res["paths"] == 1000 and res["machine"]["cpu"]
    assert [r["format"] for r in res["formats"]] == [1, 2]
    for r in res["formats"]:
        assert r["mb"] == (tmp_path / f"log-{r['format']}.mcap").stat().st_size / 1e6
        assert all(r[k]["median"] > 0 for k in ("write_s", "open_s", "arrays_s"))
    a, b = (EpisodeLog.open(tmp_path / f"log-{f}.mcap") for f in (1, 2))
    assert a.ticks == b.ticks and a.arrays()["plans"].tobytes() == b.arrays()["plans"].tobytes()
    assert cli.main(["bench", "log", "--seconds", "0.2", "--repeats", "1", "--format", "2"]) == 0
    assert "2 (packed)" in capsys.readouterr().out
