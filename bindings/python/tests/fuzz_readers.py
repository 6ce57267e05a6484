"""Malformed inputs for each of radhar's readers, generated from a seed, and the check
that each reader refuses them cleanly (issue 20).

``python fuzz_readers.py READER CASES SEED DIR`` writes a valid file of READER's format
into DIR, then CASES inputs made from it by 1 to 3 seeded mutations each (truncation,
byte flips, spans deleted, duplicated or replaced by junk, numbers made huge, NaN,
infinite or of the wrong type, nesting thousands deep, YAML aliases that expand
exponentially, lines dropped, repeated or swapped, fields overwritten in binary
headers, ...), and reads each with the reader. An input passes when the reader returns,
or raises one of its documented error types with a message that names the input (the
file's name; a web message has none, so its reason must be non-empty); a panic of the
core, any other exception (a traceback for the user) or a MemoryError fails it. The
process runs under an address-space limit (:data:`MEMORY_LIMIT`).

It prints ``start K`` before input K (so that a caller can tell which input hung) and,
at the end, one JSON line: counts, seconds, the slowest input and the failures (each
with the input's index and its mutations, enough to make it again with the same seed).
``test_fuzz.py`` runs it; ``make test-fuzz`` with 10,000 inputs per reader.
"""

from __future__ import annotations

import json
import os
import random
import resource
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: Address space of the process [bytes]: a reader that allocates without bound fails.
MEMORY_LIMIT = 4 << 30
#: Largest generated input [bytes].
MAX_INPUT = 1 << 20

NUMBERS = ["1e309", "-1e309", "nan", "NaN", ".nan", ".inf", "-.inf", "inf", "Infinity", "1e308", "-0",
           "99999999999999999999999999999", "0", "-1", "1e-320", "0x10", "4294967296", "-9223372036854775809"]  # fmt: skip
WRONG = ['"text"', "[]", "{}", "true", "null", "~", "[1, 2]", '{"a": 1}', "''"]


# ------------------------------------------------------------------------ mutations


def _numbers(text: str) -> list[tuple[int, int]]:
    import re

    return [m.span() for m in re.finditer(r"-?\d+(\.\d+)?([eE][-+]?\d+)?", text)]


def mutate_text(rng: random.Random, text: str, yaml: bool) -> tuple[str, list[str]]:
    """1 to 3 mutations of `text`; returns the result and their names."""
    done = []
    for _ in range(rng.randint(1, 3)):
        kind = rng.choice(
            ["truncate", "delete", "duplicate", "junk", "number", "wrong_type", "nest", "drop_line",
             "repeat_line", "swap_lines", "flip"] + (["alias_bomb", "alias", "tag"] if yaml else [])
        )  # fmt: skip
        n = len(text)
        a = rng.randrange(n + 1)
        b = min(n, a + rng.randint(1, 200))
        lines = text.split("\n")
        if kind == "truncate":
            text = text[:a]
        elif kind == "delete":
            text = text[:a] + text[b:]
        elif kind == "duplicate":
            text = text[:b] + text[a:b] + text[b:]
        elif kind == "junk":
            junk = "".join(
                chr(rng.choice([rng.randrange(32, 127), rng.randrange(0, 0x3000)]))
                for _ in range(rng.randint(1, 20))
            )
            text = text[:a] + junk + text[a:]
        elif kind in ("number", "wrong_type"):
            spans = _numbers(text)
            if spans:
                s, e = rng.choice(spans)
                text = text[:s] + rng.choice(NUMBERS if kind == "number" else WRONG) + text[e:]
        elif kind == "nest":
            depth = rng.choice([65, 100, 1000, 5000, 50000])
            o, c = rng.choice(
                [("[", "]"), ("{", "}"), ("[", ""), ("- ", "")]
                if yaml
                else [("[", "]"), ("{", "}"), ("[", "")]
            )
            text = text[:a] + o * depth + c * depth + text[a:]
        elif kind == "drop_line" and len(lines) > 1:
            del lines[rng.randrange(len(lines))]
            text = "\n".join(lines)
        elif kind == "repeat_line":
            k = rng.randrange(len(lines))
            lines[k:k] = [lines[k]] * rng.choice([2, 10, 1000])
            text = "\n".join(lines)
        elif kind == "swap_lines" and len(lines) > 1:
            i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
            text = "\n".join(lines)
        elif kind == "flip":
            data = bytearray(text.encode("utf-8", "surrogateescape"))
            for _ in range(rng.randint(1, 8)):
                if data:
                    data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
            text = data.decode("utf-8", "surrogateescape")
        elif kind == "alias_bomb":
            bomb = "bomb0: &a0 [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
                f"bomb{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 10) + "]\n" for k in range(1, 10)
            )
            text = bomb + text if rng.random() < 0.5 else text + "\n" + bomb
        elif kind == "alias":
            text = text[:a] + rng.choice(["*nowhere", "&x", "&x [1]\n*x", "<<: *x"]) + text[a:]
        elif kind == "tag":
            text = (
                text[:a]
                + rng.choice(["!!python/object:os.system ", "!!binary ", "!!float ", "!custom "])
                + text[a:]
            )
        done.append(kind)
        text = text[:MAX_INPUT]
    return text, done


def mutate_bytes(rng: random.Random, data: bytes, header: int = 64) -> tuple[bytes, list[str]]:
    """1 to 3 byte-level mutations of `data` (fields of its first `header` bytes more often)."""
    out = bytearray(data)
    done = []
    for _ in range(rng.randint(1, 3)):
        kind = rng.choice(["truncate", "flip", "delete", "duplicate", "junk", "field", "field", "zero_span"])
        n = len(out)
        a = rng.randrange(n + 1)
        b = min(n, a + rng.randint(1, 4096))
        if kind == "truncate":
            del out[a:]
        elif kind == "flip":
            for _ in range(rng.randint(1, 8)):
                if out:
                    out[rng.randrange(len(out))] ^= 1 << rng.randrange(8)
        elif kind == "delete":
            del out[a:b]
        elif kind == "duplicate":
            out[b:b] = out[a:b]
        elif kind == "junk":
            out[a:a] = rng.randbytes(rng.randint(1, 64))
        elif kind == "field" and n >= 8:  # a length or offset made huge, zero or random
            at = rng.randrange(min(header, n - 7)) if rng.random() < 0.7 else rng.randrange(n - 7)
            width = rng.choice([1, 2, 4, 8])
            value = rng.choice(
                [b"\xff" * width, b"\0" * width, rng.randbytes(width), b"\x7f" + b"\xff" * (width - 1)]
            )
            out[at : at + width] = value
        elif kind == "zero_span":
            out[a:b] = bytes(b - a)
        done.append(kind)
    return bytes(out[:MAX_INPUT]), done


# ------------------------------------------------------------------------ readers


class Reader:
    """A format: how to make its valid seed files, mutate one, and read one."""

    def __init__(
        self,
        make: Callable[[Path], dict[str, bytes]],
        mutate: Callable[[random.Random, dict[str, bytes]], tuple[dict[str, bytes], list[str]]],
        read: Callable[[Path, dict[str, Path]], Any],
        errors: Callable[[], tuple[type[BaseException], ...]],
        main: str,
    ) -> None:
        self.make, self.mutate, self.read, self.errors, self.main = make, mutate, read, errors, main


def _text_mutator(
    name: str, yaml: bool
) -> Callable[[random.Random, dict[str, bytes]], tuple[dict[str, bytes], list[str]]]:
    def mutate(rng: random.Random, files: dict[str, bytes]) -> tuple[dict[str, bytes], list[str]]:
        text, done = mutate_text(rng, files[name].decode("utf-8"), yaml)
        return {**files, name: text.encode("utf-8", "surrogateescape")}, done

    return mutate


def _make_paths(d: Path) -> dict[str, bytes]:
    rows = "".join(f"{0.1 * k:.2f},{0.3 - 0.05 * k:.3f},{1.5 + 0.1 * k:.1f}\n" for k in range(12))
    return {"paths.csv": ("v,omega,horizon\n" + rows).encode()}


def _make_footprint(d: Path) -> dict[str, bytes]:
    import radhar

    polys = [p.tolist() for p in radhar.Footprint.wheelchair_arm_out_left().polygons]
    return {"footprint.json": json.dumps({"polygons": polys}, indent=1).encode()}


def _make_map(d: Path) -> dict[str, bytes]:
    w = h = 40
    pixels = bytearray([254] * (w * h))
    for k in range(w):
        pixels[k] = pixels[(h - 1) * w + k] = 0
        pixels[k * w] = 205  # unknown
    return {
        "map.yaml": b"image: map.pgm\nresolution: 0.05\norigin: [-1.0, -1.0, 0.0]\nnegate: 0\n"
        b"occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n",
        "map.pgm": b"P5\n# a comment\n%d %d\n255\n" % (w, h) + bytes(pixels),
    }


def _mutate_map(rng: random.Random, files: dict[str, bytes]) -> tuple[dict[str, bytes], list[str]]:
    if rng.random() < 0.5:
        return _text_mutator("map.yaml", True)(rng, files)
    if rng.random() < 0.3:  # the PGM header as text: sizes and maxval
        head, _, body = files["map.pgm"].partition(b"255\n")
        text, done = mutate_text(rng, head.decode() + "255\n", False)
        return {**files, "map.pgm": text.encode("utf-8", "surrogateescape") + body}, [
            "pgm header: " + "+".join(done)
        ]
    data, done = mutate_bytes(rng, files["map.pgm"], header=24)
    return {**files, "map.pgm": data}, ["pgm: " + "+".join(done)]


def _make_scenario(d: Path) -> dict[str, bytes]:
    from radhar import sim

    return {"scenario.yaml": (sim.SCENARIO_DIR / "doorway.yaml").read_bytes().replace(
        b"time_limit: 45", b"time_limit: 45\npeople:\n  - {name: walker, waypoints: [[5.0, 1.0], [5.0, -1.0]], speed: 0.8}\n"
    )}  # fmt: skip


def _make_suite(d: Path) -> dict[str, bytes]:
    from radhar.bench.suite import SUITE_DIR

    return {"suite.yaml": (SUITE_DIR / "quick.yaml").read_bytes()}


def _tick(k: int) -> dict[str, Any]:
    x = 0.01 * k
    return {"t": 0.1 * k, "pose": [x, 0.0, 0.0], "odom": [x, 0.0, 0.0], "velocity": [0.5, 0.0],
            "joystick": [0.5, 0.0], "user_command": [0.5, 0.0], "command": [0.5, 0.0], "intended_plan": -1,
            "status": "running", "posture": "upright", "people": [[1.0, 2.0, 0.1, 0.0]],
            "plans": [1.0, 2.0, 0.5], "posterior": [0.2, 0.5, 0.3]}  # fmt: skip


def _make_log(d: Path) -> dict[str, bytes]:
    from radhar.io.episode_log import EpisodeLogWriter

    path = d / "seed-log.mcap"
    meta = {
        "scenario": "corridor",
        "seed": 3,
        "tick_hz": 10.0,
        "paths": [[0.5, 0.0, 2.0], [0.5, 0.2, 2.0], [0.3, -0.2, 2.0]],
    }
    with EpisodeLogWriter(path, meta) as w:
        for k in range(30):
            w.write_tick(_tick(k))
        w.write_event({"t": 1.0, "kind": "contact", "x": 0.1, "y": 0.0, "speed": 0.5, "detail": "world"})
    return {"log.mcap": path.read_bytes()}


def _mutate_log(rng: random.Random, files: dict[str, bytes]) -> tuple[dict[str, bytes], list[str]]:
    if rng.random() < 0.5:
        data, done = mutate_bytes(rng, files["log.mcap"], header=128)
        return {**files, "log.mcap": data}, done
    # A well-formed MCAP file whose JSON messages are mutated.
    import io

    from mcap.writer import Writer

    meta = json.dumps(
        {
            "scenario": "corridor",
            "seed": 3,
            "tick_hz": 10.0,
            "paths": [[0.5, 0.0, 2.0], [0.5, 0.2, 2.0], [0.3, -0.2, 2.0]],
        }
    )
    ticks = [_tick(k) for k in range(5)]
    if rng.random() < 0.5:  # format 2 (issue 21): plans and posterior packed
        import base64

        import numpy as np

        meta = json.dumps({"radhar_log": 2, **json.loads(meta)})
        for t in ticks:
            for key, dtype in (("plans", "<f4"), ("posterior", "<f8")):
                data = base64.b64encode(np.asarray(t[key], dtype).tobytes()).decode()
                t[key] = {"dtype": dtype, "base64": data}
    messages = [("/episode/meta", meta)] + [("/radhar/tick", json.dumps(t)) for t in ticks]
    k = rng.randrange(len(messages))
    text, done = mutate_text(rng, messages[k][1], False)
    messages[k] = (messages[k][0], text)
    buf = io.BytesIO()
    writer = Writer(buf)
    writer.start()
    channels: dict[str, int] = {}
    for ns, (topic, body) in enumerate(messages):
        if topic not in channels:
            channels[topic] = writer.register_channel(
                topic, "json", writer.register_schema("x", "jsonschema", b"{}")
            )
        writer.add_message(channels[topic], ns, body.encode("utf-8", "surrogateescape"), ns)
    writer.finish()
    return {**files, "log.mcap": buf.getvalue()}, [f"message {k}: " + "+".join(done)]


def _make_table(d: Path) -> dict[str, bytes]:
    import numpy as np
    import radhar

    paths = radhar.PathSet(np.array([[0.5, 0.0, 2.0], [0.5, 0.4, 2.0], [0.4, -0.4, 2.0], [-0.2, 0.0, 1.0]]))
    table = radhar.CollisionTable.build(
        paths, radhar.Footprint.wheelchair(), radhar.GridSpec.centred(0.1, 4.0, 3.0)
    )
    table.save(d / "seed-table.bin")
    return {"table.bin": (d / "seed-table.bin").read_bytes()}


def _mutate_binary(
    name: str, header: int
) -> Callable[[random.Random, dict[str, bytes]], tuple[dict[str, bytes], list[str]]]:
    def mutate(rng: random.Random, files: dict[str, bytes]) -> tuple[dict[str, bytes], list[str]]:
        data, done = mutate_bytes(rng, files[name], header)
        return {**files, name: data}, done

    return mutate


def _make_message(d: Path) -> dict[str, bytes]:
    msgs = [{"type": "joystick", "forward": 0.5, "turn": -0.25}, {"type": "policy", "policy": "haptic+safety_limiter"},
            {"type": "scenario", "scenario": "corridor"}, {"type": "record", "on": True},
            {"type": "replay", "log": "a.mcap", "speed": 2}, {"type": "replay_control", "action": "play", "speed": 1},
            {"type": "ping", "id": 7}, {"type": "reset"}, {"type": "drive"}]  # fmt: skip
    return {f"m{k}": json.dumps(m).encode() for k, m in enumerate(msgs)}


def _mutate_message(rng: random.Random, files: dict[str, bytes]) -> tuple[dict[str, bytes], list[str]]:
    name = rng.choice(sorted(files))
    text, done = mutate_text(rng, files[name].decode(), False)
    return {"message": text.encode("utf-8", "surrogateescape")}, [name + ": " + "+".join(done)]


def _read_message(d: Path, files: dict[str, Path]) -> Any:
    from radhar.web.protocol import parse_message

    text = files["message"].read_bytes().decode("utf-8", "surrogateescape")
    return parse_message(text, scenarios=["corridor"], logs=["a.mcap"])


def _read_log(d: Path, files: dict[str, Path]) -> Any:
    from radhar.io.episode_log import EpisodeLog

    try:
        return EpisodeLog.open(files["log.mcap"])
    except OSError:
        return EpisodeLog.open(files["log.mcap"], recover=True)  # what the page and the CLI do


def _errors_input() -> tuple[type[BaseException], ...]:
    from radhar.io import InputError

    return (InputError,)


def _errors_footprint() -> tuple[type[BaseException], ...]:
    import radhar
    from radhar.io import InputError

    return (InputError, radhar.GeometryError)


def _errors_map() -> tuple[type[BaseException], ...]:
    import radhar

    return (radhar.MapError,)


def _errors_scenario() -> tuple[type[BaseException], ...]:
    import radhar

    return (radhar.ScenarioError,)


def _errors_suite() -> tuple[type[BaseException], ...]:
    from radhar.bench.suite import SuiteError

    return (SuiteError,)


def _errors_log() -> tuple[type[BaseException], ...]:
    from radhar.io.episode_log import EpisodeLogError

    return (EpisodeLogError,)


def _errors_table() -> tuple[type[BaseException], ...]:
    import radhar

    return (radhar.TableFileError,)


def _errors_message() -> tuple[type[BaseException], ...]:
    from radhar.web.protocol import MessageError

    return (MessageError,)


def _read_paths(d: Path, f: dict[str, Path]) -> Any:
    import radhar
    from radhar.io.tables import read_paths_csv

    return radhar.PathSet(read_paths_csv(f["paths.csv"]))


def _read_footprint(d: Path, f: dict[str, Path]) -> Any:
    from radhar.io.footprint import load_footprint

    return load_footprint(f["footprint.json"])


def _read_map(d: Path, f: dict[str, Path]) -> Any:
    import radhar

    return radhar.OccupancyMap.load(f["map.yaml"])


def _read_scenario(d: Path, f: dict[str, Path]) -> Any:
    import radhar

    return radhar.Scenario.load(f["scenario.yaml"])


def _read_suite(d: Path, f: dict[str, Path]) -> Any:
    from radhar.bench.suite import load_suite

    return load_suite(f["suite.yaml"])


def _read_table(d: Path, f: dict[str, Path]) -> Any:
    import radhar

    return radhar.CollisionTable.load(f["table.bin"])


READERS: dict[str, Reader] = {
    "paths_csv": Reader(_make_paths, _text_mutator("paths.csv", False), _read_paths, _errors_input, "paths.csv"),
    "footprint_json": Reader(_make_footprint, _text_mutator("footprint.json", False), _read_footprint, _errors_footprint, "footprint.json"),
    "map": Reader(_make_map, _mutate_map, _read_map, _errors_map, "map.yaml"),
    "scenario_yaml": Reader(_make_scenario, _text_mutator("scenario.yaml", True), _read_scenario, _errors_scenario, "scenario.yaml"),
    "suite_yaml": Reader(_make_suite, _text_mutator("suite.yaml", True), _read_suite, _errors_suite, "suite.yaml"),
    "episode_log": Reader(_make_log, _mutate_log, _read_log, _errors_log, "log.mcap"),
    "table_file": Reader(_make_table, _mutate_binary("table.bin", 96), _read_table, _errors_table, "table.bin"),
    "web_message": Reader(_make_message, _mutate_message, _read_message, _errors_message, ""),
}  # fmt: skip


# ------------------------------------------------------------------------ the run


def run(reader: str, cases: int, seed: int, folder: Path) -> dict[str, Any]:
    """Feeds `cases` inputs to `reader`; returns the summary (see the module doc)."""
    spec = READERS[reader]
    errors = spec.errors()
    seeds = spec.make(folder)
    # The file names carry the input's index: a message must name this input, not another.
    outcomes: dict[str, int] = {}
    failures: list[dict[str, Any]] = []
    slowest = (0.0, -1)
    start = time.perf_counter()
    for k in range(cases):
        rng = random.Random(f"{seed}:{reader}:{k}")
        files, done = spec.mutate(rng, dict(seeds))
        sub = folder / f"in-{k % 4}"
        sub.mkdir(exist_ok=True)
        paths = {}
        for name, data in files.items():
            target = sub / (f"case{k}-{name}" if name == spec.main else name)
            if name == spec.main and name == "map.yaml":
                target = sub / f"case{k}-map.yaml"
            target.write_bytes(data)
            paths[name] = target
        print(f"start {k}", flush=True)
        t0 = time.perf_counter()
        outcome = "ok"
        try:
            spec.read(sub, paths)
        except errors as e:
            outcome = type(e).__name__
            text = str(e)
            named = [p.name for p in paths.values()] if spec.main else [""]
            if not any(name in text for name in named) or not text.strip():
                failures.append(
                    {
                        "case": k,
                        "mutations": done,
                        "why": "the message does not name the input",
                        "error": text[:300],
                    }
                )
        except BaseException as e:  # noqa: BLE001 - a panic (PanicException), a traceback, MemoryError: each a failure
            outcome = "FAIL " + type(e).__name__
            failures.append(
                {
                    "case": k,
                    "mutations": done,
                    "why": f"{type(e).__module__}.{type(e).__name__}",
                    "error": str(e)[:300],
                }
            )
        dt = time.perf_counter() - t0
        slowest = max(slowest, (dt, k))
        outcomes[outcome] = outcomes.get(outcome, 0) + 1
        for p in paths.values():
            p.unlink()
    return {
        "reader": reader,
        "cases": cases,
        "seed": seed,
        "seconds": round(time.perf_counter() - start, 2),
        "slowest_s": round(slowest[0], 4),
        "slowest_case": slowest[1],
        "max_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "outcomes": outcomes,
        "failures": failures[:20],
        "failed": len(failures),
    }


def main(argv: list[str]) -> int:
    reader, cases, seed, folder = argv[0], int(argv[1]), int(argv[2]), Path(argv[3])
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    folder.mkdir(parents=True, exist_ok=True)
    summary = run(reader, cases, seed, folder)
    print(json.dumps(summary), flush=True)
    return 0


if __name__ == "__main__":
    os.environ.setdefault("RAYON_NUM_THREADS", "1")
    sys.exit(main(sys.argv[1:]))
