"""``radhar bench tick``: one full decision tick of the assistance.

Each tick, on the scans of a running episode (the corridor with people and the
elevator, by default; the expert driver model at the joystick): one cycle of the
assistance pipeline the episode itself runs (the core's ``Assistance::update``, with
the episode's settings and every component on): the local grid from the 3 scanners'
latest scans and the memory of older ones, the people's timed cells, the collision
check of the paper's 1000 paths, the plan filter's update, plan assistance's blend,
the safety limiter with its deflection, the haptic guidance force and the
visual-guidance screen. The simulator's own work between
ticks (ray casting, people) is not timed. Target: ≤ 1 ms at the 99th percentile on
one core, so that the whole assistance fits inside a 1 kHz haptic loop. The process
is pinned to one core where the OS allows.

Every kernel path this CPU runs is timed in turn (``radhar.kernels()``, or
``--kernel``), the active one restored afterwards.

JSON (``--json``)::

    {"tick_us": {"median", "p99", "max"}, "paths", "scanners", "kernel",
     "scenarios": [{"name", "tick_us": {"median", "p99", "max"}, "ticks"}, ...],
     "per_kernel": [{"kernel", "tick_us", "scenarios"}, ...],
     "machine": {...}}

The top-level ``tick_us`` pools every scenario's ticks on the path ``kernel`` (the
active one, or the first timed); ``per_kernel`` has every path's.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import radhar
from radhar import sim
from radhar.bench import _args
from radhar.bench.collision import cpu_name
from radhar.bench.sim import _pin_one_core
from radhar.io.outputs import check_folder

DEFAULT_SCENARIOS = ("corridor", "elevator")
#: Target at the 99th percentile [µs].
TARGET_P99_US = 1000.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Adds the benchmark's options to ``p``."""
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--out", type=Path, help="also write tick.json into this folder")
    p.add_argument("--force", action="store_true", help="overwrite results already in --out")
    p.add_argument("--scenario", action="append", help="scenario name or file (repeatable)")
    p.add_argument("--ticks", type=_args.count, default=5000, help="timed ticks per scenario (default 5000)")
    p.add_argument(
        "--kernel",
        action="append",
        help="kernel path to time (repeatable; default: every path this CPU runs)",
    )


def _stats(us: np.ndarray) -> dict[str, float]:
    return {"median": float(np.median(us)), "p99": float(np.percentile(us, 99)), "max": float(us.max())}


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Runs the benchmark; returns the results dict."""
    if args.ticks < 100:
        raise ValueError("--ticks must be at least 100")
    active = radhar.kernel()
    names = getattr(args, "kernel", None) or radhar.kernels()
    pinned, before = _pin_one_core()
    try:
        table = sim.default_table()
        per_kernel = []
        scanners = 0
        for k in names:
            radhar.set_kernel(k)
            rows, pooled = [], []
            for name in args.scenario or DEFAULT_SCENARIOS:
                scen = sim.load_scenario(name)
                ep = sim.make_episode(scen, table=table)
                ep.time_decision_ticks(200)  # warm caches and allocations
                us = np.asarray(ep.time_decision_ticks(args.ticks))
                scanners = len(json.loads(ep.config())["scanners"])
                rows.append({"name": scen.name, "tick_us": _stats(us), "ticks": len(us)})
                pooled.append(us)
            per_kernel.append({"kernel": k, "tick_us": _stats(np.concatenate(pooled)), "scenarios": rows})
    finally:
        radhar.set_kernel(active)
        if before is not None:
            os.sched_setaffinity(0, before)
    main = next((r for r in per_kernel if r["kernel"] == active), per_kernel[0])
    return {
        "tick_us": main["tick_us"],
        "paths": len(table),
        "scanners": scanners,
        "scenarios": main["scenarios"],
        "kernel": main["kernel"],
        "per_kernel": per_kernel,
        "machine": {"cpu": cpu_name(), "affinity": pinned},
    }


def report(res: dict[str, Any]) -> str:
    """The results as a table, one block per kernel path."""
    lines = [f"{'scenario':<12} {'path':>8} {'ticks':>6} {'median µs':>10} {'p99 µs':>8} {'max µs':>8}"]
    for pk in res.get("per_kernel") or [res]:
        k = pk.get("kernel", "?")
        for r in pk["scenarios"] + [{"name": "all", "tick_us": pk["tick_us"], "ticks": None}]:
            t = r["tick_us"]
            n = "" if r["ticks"] is None else r["ticks"]
            lines.append(
                f"{r['name']:<12} {k:>8} {n:>6} {t['median']:>10.1f} {t['p99']:>8.1f} {t['max']:>8.1f}"
            )
    lines.append(
        f"(one decision tick: local grid from {res['scanners']} scans, {res['paths']} paths checked, "
        f"recognition, safety limiter, haptic force; target p99 ≤ {TARGET_P99_US:.0f} µs; "
        f"cpu {res['machine']['cpu']}; {res['machine']['affinity']}; --kernel picks the paths)"
    )
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    """Entry point of ``radhar bench tick``."""
    if args.out is not None:  # before the work, not after it
        check_folder(args.out, ("tick.json",), force=args.force)
    res = run(args)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "tick.json").write_text(json.dumps(res, indent=2))
    if args.json:
        print(json.dumps(res))
    else:
        print(report(res))
    return 0
