"""``radhar bench [suite]``: its options (:func:`add_arguments`) and its entry point
(:func:`main`).
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import time
from pathlib import Path
from typing import Any

from radhar import sim
from radhar.bench.suite.jobs import expand
from radhar.bench.suite.printing import print_tables
from radhar.bench.suite.results import run_suite, write_results
from radhar.bench.suite.schema import DEFAULT_EPISODE_TIMEOUT, SuiteError, load_suite, on_chair, suite_names
from radhar.io.outputs import check_folder


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Adds the suite's options to ``p`` (``radhar bench [suite] ...``)."""
    p.description = (
        "Run a benchmark suite of navigation assistance (scenarios × drivers × policies × seeds, "
        "and the paper's elevator experiment) and write suite.json, suite.csv and report.html."
    )
    p.add_argument(
        "--suite",
        help=f"built-in suite ({', '.join(suite_names())}) or a suite YAML file (default: default)",
    )
    p.add_argument("--out", type=Path, help="results folder (default bench-results)")
    p.add_argument(
        "--chair",
        metavar="NAME",
        help=f"run the suite on the chair preset NAME ({', '.join(sim.CHAIR_PRESETS)}) in place of every "
        "chair its configuration, policies or scenarios name; a --resume keeps the chair its run began on",
    )
    p.add_argument(
        "--resume",
        type=Path,
        metavar="DIR",
        help="finish the suite whose results folder DIR is (cut by Ctrl-C, SIGTERM, SIGKILL): run only "
        "the episodes its journal, DIR/episodes.jsonl, lacks; the suite, seeds and chair come from the journal",
    )
    p.add_argument(
        "--episode-timeout",
        type=float,
        metavar="S",
        help="per-episode wall-clock limit [s]: an episode still running then (a hung driver) is "
        f"killed and recorded as failed (default: the suite's episode_timeout, else {DEFAULT_EPISODE_TIMEOUT:g})",
    )
    p.add_argument(
        "--engine", choices=("local", "ray"), default="local", help="local processes (default) or Ray"
    )
    p.add_argument("--workers", type=int, help="local worker processes (default: one per CPU)")
    p.add_argument("--ray-address", help="Ray cluster address (default: RAY_ADDRESS, or a local Ray)")
    p.add_argument("--seeds", type=int, help="override the suite's seeds with 0 .. N-1")
    p.add_argument("--seed-offset", type=int, help="add this to every seed (default 0)")
    p.add_argument("--no-report", action="store_true", help="skip report.html")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print suite.json instead of the tables")
    p.add_argument("--force", action="store_true", help="overwrite results already in --out")


def _terminated(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def main(args: argparse.Namespace) -> int:
    """Entry point of ``radhar bench`` (and ``radhar bench suite``)."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    if args.workers is not None and args.workers < 1:
        raise SuiteError("--workers: at least 1")
    if args.seeds is not None and args.seeds < 1:
        raise SuiteError("--seeds: at least 1")
    if args.seed_offset is not None and args.seed_offset < 0:
        raise SuiteError("--seed-offset: 0 or more")
    if args.episode_timeout is not None and not (
        math.isfinite(args.episode_timeout) and args.episode_timeout > 0
    ):
        raise SuiteError(f"--episode-timeout: a positive number of seconds, got {args.episode_timeout:g}")
    t0 = time.perf_counter()
    names = ["suite.json", "suite.csv", "trajectories.npz"] + ([] if args.no_report else ["report.html"])
    if args.resume is not None:
        from radhar.bench.journal import JOURNAL_NAME, JournalError, read_journal

        given = [
            o
            for o, v in (
                ("--suite", args.suite),
                ("--seeds", args.seeds),
                ("--seed-offset", args.seed_offset),
            )
            if v is not None
        ]
        if given:
            raise SuiteError(f"--resume takes the suite from its journal; drop {', '.join(given)}")
        if args.out is not None and args.out.resolve() != args.resume.resolve():
            raise SuiteError("--resume DIR writes into DIR; drop --out (or give the same folder)")
        try:
            header, _, _ = read_journal(args.resume / JOURNAL_NAME)
        except JournalError as e:
            raise SuiteError(str(e)) from None
        # The run is finished on the chair it began on: a resume on another would mix
        # two chairs in one set of results.
        chair = header.get("chair")
        if args.chair is not None and args.chair != chair:
            began = (
                f"on chair {chair!r} (--chair {chair})" if chair else "on the suite's own chair (no --chair)"
            )
            raise SuiteError(
                f"--resume: the run in {args.resume} began {began}; drop --chair to finish it "
                "on that chair, or start afresh with --out and --force"
            )
        out = args.resume
        # The results of the run being finished are rewritten: no --force needed.
        check_folder(out, names, force=True)
        s = load_suite(header["suite"]["file"])
        s.seeds = list(header["seeds"])
        s.definition["seeds"] = s.seeds
        if chair is not None:
            on_chair(s, chair)
        seed_offset = int(header["seed_offset"])
    else:
        out = args.out if args.out is not None else Path("bench-results")
        s = load_suite(args.suite if args.suite is not None else "default")
        # The results folder, before the episodes (not after them).
        check_folder(out, [*names, "episodes.jsonl"], force=args.force)
        if args.seeds is not None:
            s.seeds = list(range(args.seeds))
            s.definition["seeds"] = s.seeds
        if args.chair is not None:
            on_chair(s, args.chair)
        seed_offset = args.seed_offset or 0
    stream = sys.stderr if args.json else sys.stdout
    console = Console(stderr=args.json, width=None if stream.isatty() else 140)
    n_jobs = len(expand(s))
    with Progress(
        TextColumn(f"suite {s.name}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("episodes"),
        TimeElapsedColumn(),
        console=console,
        disable=args.quiet,
        transient=False,
    ) as bar:
        task = bar.add_task("episodes", total=n_jobs)

        def progress(done: int, total: int) -> None:
            bar.update(task, completed=done)

        # SIGTERM ends the suite as Ctrl-C does: the workers are killed, the journal
        # keeps every finished episode.
        previous = signal.signal(signal.SIGTERM, _terminated)
        try:
            res = run_suite(
                s,
                engine=args.engine,
                workers=args.workers,
                ray_address=args.ray_address,
                seed_offset=seed_offset,
                progress=progress,
                episode_timeout="suite" if args.episode_timeout is None else args.episode_timeout,
                journal=out,
                resume=args.resume is not None,
            )
        except KeyboardInterrupt:
            bar.stop()
            print(
                f"radhar bench: interrupted; the finished episodes are in {out / 'episodes.jsonl'}: "
                f"'radhar bench --resume {out}' runs the rest",
                file=sys.stderr,
            )
            raise
        finally:
            signal.signal(signal.SIGTERM, previous)
    paths = write_results(res, out, report=not args.no_report)
    res.doc["timing"]["total_s"] = time.perf_counter() - t0
    paths["json"].write_text(json.dumps(res.doc, indent=1) + "\n")
    if args.json:
        print(json.dumps(res.doc))
        return 0
    print_tables(res, console)
    console.print(
        f"results: {', '.join(str(p) for p in paths.values())} ({res.doc['timing']['total_s']:.1f} s in all)"
    )
    return 0
