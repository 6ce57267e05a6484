"""``radhar bench sim``: how much faster than real time the simulator runs.

Each scenario (the paper's elevator and the corridor with people, by default) runs
with the default chair: 3 laser scanners (Hokuyo URG-04LX figures, 682 beams at 10 Hz
each), the local grid rebuilt from the scans every tick and the collision check of
the paper's 1000 paths every tick, the expert driver model deciding at 10 Hz, the
people walking, contacts and clearance of the true footprint. It is stepped in the
core, one thread, with no Python per tick; an episode that ends restarts. The figure
is simulated seconds per wall-clock second (the real-time factor), the median of
``--repeats`` runs; the process is pinned to one core where the OS allows. As many
more runs, with the core's phase timers on (``Episode.set_profiling``), split a tick
into its phases (medians): the scanners, the local grid, the query, the driver and
the shared control, and the motion (chair, people, contacts, metrics).

JSON (``--json``)::

    {"scenarios": [{"name", "kernel", "tick_hz", "paths", "scanners", "realtime_factor",
                    "realtime_factor_runs", "tick_us",
                    "split_us": {"scanners", "local_grid", "query",
                                 "driver_and_control", "motion"}}, ...],
     "kernels": [...], "machine": {...}}

One row per scenario and kernel path (``radhar.kernels()``, or ``--kernel``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
from pathlib import Path
from typing import Any

from radhar import sim
from radhar.bench import _args
from radhar.io.outputs import check_folder

DEFAULT_SCENARIOS = ("elevator", "corridor")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Adds the benchmark's options to ``p``."""
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--out", type=Path, help="also write sim.json into this folder")
    p.add_argument("--force", action="store_true", help="overwrite results already in --out")
    p.add_argument("--scenario", action="append", help="scenario name or file (repeatable)")
    p.add_argument(
        "--seconds", type=_args.seconds, default=60.0, help="simulated seconds per run (default 60)"
    )
    p.add_argument("--repeats", type=_args.count, default=5, help="runs per scenario (default 5)")
    p.add_argument("--tick-hz", type=_args.positive, default=100.0, help="control tick (default 100 Hz)")
    p.add_argument(
        "--kernel",
        action="append",
        help="kernel path to time (repeatable; default: every path this CPU runs)",
    )


def _pin_one_core() -> tuple[str, set[int] | None]:
    """Pins this process to one CPU; returns what was done and the CPUs to restore."""
    if hasattr(os, "sched_setaffinity"):
        before = set(os.sched_getaffinity(0))
        cpu = max(before)
        os.sched_setaffinity(0, {cpu})
        return f"pinned to CPU {cpu}", before
    return "not pinned", None


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Runs the benchmark; returns the results dict."""
    if args.seconds <= 0 or args.repeats < 1 or args.tick_hz <= 0:
        raise ValueError("--seconds and --tick-hz must be positive, --repeats at least 1")
    pinned, before = _pin_one_core()
    try:
        return _measure(args, pinned)
    finally:
        if before is not None:
            os.sched_setaffinity(0, before)  # the caller's CPUs back (main() runs in-process)


def _measure(args: argparse.Namespace, pinned: str) -> dict[str, Any]:
    """Every scenario on every kernel path this CPU runs (``--kernel`` picks some),
    the active path restored afterwards."""
    import radhar

    table = sim.default_table()
    active = radhar.kernel()
    names = args.kernel or radhar.kernels()
    out = []
    try:
        for name in args.scenario or DEFAULT_SCENARIOS:
            for k in names:
                radhar.set_kernel(k)
                row = _measure_one(args, table, name)
                row["kernel"] = k
                out.append(row)
    finally:
        radhar.set_kernel(active)
    return {
        "scenarios": out,
        "kernels": names,
        "machine": {"cpu": _cpu_name(), "affinity": pinned},
    }


def _cpu_name() -> str:
    from radhar.bench.collision import cpu_name

    return cpu_name()


def _measure_one(args: argparse.Namespace, table: Any, name: str) -> dict[str, Any]:
    """One scenario on the active kernel path."""
    scen = sim.load_scenario(name)
    config = {"tick_hz": args.tick_hz}
    ep = sim.make_episode(scen, config=config, table=table)
    ep.time_run(min(5.0, args.seconds))  # warm caches and allocations
    factors = []
    for _ in range(args.repeats):
        ep = sim.make_episode(scen, config=config, table=table)
        simulated, wall = ep.time_run(args.seconds)
        factors.append(simulated / wall)
    n_scanners = len(json.loads(ep.config())["scanners"])
    # The split from runs of its own, so that the timers stay out of the factor.
    splits = []
    for _ in range(args.repeats):
        ep = sim.make_episode(scen, config=config, table=table)
        ep.set_profiling(True)
        ep.time_run(args.seconds)
        times = ep.phase_times()
        assert times is not None, "profiling was switched on"
        ticks = max(int(times.pop("ticks")), 1)
        splits.append({k: v / ticks * 1e6 for k, v in times.items()})
    split = {k: statistics.median(r[k] for r in splits) for k in splits[0]}
    median = statistics.median(factors)
    return {
        "name": scen.name,
        "tick_hz": args.tick_hz,
        "paths": len(table),
        "scanners": n_scanners,
        "realtime_factor": median,
        "realtime_factor_runs": factors,
        "tick_us": 1e6 / (median * args.tick_hz),
        "split_us": split,
    }


def report(res: dict[str, Any]) -> str:
    """The results as a table."""
    lines = [
        f"cpu {res['machine']['cpu']}; kernel paths {', '.join(res.get('kernels', []))}",
        f"{'scenario':<12} {'path':>8} {'tick':>7} {'paths':>6} {'scanners':>8} {'× real time':>12} {'µs/tick':>9}",
    ]
    for s in res["scenarios"]:
        lines.append(
            f"{s['name']:<12} {s.get('kernel', '?'):>8} {s['tick_hz']:>5.0f}Hz {s['paths']:>6} {s['scanners']:>8} "
            f"{s['realtime_factor']:>12.0f} {s['tick_us']:>9.1f}"
        )
    lines.append(f"(median of runs, one thread, {res['machine']['affinity']})")
    lines.append("")
    phases = list(res["scenarios"][0]["split_us"]) if res["scenarios"] else []
    lines.append(f"{'µs per tick':<12} {'path':>8} " + " ".join(f"{p:>18}" for p in phases))
    for s in res["scenarios"]:
        lines.append(
            f"{s['name']:<12} {s.get('kernel', '?'):>8} "
            + " ".join(f"{s['split_us'][p]:>18.1f}" for p in phases)
        )
    lines.append("(medians of as many more runs, with the phase timers on)")
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    """Entry point of ``radhar bench sim``."""
    if args.out is not None:  # before the work, not after it
        check_folder(args.out, ("sim.json",), force=args.force)
    res = run(args)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "sim.json").write_text(json.dumps(res, indent=2))
    if args.json:
        print(json.dumps(res))
    else:
        print(report(res))
    return 0
