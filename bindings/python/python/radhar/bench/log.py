"""``radhar bench log``: size and speed of episode logs, format 1 against format 2.

Drives a calibration drive (by default ``home_tour``, the ``spastic`` driver, seed 100,
no stop on a collision; every tick's plans, as :mod:`radhar.learn` wants them) of
``--seconds`` of simulated time: the tour again and again (seeds 100, 101, ...; the
tour ends at its start) until the time is driven, the last lap cut by its time
limit, the laps' times following one another. It keeps the ticks, then for each
log format (:mod:`radhar.io.episode_log`:
1, plans and posterior as JSON arrays; 2, packed) writes them ``--repeats`` times
with :class:`~radhar.io.episode_log.EpisodeLogWriter` (the writer only, not the
simulation), opens the file as many times with
:meth:`~radhar.io.episode_log.EpisodeLog.open` and takes
:meth:`~radhar.io.episode_log.EpisodeLog.arrays` of it, and prints the file's size
[MB] and the median times [s]. The process is pinned to one core where the OS allows
(the target: a 10-minute drive learnable in 60 s on one core).

JSON (``--json``)::

    {"scenario", "driver", "seed", "laps", "seconds", "ticks", "paths", "posterior", "repeats",
     "formats": [{"format", "mb", "write_s", "open_s", "arrays_s"}, ...],
     "machine": {"cpu", "affinity"}}

with each ``*_s`` ``{"median", "min", "max"}`` [s] and ``mb`` the file's size [10^6 bytes].
"""

from __future__ import annotations

import argparse
import json
import os
import re
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import radhar
from radhar import sim
from radhar.bench import _args
from radhar.bench.collision import cpu_name
from radhar.bench.sim import _pin_one_core
from radhar.io.episode_log import LOG_FORMAT, EpisodeLog, EpisodeLogWriter

#: The formats compared, with what each holds.
FORMATS = {1: "JSON arrays", LOG_FORMAT: "packed"}
#: Laps at most, so that a scenario that ends at once cannot loop for ever.
MAX_LAPS = 1000


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Adds the benchmark's options to ``p``."""
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument(
        "--seconds", type=_args.seconds, default=60.0, help="simulated length of the drive [s] (default 60)"
    )
    p.add_argument("--repeats", type=_args.count, default=3, help="writes and opens per format (default 3)")
    p.add_argument("--scenario", default="home_tour", help="scenario name or file (default home_tour)")
    p.add_argument("--driver", default="spastic", help="driver group (default spastic)")
    p.add_argument("--seed", type=int, default=100, help="episode seed (default 100)")
    p.add_argument(
        "--posterior", action="store_true", help="recognise while driving: log each tick's posterior too"
    )
    p.add_argument(
        "--format",
        type=int,
        choices=sorted(FORMATS),
        action="append",
        help="log format to measure (repeatable; default: all)",
    )
    p.add_argument("--keep", type=Path, help="leave the written logs in this folder (log-1.mcap, log-2.mcap)")


def _scenario(name: str, seconds: float) -> radhar.Scenario:
    """The scenario with its time limit set to `seconds` [s]."""
    scen = sim.load_scenario(name)
    path = Path(sim.SCENARIO_DIR) / f"{scen.name}.yaml" if name in sim.scenario_names() else Path(name)
    text = path.read_text()
    if re.search(r"(?m)^time_limit:", text):
        text = re.sub(r"(?m)^time_limit:.*$", f"time_limit: {seconds!r}", text)
    else:
        text += f"\ntime_limit: {seconds!r}\n"
    return radhar.Scenario.parse(text, str(path), str(path.parent))


def _drive(args: argparse.Namespace, folder: Path) -> tuple[dict[str, Any], list[dict[str, Any]], int]:
    """The drive's meta (its first lap's), ticks (plans as the core's float32, ranges as
    arrays, to keep a long drive's ticks in memory) and number of laps."""
    ticks: list[dict[str, Any]] = []
    offset = 0.0  # the lap's start in the drive [s]

    def keep(record: sim.StepRecord) -> None:
        tick: dict[str, Any] = {k: v for k, v in record.items() if k != "events"}
        tick["t"] = offset + tick["t"]
        tick["plans"] = np.asarray(tick["plans"], dtype=np.float32)
        if tick.get("posterior") is not None:
            tick["posterior"] = np.asarray(tick["posterior"], dtype=np.float64)
        if tick.get("scans"):
            tick["scans"] = [
                dict(s, t=offset + s["t"], ranges=np.asarray(s["ranges"], dtype=np.float64))
                for s in tick["scans"]
            ]
        ticks.append(tick)

    drive = folder / "drive.mcap"  # run_episode logs the plans only when it logs
    meta: dict[str, Any] | None = None
    laps = 0
    while laps < MAX_LAPS and args.seconds - offset > 1e-6:
        before = len(ticks)
        sim.run_episode(
            _scenario(args.scenario, args.seconds - offset),
            driver=args.driver,
            seed=args.seed + laps,
            log=drive,
            plans_every=1,
            config={"stop_on_collision": False},
            on_tick=keep,
            recognise=bool(args.posterior),
        )
        laps += 1
        if meta is None:
            meta = EpisodeLog.open(drive).meta  # the meta run_episode writes
        if len(ticks) == before:
            break
        dt = 1.0 / float(meta.get("tick_hz") or 100.0)
        offset = ticks[-1]["t"] + dt
    drive.unlink(missing_ok=True)
    assert meta is not None
    return meta, ticks, laps


def _stats(seconds: list[float]) -> dict[str, float]:
    return {"median": float(np.median(seconds)), "min": min(seconds), "max": max(seconds)}


def _measure(args: argparse.Namespace, folder: Path) -> dict[str, Any]:
    meta, ticks, laps = _drive(args, folder)
    rows = []
    for log_format in sorted(set(args.format or FORMATS)):
        path = folder / f"log-{log_format}.mcap"
        writes, opens, arrays = [], [], []
        for _ in range(args.repeats):
            start = time.perf_counter()
            with EpisodeLogWriter(path, meta, log_format=log_format) as writer:
                for tick in ticks:
                    writer.write_tick(tick)
            writes.append(time.perf_counter() - start)
        for _ in range(args.repeats):
            start = time.perf_counter()
            log = EpisodeLog.open(path)
            opens.append(time.perf_counter() - start)
            start = time.perf_counter()
            log.arrays()
            arrays.append(time.perf_counter() - start)
            del log
        rows.append(
            {
                "format": log_format,
                "mb": path.stat().st_size / 1e6,
                "write_s": _stats(writes),
                "open_s": _stats(opens),
                "arrays_s": _stats(arrays),
            }
        )
    return {
        "scenario": args.scenario,
        "driver": args.driver,
        "seed": args.seed,
        "laps": laps,
        "seconds": float(ticks[-1]["t"]) if ticks else 0.0,
        "ticks": len(ticks),
        "paths": len(meta.get("paths") or []),
        "posterior": bool(args.posterior),
        "repeats": args.repeats,
        "formats": rows,
    }


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Runs the benchmark; returns the results dict."""
    pinned, before = _pin_one_core()
    try:
        if args.keep is not None:
            args.keep.mkdir(parents=True, exist_ok=True)
            res = _measure(args, args.keep)
        else:
            with tempfile.TemporaryDirectory(prefix="radhar-bench-log-") as tmp:
                res = _measure(args, Path(tmp))
    finally:
        if before is not None:
            os.sched_setaffinity(0, before)
    res["machine"] = {"cpu": cpu_name(), "affinity": pinned}
    return res


def report(res: dict[str, Any]) -> str:
    """The results as a table, one row per format and a row of their ratios."""
    lines = [f"{'format':<16} {'MB':>8} {'write s':>9} {'open s':>9} {'arrays() s':>11}"]
    for r in res["formats"]:
        name = f"{r['format']} ({FORMATS.get(r['format'], '?')})"
        lines.append(
            f"{name:<16} {r['mb']:>8.2f} {r['write_s']['median']:>9.3f} {r['open_s']['median']:>9.3f} "
            f"{r['arrays_s']['median']:>11.4f}"
        )
    if len(res["formats"]) == 2:
        a, b = res["formats"]
        lines.append(
            f"{'1 / 2':<16} {a['mb'] / b['mb']:>7.2f}x {a['write_s']['median'] / b['write_s']['median']:>8.2f}x "
            f"{a['open_s']['median'] / b['open_s']['median']:>8.2f}x"
        )
    lines.append(
        f"(a calibration drive: {res['scenario']}, driver {res['driver']}, seed {res['seed']}, "
        f"{res['laps']} lap{'s' if res['laps'] != 1 else ''}, {res['seconds']:.1f} s simulated, {res['ticks']} ticks with {res['paths']} plans each"
        f"{' and a posterior' if res['posterior'] else ''}; medians of {res['repeats']}; "
        f"cpu {res['machine']['cpu']}; {res['machine']['affinity']})"
    )
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    """Entry point of ``radhar bench log``."""
    res = run(args)
    print(json.dumps(res) if args.json else report(res))
    return 0
