"""The ``radhar`` command: collision checks of path sets, map checks and benchmarks.

::

    radhar collide --paths PATHS.csv --footprint FOOTPRINT.json --points POINTS.csv [--json]
    radhar map check MAP.yaml [--json]
    radhar scenario list | check SCENARIO [--json]
    radhar run SCENARIO [--driver GROUP] [--seed N] [--log FILE.mcap] [--json]
    radhar log summary FILE.mcap [--json]
    radhar learn CALIBRATION.mcap --out MODEL.json | radhar learn --evaluate MODEL.json DRIVE.mcap
    radhar bench [--suite NAME|SUITE.yaml] [--out DIR] [--engine local|ray] [options]
    radhar bench collision|sim|recognition|tick|log|suite [options]
    radhar drive [SCENARIO] [--policy NAME] [--port N] [--no-browser] [--replay FILE.mcap]

``radhar drive`` (a person drives the simulated chair in the browser) was ``radhar sim``
before; that name works for one more release and says so on stderr. "sim" is the
simulator: :mod:`radhar.sim`, ``radhar bench sim``.

Every error the user can cause prints one line ``radhar: error: <message>`` on stderr
and exits non-zero, never with a traceback:

* 2 -- usage and input errors: a bad option or value, an input file that is missing or
  malformed (:class:`radhar.io.InputError`), or input the core refuses (the
  ``ValueError`` family: ``GeometryError``, ``PathError``, ``GridError``, ...);
* 1 -- everything else that goes wrong outside the user's command line: a world map or
  table file that cannot be read (``MapError``, ``TableFileError``), other ``OSError``;
* 130 -- interrupted (Ctrl-C), quietly.

The entry point :func:`main` returns the exit status instead of raising ``SystemExit``,
so it can be called in-process: ``main(["map", "check", "map.yaml"])``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import re
import sys
import time
from collections.abc import Sequence
from typing import Any, Callable, NoReturn, TypeVar

import numpy as np

import radhar
from radhar.io import InputError, load_footprint, read_points_csv
from radhar.io.outputs import check_file
from radhar.io.tables import read_paths_csv_lines

__all__ = ["EXIT_FAILURE", "EXIT_INTERRUPTED", "EXIT_USAGE", "main"]

#: Exit status of an error outside the command line (unreadable map, other OSError).
EXIT_FAILURE = 1
#: Exit status of a usage or input error.
EXIT_USAGE = 2
#: Exit status after Ctrl-C.
EXIT_INTERRUPTED = 130

#: Decimals of the floats in JSON output.
JSON_DECIMALS = 6

Handler = Callable[[argparse.Namespace], int]


class UsageError(Exception):
    """A bad command line (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises :class:`UsageError` instead of printing usage and exiting."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{message} (see '{self.prog} --help')")


def _fail(message: str, status: int) -> int:
    text = " ".join(message.split()) if "\n" in message else message
    print(f"radhar: error: {text}", file=sys.stderr)
    return status


def _os_message(e: OSError) -> str:
    # An error that composes its own message (the episode log's: its topic and message
    # index) keeps it whole; a plain OSError reads "FILE: REASON".
    if type(e).__str__ is not OSError.__str__:
        return str(e)
    if e.filename is not None and e.strerror:
        return f"{os.fspath(e.filename)}: {e.strerror}"
    return str(e) or type(e).__name__


def _resolution(text: str) -> float:
    """argparse type of ``--resolution``: a positive, finite cell side [m]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a number; give the cell side in metres, e.g. 0.02"
        ) from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text} must be a positive, finite cell side in metres, e.g. 0.02")
    return value


def _rounded(values: Any) -> list[float]:
    return [round(float(v), JSON_DECIMALS) for v in np.asarray(values).ravel()]


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Right-aligned text columns."""
    widths = [max(len(h), *(len(r[k]) for r in rows)) if rows else len(h) for k, h in enumerate(header)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------- collide


def grid_for(paths: np.ndarray, footprint: radhar.Footprint, resolution: float) -> radhar.GridSpec:
    """The local grid on which ``footprint`` can reach every cell it may touch along ``paths``.

    With R the footprint's largest vertex distance from the origin [m] and
    L = max |v|·horizon [m], the robot-frame box [−(R+L), R+L]² plus one cell: no
    point outside it can touch the footprint on any of the paths.
    """
    reach = max(float(np.hypot(p[:, 0], p[:, 1]).max()) for p in footprint.polygons)
    with np.errstate(over="ignore"):  # |v|·horizon beyond a double: inf, refused below
        travel = float(np.max(np.abs(paths[:, 0]) * paths[:, 2]))
    half = reach + travel + resolution
    return radhar.GridSpec.covering(resolution, -half, -half, half, half)


_E = TypeVar("_E", bound=ValueError)


def _with_path_line(e: _E, file: str, lines: list[int]) -> _E:
    """The core's error about a path ("path 3: ..."; a PathError, or a BuildError for a
    path the table cannot hold) with the file and the path's line in front: the
    same type."""
    message = " ".join(str(e).split())
    head, sep, rest = message.partition(": ")
    m = re.match(r"^path (\d+)(?=[: ])", message)
    if sep and head.startswith("path ") and head[5:].isdigit() and int(head[5:]) < len(lines):
        return type(e)(f"{file}: line {lines[int(head[5:])]}: {rest}")
    if m and int(m.group(1)) < len(lines):
        return type(e)(f"{file}: line {lines[int(m.group(1))]}: {message}")
    return type(e)(f"{file}: {message}")


def _collide(args: argparse.Namespace) -> int:
    path_rows, lines = read_paths_csv_lines(args.paths)
    if args.footprint is None:
        footprint, footprint_name = radhar.Footprint.wheelchair(), "the default wheelchair"
    else:
        footprint, footprint_name = load_footprint(args.footprint), args.footprint
    points = read_points_csv(args.points)
    try:
        paths = radhar.PathSet(path_rows)
    except radhar.PathError as e:
        raise _with_path_line(e, args.paths, lines) from None

    try:
        spec = grid_for(path_rows, footprint, args.resolution)
    except radhar.GridError as e:
        # The grid covers the farthest any path drives: that path is the one to fix
        # (or the resolution, where no path drives far).
        with np.errstate(over="ignore"):
            travel = np.abs(path_rows[:, 0]) * path_rows[:, 2]
        k = int(np.argmax(travel))
        if not math.isfinite(travel[k]) or travel[k] > 1e3:
            raise radhar.GridError(
                f"{args.paths}: line {lines[k]}: path {k} drives {travel[k]:g} m (|v| × horizon); "
                f"the local grid that covers it at --resolution {args.resolution:g} m: {e}"
            ) from None
        raise radhar.GridError(f"--resolution {args.resolution:g} m: {e}") from None
    try:
        table = radhar.CollisionTable.build(paths, footprint, spec)
    except ValueError as e:  # BuildError: names the path its table cannot hold
        raise _with_path_line(e, args.paths, lines) from None
    cells = spec.cells_of_points(points)
    free_time = table.query(cells)
    free_length = table.free_length(free_time)

    if args.json:
        print(json.dumps({"free_time": _rounded(free_time), "free_length": _rounded(free_length)}))
        return 0

    xmin, ymin, xmax, ymax = spec.extent
    on_grid = int(
        np.count_nonzero(
            (points[:, 0] >= xmin) & (points[:, 0] < xmax) & (points[:, 1] >= ymin) & (points[:, 1] < ymax)
        )
    )
    ny, nx = spec.shape
    n_polygons = len(footprint.polygons)
    print(f"paths      {args.paths}: {len(paths)} path{'s' * (len(paths) != 1)}")
    print(
        f"footprint  {footprint_name}: {n_polygons} polygon{'s' * (n_polygons != 1)}, "
        f"reach {footprint.radius:.3f} m"
    )
    print(
        f"grid       {nx} x {ny} cells of {spec.resolution:g} m, "
        f"x in [{xmin:.3f}, {xmax:.3f}] m, y in [{ymin:.3f}, {ymax:.3f}] m"
    )
    print(
        f"obstacles  {args.points}: {len(points)} point{'s' * (len(points) != 1)}, "
        f"{len(cells)} occupied cell{'s' * (len(cells) != 1)} ({len(points) - on_grid} off the grid)"
    )
    print()
    header = ["path", "v [m/s]", "omega [rad/s]", "horizon [s]", "free_time [s]", "free_length [m]"]
    rows = [
        [str(k), f"{v:.3f}", f"{w:.3f}", f"{h:.3f}", f"{t:.3f}", f"{s:.3f}"]
        for k, ((v, w, h), t, s) in enumerate(zip(path_rows, free_time, free_length))
    ]
    print(_table(header, rows))
    return 0


# -------------------------------------------------------------------------------------- map


def _map_check(args: argparse.Namespace) -> int:
    m = radhar.OccupancyMap.load(args.map)
    x, y, yaw = m.origin
    mode = getattr(m, "mode", None)
    fractions = {
        "occupied": float(m.occupied_fraction),
        "free": float(m.free_fraction),
        "unknown": float(m.unknown_fraction),
    }
    between = max(0.0, 1.0 - sum(fractions.values()))
    size = (m.width * m.resolution, m.height * m.resolution)
    if args.json:
        doc: dict[str, Any] = {
            "source": m.source,
            "width": m.width,
            "height": m.height,
            "resolution": m.resolution,
            "size_m": [round(size[0], JSON_DECIMALS), round(size[1], JSON_DECIMALS)],
            "origin": {"x": x, "y": y, "yaw": yaw},
        }
        if mode is not None:
            doc["mode"] = mode
        doc.update({f"{k}_fraction": round(v, JSON_DECIMALS) for k, v in fractions.items()})
        print(json.dumps(doc))
        return 0
    print(f"map         {m.source}")
    print(f"size        {m.width} x {m.height} cells, {size[0]:.2f} m x {size[1]:.2f} m")
    print(f"resolution  {m.resolution:g} m/cell")
    print(f"origin      x {x:.3f} m, y {y:.3f} m, yaw {yaw:.3f} rad")
    if mode is not None:
        print(f"mode        {mode}")
    for name, value in fractions.items():
        print(f"{name:<12}{100 * value:6.2f} %")
    if between > 1e-9:
        print(f"{'in between':<12}{100 * between:6.2f} %")
    return 0


# --------------------------------------------------------------------------------- scenario


def _scenario_list(args: argparse.Namespace) -> int:
    from radhar import sim

    for name in sim.scenario_names():
        s = sim.load_scenario(name)
        print(f"{name:<12} {' '.join(s.description.split())}")
    return 0


def _scenario_check(args: argparse.Namespace) -> int:
    from radhar import placement, sim

    s = sim.load_scenario(args.scenario)
    d = s.to_dict()
    world = radhar.World(s, args.resolution)
    occ = world.occupancy
    bad = placement.overlaps(s, world)
    if bad:  # the episode would collide on its first tick, or never reach the goal
        file = (
            sim.SCENARIO_DIR / f"{args.scenario}.yaml"
            if args.scenario in sim.scenario_names()
            else args.scenario
        )
        lines = [
            f"{b['pose']} (field {b['field']}, at {', '.join(f'{v:g}' for v in b['at'])}): the chair's "
            f"footprint overlaps {', '.join(b['overlaps'])}"
            for b in bad
        ]
        raise radhar.ScenarioError(f"{file}: " + "; ".join(lines))
    doc = {
        "name": s.name,
        "start": list(s.start),
        "goals": [g.get("name") or f"goal {k}" for k, g in enumerate(d["goals"])],
        "time_limit": s.time_limit,
        "success": d["success"],
        "people": len(d["people"]),
        "map": None if s.map_path is None else os.fspath(s.map_path),
        "resolution": world.resolution,
        "extent": list(world.extent),
        "occupied_fraction": round(float(occ.mean()), JSON_DECIMALS),
    }
    if args.json:
        print(json.dumps(doc))
        return 0
    for key, value in doc.items():
        print(f"{key:<18} {value}")
    return 0


def _run_episode(args: argparse.Namespace) -> int:
    from radhar import sim

    if args.driver not in sim.DRIVER_GROUPS:
        raise UsageError(f"unknown driver {args.driver!r}; choose one of {', '.join(sim.DRIVER_GROUPS)}")
    if args.log:  # before the episode: a log is never written over by surprise
        check_file(args.log, force=args.force)
    res = sim.run_episode(args.scenario, driver=args.driver, seed=args.seed, log=args.log)
    if args.json:
        print(json.dumps(res))
        return 0
    for e in res["events"]:
        print(
            f"{e['t']:8.2f} s  {e['kind']:<17} ({e['x']:.2f}, {e['y']:.2f}) {e['speed']:.2f} m/s {e['detail']}"
        )
    print(f"status      {res['status']}")
    for key, value in res["metrics"].items():
        print(f"{key:<16}{value}")
    if args.log:
        print(f"episode log {args.log}")
    return 0


def _log_summary(args: argparse.Namespace) -> int:
    from radhar.io.episode_log import summary

    doc = summary(args.log, recover=True)
    if doc["recovered"] is not None:  # a recording cut short: say so, then show what it holds
        r = doc["recovered"]
        print(
            f"radhar: warning: {args.log}: a cut recording; {doc['ticks']} ticks recovered from its "
            f"complete chunks ({r['messages']} messages of a {r['bytes']}-byte file; {r['reason']})",
            file=sys.stderr,
        )
    if args.json:
        print(json.dumps(doc))
    else:
        for key, value in doc.items():
            print(f"{key:<12} {value}")
    return 0


def _learn(args: argparse.Namespace) -> int:
    from radhar import learn

    if args.evaluate:
        model, drive = args.evaluate
        res = {"learned": learn.evaluate(model, drive), "default": learn.evaluate(None, drive)}
        if args.json:
            print(json.dumps(res))
            return 0
        print(
            f"{'model':<9} {'ticks':>6} {'blocked':>7} {'top-1':>6} {'top-5':>6} {'mass':>6} {'log loss':>8} "
            f"{'top-1 δ':>7} {'mass δ':>6} {'cmd err':>7}"
        )
        for name, r in res.items():
            print(
                f"{name:<9} {r['ticks']:>6} {r['blocked_ticks']:>7} {r['top1']:>6.3f} {r['top5']:>6.3f} "
                f"{r['true_plan_mass']:>6.3f} {r['log_loss']:>8.2f} {r['top1_within']:>7.3f} "
                f"{r['mass_within']:>6.3f} {r['command_error']:>7.3f}"
            )
        print(
            f"(blocked ticks counted apart, in no score; δ = {res['default']['delta']} in normalised deflections)"
        )
        return 0
    if args.calibration is None or args.out is None:
        raise UsageError("give CALIBRATION.mcap and --out MODEL.json, or --evaluate MODEL.json DRIVE.mcap")
    check_file(args.out, force=args.force)  # before minutes of fitting, not after
    start = time.monotonic()

    def stage(line: str) -> None:
        # On stderr, so that --json's stdout stays one object.
        print(f"[{time.monotonic() - start:6.1f} s] {line}", file=sys.stderr, flush=True)

    doc = learn.fit(
        args.calibration,
        max_points=args.max_points,
        labels=args.labels,
        progress=None if args.quiet else stage,
    )
    learn.save_model(doc, args.out)
    diag = doc["diagnostics"]
    if args.json:
        print(json.dumps({"out": os.fspath(args.out), "diagnostics": diag}))
        return 0
    print(f"samples     {diag['samples']} ticks of {args.calibration}")
    print(f"outliers    {diag['outlier']:.3f} of the signal (spasms, slips), {diag['inliers']} samples kept")
    for axis in ("forward", "turn"):
        d = diag[axis]
        print(f"{axis:<11} R² {d['r2']:.3f}, log marginal likelihood {d['log_marginal_likelihood']:.1f}")
        print(f"{'':<11} {d['kernel']}")
    ll = diag["prior"]["calibration_log_loss"]
    print(f"hand lag    {diag['delay']:.2f} s; GP mean kept (forward, turn): {diag['mean_kept']}")
    print(
        f"prior       fitted on {diag['prior']['ticks']} ticks: log loss of the matched plans "
        f"{ll['fitted']:.3f} (default prior {ll['start']:.3f})"
    )
    sp = diag["spasm"]
    if sp["kept"]:
        print(
            f"spasms      onset {sp['fitted']['onset_rate']:.2f} /s, mean duration {sp['fitted']['duration']:.2f} s: "
            f"log loss {sp['with']:.3f} (without {sp['without']:.3f})"
        )
    else:
        print(
            f"spasms      none kept: a spasm state does not lower the log loss ({sp['with']:.3f} vs {sp['without']:.3f})"
        )
    for name in [*diag["prior"].get("at_bound", []), *sp["at_bound"]]:
        print(f"warning     {name} ended on its bound: the calibration does not pin it down")
    agree = diag["labels"]["agreement"]
    if agree["ticks"]:
        print(
            f"labels      {diag['labels']['source']}: the meant plan on {agree['exact']:.1%} of "
            f"{agree['ticks']} ticks, within δ on {agree['within']:.1%} (the log knows what was meant)"
        )
    else:
        print(f"labels      {diag['labels']['source']} (the log does not say what was meant)")
    print(f"model       {args.out}")
    return 0


# ------------------------------------------------------------------------------------ bench

#: Benchmarks of ``radhar bench``: name -> (module, what it is, one-line help).
BENCHES = {
    "collision": (
        "radhar.bench.collision",
        "the collision benchmark",
        "time the collision table on the paper's scenes",
    ),
    "recognition": (
        "radhar.bench.recognition",
        "the recognition benchmark",
        "cost of one plan-recognition update (1000 plans) and recognition quality per driver",
    ),
    "sim": (
        "radhar.bench.sim",
        "the simulator benchmark",
        "real-time factor of the simulator (3 scanners, 1000 paths checked every tick)",
    ),
    "log": (
        "radhar.bench.log",
        "the episode-log benchmark",
        "size, write, open and arrays() time of a calibration drive's log, format 1 (JSON) against 2 (packed)",
    ),
    "ros": (
        "radhar.bench.ros",
        "the ROS 2 node benchmark (pip install 'radhar[ros]')",
        "latency from a scan to its cmd_vel through the radhar_assist node, and the decision rate it sustains",
    ),
    "suite": (
        "radhar.bench.suite",
        "the benchmark of navigation assistance",
        "run a suite of scenarios x drivers x assistance policies x seeds (what 'radhar bench' runs)",
    ),
    "tick": (
        "radhar.bench.tick",
        "the decision-tick benchmark",
        "one full decision tick of the assistance (grid, 1000 paths, recognition, limiter, haptic force)",
    ),
}


def _bench(name: str) -> Handler:
    module_name, what, help_text = BENCHES[name]

    def run(args: argparse.Namespace) -> int:
        # Imported here, so that the rest of the CLI works without the benchmark.
        try:
            module = importlib.import_module(module_name)
        except ImportError as e:
            if e.name is not None and (module_name == e.name or module_name.startswith(e.name + ".")):
                raise UsageError(f"{what} is not installed") from None
            raise UsageError(f"{what} cannot be loaded: {e}") from None
        parser = _Parser(prog=f"radhar bench {name}", description=help_text)
        module.add_arguments(parser)
        status = module.main(parser.parse_args(args.rest))
        return 0 if status is None else int(status)

    return run


# ----------------------------------------------------------------------------------- parser


def _missing_command(parser: argparse.ArgumentParser, choices: Sequence[str]) -> Handler:
    def run(args: argparse.Namespace) -> int:
        raise UsageError(f"give a command: {', '.join(choices)} (see '{parser.prog} --help')")

    return run


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``radhar`` command."""
    parser = _Parser(
        prog="radhar",
        description="Semi-autonomous wheelchair navigation after the RADHAR framework: "
        "path-set collision checking, plan recognition, shared control.",
        epilog="Units are SI (m, s, rad); the robot frame has x forward, y left.",
    )
    parser.add_argument("--version", action="version", version=f"radhar {radhar.__version__}")
    commands = parser.add_subparsers(title="commands", metavar="COMMAND")
    parser.set_defaults(
        handler=_missing_command(
            parser, ["collide", "map", "scenario", "run", "log", "learn", "bench", "drive", "ros"]
        )
    )

    p = commands.add_parser(
        "collide",
        help="collision-free time and length of each path among obstacle points",
        description="Build the collision table of the paths and the footprint on a local grid "
        "that covers every cell they can reach, mark the cells holding the obstacle points, "
        "and print each path's collision-free time [s] and length [m] (its horizon and "
        "|v|·horizon when free). Conservative: at most about one cell of travel early, never late.",
    )
    p.add_argument(
        "--paths", required=True, metavar="PATHS.csv", help="path set: CSV with the header v,omega,horizon"
    )
    p.add_argument(
        "--footprint",
        metavar="FOOTPRINT.json",
        help='robot outline, robot frame [m]: {"polygon": [[x, y], ...]} or {"polygons": [...]} '
        "(default: the default wheelchair)",
    )
    p.add_argument(
        "--points", required=True, metavar="POINTS.csv", help="obstacle points, robot frame [m]: CSV x,y"
    )
    p.add_argument(
        "--resolution",
        type=_resolution,
        default=0.02,
        metavar="M",
        help="cell side of the local grid [m] (default 0.02)",
    )
    p.add_argument(
        "--json", action="store_true", help='print {"free_time": [...], "free_length": [...]} (JSON)'
    )
    p.set_defaults(handler=_collide, prog=p.prog)

    p = commands.add_parser("map", help="world maps (ROS map_server YAML + PGM)")
    maps = p.add_subparsers(title="map commands", metavar="COMMAND")
    p.set_defaults(handler=_missing_command(p, ["check"]))
    q = maps.add_parser(
        "check",
        help="load a map and print its size, resolution, origin and cell fractions",
        description="Load a ROS map_server map (YAML and the image it names) and print its size "
        "(cells and metres), resolution, origin, mode and occupied/free/unknown fractions. "
        "Exits 1 with the loader's message when the map cannot be read.",
    )
    q.add_argument("map", metavar="MAP.yaml", help="the map's YAML file")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(handler=_map_check, prog=q.prog)

    p = commands.add_parser("scenario", help="simulator scenarios (versioned YAML)")
    scen = p.add_subparsers(title="scenario commands", metavar="COMMAND")
    p.set_defaults(handler=_missing_command(p, ["list", "check"]))
    q = scen.add_parser("list", help="the built-in scenarios")
    q.set_defaults(handler=_scenario_list, prog=q.prog)
    q = scen.add_parser(
        "check",
        help="read a scenario (built-in name or file), rasterise its world, print a summary",
    )
    q.add_argument("scenario", metavar="SCENARIO", help="built-in name or scenario YAML")
    q.add_argument("--resolution", type=_resolution, default=0.02, metavar="M", help="cell side [m]")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(handler=_scenario_check, prog=q.prog)

    p = commands.add_parser("run", help="run one simulated episode with a driver model")
    p.add_argument("scenario", metavar="SCENARIO", help="built-in name or scenario YAML")
    p.add_argument("--driver", default="expert", help="driver group (default expert)")
    p.add_argument("--seed", type=int, default=0, help="seed of every random source (default 0)")
    p.add_argument("--log", metavar="FILE.mcap", help="write the episode log (MCAP)")
    p.add_argument("--force", action="store_true", help="overwrite an existing --log file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=_run_episode, prog=p.prog)

    p = commands.add_parser("log", help="episode logs (MCAP)")
    logs = p.add_subparsers(title="log commands", metavar="COMMAND")
    p.set_defaults(handler=_missing_command(p, ["summary"]))
    q = logs.add_parser("summary", help="ticks, duration, events and topics of an episode log")
    q.add_argument("log", metavar="FILE.mcap")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(handler=_log_summary, prog=q.prog)

    p = commands.add_parser(
        "learn",
        help="fit a driver's user model from a calibration drive, or evaluate one on a drive",
        description="Fit the GP user model to a calibration drive (an episode log with every "
        "tick's plans, as radhar.sim.run_episode(..., log=..., plans_every=1) writes) and save "
        "a versioned model file; or, with --evaluate, report recognition quality of a model "
        "against the default one on a recorded drive whose intended plans are known.",
    )
    p.add_argument("calibration", nargs="?", metavar="CALIBRATION.mcap", help="the calibration drive")
    p.add_argument("--out", metavar="MODEL.json", help="where to write the model")
    p.add_argument("--force", action="store_true", help="overwrite an existing --out file")
    p.add_argument("--max-points", type=int, default=600, help="GP training samples (default 600)")
    p.add_argument(
        "--labels",
        choices=("motion", "route"),
        default="motion",
        help="where each tick's meant plan comes from: the chair's motion (default) or the "
        "route to each destination",
    )
    p.add_argument("--quiet", action="store_true", help="no line per stage on stderr while fitting")
    p.add_argument("--evaluate", nargs=2, metavar=("MODEL.json", "DRIVE.mcap"), help="evaluate a model")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=_learn, prog=p.prog)

    p = commands.add_parser(
        "bench",
        help="benchmarks that print figures; without a name, the benchmark of navigation assistance",
        description="Without a BENCHMARK, 'radhar bench [options]' runs 'radhar bench suite [options]': "
        "the default suite of scenarios x drivers x assistance policies x seeds and the paper's "
        "elevator experiment (see 'radhar bench suite --help').",
    )
    benches = p.add_subparsers(title="benchmarks", metavar="BENCHMARK")
    p.set_defaults(handler=_missing_command(p, list(BENCHES)))
    for name, (_, _, help_text) in BENCHES.items():
        # The benchmark's own options are added when it runs (it is imported only then):
        # everything after its name goes to it.
        q = benches.add_parser(name, help=help_text, add_help=False)
        q.set_defaults(handler=_bench(name), takes_rest=True)

    # radhar drive (and its old name, radhar sim): drive the chair yourself in the browser
    # (the server is imported when it runs).
    from radhar import web

    web.add_cli(commands)
    # radhar ros ...: the ROS 2 node and chair (rclpy is imported when one runs).
    from radhar.ros import cli as ros_cli

    ros_cli.add_cli(commands)
    return parser


def _run(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    # `radhar bench [--suite ...]` without a benchmark's name runs the suite (the main job).
    if argv[:1] == ["bench"] and (
        len(argv) == 1 or (argv[1].startswith("-") and argv[1] not in ("-h", "--help"))
    ):
        argv = ["bench", "suite", *argv[1:]]
    args, rest = parser.parse_known_args(argv)
    if rest and not getattr(args, "takes_rest", False):
        prog = getattr(args, "prog", parser.prog)
        raise UsageError(f"unrecognized arguments: {' '.join(rest)} (see '{prog} --help')")
    args.rest = rest
    # A RADHAR_KERNEL that names no path, or one this CPU lacks: refuse (the library
    # alone would warn and run the default path). Raises KernelError (a ValueError).
    radhar._core.kernel_from_env()
    handler: Handler = args.handler
    return handler(args)


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the ``radhar`` command with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    try:
        return _run(argv)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    except SystemExit as e:  # --help and --version, or a benchmark that calls sys.exit
        if e.code is None or isinstance(e.code, int):
            return e.code or 0
        return _fail(str(e.code), EXIT_FAILURE)
    except UsageError as e:
        return _fail(str(e), EXIT_USAGE)
    except InputError as e:  # before OSError: InputFileError is both
        return _fail(str(e), EXIT_USAGE)
    except (radhar.MapError, radhar.TableFileError) as e:
        return _fail(str(e), EXIT_FAILURE)
    except BrokenPipeError:  # `radhar ... | head`: stop quietly
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_FAILURE
    except OSError as e:
        return _fail(_os_message(e), EXIT_FAILURE)
    except ValueError as e:  # GeometryError, PathError, GridError, BuildError, QueryError, ...
        return _fail(str(e), EXIT_USAGE)
    except MemoryError:
        return _fail("out of memory; use a coarser --resolution or fewer paths", EXIT_FAILURE)


if __name__ == "__main__":
    sys.exit(main())
