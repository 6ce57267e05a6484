"""``radhar bench collision``: the path-set collision engine on the paper's configuration.

Scenes (robot-centred 2 cm grid over 9.8 m x 7 m, the default wheelchair footprint, the
paper's 1000- and 200-path sets): a corridor (walls 0.9 m either side, a box ahead),
rooms cut from real maps in the shared data folder, 20,000 scattered occupied cells, a
fully occupied grid and one occupied everywhere but under the chair; and how query time
grows with occupied cells and with path count. Every query time is measured in Rust
around the core query only (``radhar._core.time_queries``), hot and with caches evicted;
the Python call overhead is measured separately. The peer, MRPT's
``CPTG_DiffDrive_CollisionGridBased``, runs on the same scenes in the same run when
Debian's ``libmrpt-nav-dev`` is installed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import radhar
from radhar.bench import _args
from radhar.io.outputs import check_folder

from . import mrpt

#: Real maps the room scenes are cut from (relative to the data folder's ``maps/``).
ROOM_MAPS = {
    "room_tb3_sandbox": "nav2/tb3_sandbox.yaml",
    "room_office02": "mrpb/office02/map.yaml",
    "room_small_house": "aws-small-house/map.yaml",
    "room_warehouse": "nav2/warehouse.yaml",
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Adds the benchmark's options to ``p``."""
    p.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    p.add_argument("--out", type=Path, help="also write collision.json into this folder")
    p.add_argument("--force", action="store_true", help="overwrite results already in --out")
    p.add_argument("--repeats", type=_args.count, default=300, help="hot queries per scene (default 300)")
    p.add_argument(
        "--cold-repeats", type=_args.count, default=30, help="cache-cold queries per scene (default 30)"
    )
    p.add_argument(
        "--builds", type=_args.count, default=3, help="table builds timed per path set (default 3)"
    )
    p.add_argument("--quick", action="store_true", help="fewer repeats and no scaling scenes (a smoke run)")
    p.add_argument("--no-peers", action="store_true", help="skip MRPT even when it is installed")
    p.add_argument("--data", type=Path, help="shared data folder (default: $RADHAR_DATA or ../shared/data)")
    p.add_argument(
        "--peer-cache",
        type=Path,
        default=Path(".cache/mrpt"),
        help="where MRPT's table cache lives (building it takes minutes; default .cache/mrpt)",
    )


def data_dir(arg: Path | None) -> Path:
    """The shared data folder: the argument, $RADHAR_DATA, or ../shared/data beside the repo."""
    if arg is not None:
        return arg
    env = os.environ.get("RADHAR_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[5].parent / "shared" / "data"


def cpu_name() -> str:
    """The CPU's model name (Linux's /proc/cpuinfo), else what Python's platform says."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _stats(us: np.ndarray) -> dict[str, float]:
    return {"min": float(np.min(us)), "median": float(np.median(us)), "max": float(np.max(us))}


def _under_chair(spec: radhar.GridSpec, fp: radhar.Footprint, margin: float) -> np.ndarray:
    """Mask (ny, nx) of the cells whose centre lies within ``margin`` [m] of the footprint's box."""
    xmin, ymin, xmax, ymax = fp.bounds
    centres = spec.cell_centres(np.arange(spec.cells, dtype=np.uint32))
    inside = (
        (centres[:, 0] >= xmin - margin)
        & (centres[:, 0] <= xmax + margin)
        & (centres[:, 1] >= ymin - margin)
        & (centres[:, 1] <= ymax + margin)
    )
    return inside.reshape(spec.shape)


def corridor(spec: radhar.GridSpec) -> np.ndarray:
    """Walls at y = ±0.91 m along the whole grid and a 0.4 m box 2 m ahead."""
    r = spec.resolution
    xs = np.arange(spec.extent[0] + r / 2, spec.extent[2], r)
    walls = np.concatenate(
        [np.stack([xs, np.full_like(xs, 0.91)], 1), np.stack([xs, np.full_like(xs, -0.91)], 1)]
    )
    bx, by = np.meshgrid(np.arange(2.0 + r / 2, 2.4, r), np.arange(-0.2 + r / 2, 0.2, r))
    box = np.stack([bx.ravel(), by.ravel()], 1)
    return np.unique(spec.cells_of_points(np.concatenate([walls, box])))


def scattered(spec: radhar.GridSpec, fp: radhar.Footprint, n: int, seed: int = 2012) -> np.ndarray:
    """``n`` cells drawn uniformly (seeded), none under the chair."""
    free = ~_under_chair(spec, fp, spec.resolution).ravel()
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(np.flatnonzero(free), size=n, replace=False)).astype(np.uint32)


def full(spec: radhar.GridSpec) -> np.ndarray:
    """Every cell occupied."""
    return np.arange(spec.cells, dtype=np.uint32)


def full_outside_chair(spec: radhar.GridSpec, fp: radhar.Footprint) -> np.ndarray:
    """Every cell occupied but those within one cell of the chair's box: the worst case
    the table walks (nothing is blocked at once)."""
    return np.flatnonzero(~_under_chair(spec, fp, spec.resolution).ravel()).astype(np.uint32)


def room(
    path: Path, spec: radhar.GridSpec, fp: radhar.Footprint, clearance: float = 0.15, tries: int = 400
) -> tuple[np.ndarray, tuple[float, float, float]]:
    """The local grid at the free pose of a real map with the most occupied cells around it.

    Candidate poses are free map cells on a 0.5 m lattice, evenly thinned to ``tries``,
    each at four headings; a pose counts as free when no occupied or unknown cell lies
    within ``clearance`` [m] of the chair's box. Deterministic.
    """
    m = radhar.OccupancyMap.load(path)
    ox, oy, _ = m.origin
    step = max(1, round(0.5 / m.resolution))
    rows, cols = np.nonzero(m.data[::step, ::step] == 0)
    if len(rows) == 0:
        raise RuntimeError(f"{path}: no free cell")
    pick = np.linspace(0, len(rows) - 1, min(tries, len(rows))).astype(int)
    near = _under_chair(spec, fp, clearance).ravel()
    best: tuple[int, np.ndarray, tuple[float, float, float]] | None = None
    for r_, c_ in zip(rows[pick], cols[pick]):
        x = ox + (c_ * step + 0.5) * m.resolution
        y = oy + (r_ * step + 0.5) * m.resolution
        for th in (0.0, np.pi / 2, np.pi, -np.pi / 2):
            blocked = m.local_cells(float(x), float(y), float(th), spec, unknown_is_occupied=True)
            if near[blocked].any():
                continue
            cells = m.local_cells(float(x), float(y), float(th), spec, unknown_is_occupied=False)
            if best is None or len(cells) > best[0]:
                best = (len(cells), cells, (float(x), float(y), float(th)))
    if best is None:
        raise RuntimeError(f"{path}: no free pose for the chair")
    return best[1], best[2]


def measure(
    table: radhar.CollisionTable,
    cells: np.ndarray,
    repeats: int,
    cold_repeats: int,
    kernel: str | None = None,
) -> dict[str, Any]:
    """Hot and cold query times [µs] of one scene on the kernel path ``kernel`` (default:
    the active one), measured in Rust around the query."""
    hot = radhar._core.time_queries(table, cells, 0, repeats, False, kernel=kernel)
    cold = radhar._core.time_queries(table, cells, 0, cold_repeats, True, kernel=kernel)
    return {"query_us": _stats(hot), "query_cold_us": _stats(cold)}


def measure_kernels(
    table: radhar.CollisionTable, cells: np.ndarray, repeats: int, cold_repeats: int
) -> dict[str, Any]:
    """One scene on every kernel path this CPU runs, and the plain Algorithm 1 (hot), in
    the same run: ``{"kernels": {path: {"query_us", "query_cold_us"}}, "plain": {...}}``.
    The hot runs go in rounds over the paths (the median of each path's rounds' medians),
    so that the machine's drift affects every path alike."""
    names = radhar.kernels()
    rounds = 3
    per = max(1, repeats // rounds)
    hot: dict[str, list[np.ndarray]] = {k: [] for k in [*names, "plain"]}
    same = True
    for _ in range(rounds):
        for k in names:
            hot[k].append(radhar._core.time_queries(table, cells, 0, per, False, kernel=k))
        times, ok = radhar._core.time_plain_queries(table, cells, 0, per)
        hot["plain"].append(times)
        same = same and ok
    out: dict[str, Any] = {"kernels": {}}
    for k in names:
        cold = radhar._core.time_queries(table, cells, 0, cold_repeats, True, kernel=k)
        out["kernels"][k] = {"query_us": _stats(np.concatenate(hot[k])), "query_cold_us": _stats(cold)}
    out["plain"] = {"query_us": _stats(np.concatenate(hot["plain"])), "same_free_times": same}
    return out


def python_overhead(table: radhar.CollisionTable, cells: np.ndarray, calls: int = 5000) -> dict[str, float]:
    """Cost [µs] of ``table.query(cells, out=out)`` from Python against the core query
    alone, measured in alternating rounds (medians of 7), so that the machine's drift
    affects both alike."""
    out = np.empty(len(table), dtype=np.float32)
    py, core = [], []
    for _ in range(7):
        t0 = time.perf_counter()
        for _ in range(calls):
            table.query(cells, out=out)
        py.append((time.perf_counter() - t0) / calls * 1e6)
        core.append(float(np.median(radhar._core.time_queries(table, cells, 0, calls, False))))
    return {
        "python_call_us": statistics.median(py),
        "core_query_us": statistics.median(core),
        "overhead_us": statistics.median(p - c for p, c in zip(py, core)),
    }


def build_timed(
    paths: radhar.PathSet, fp: radhar.Footprint, spec: radhar.GridSpec, builds: int
) -> tuple[radhar.CollisionTable, float]:
    """A table and the median of ``builds`` build times [s] (all cores)."""
    times = []
    table = None
    for _ in range(max(1, builds)):
        t0 = time.perf_counter()
        table = radhar.CollisionTable.build(paths, [fp], spec)
        times.append(time.perf_counter() - t0)
    assert table is not None
    return table, statistics.median(times)


def late_paths(table: radhar.CollisionTable, cells: np.ndarray, fp: radhar.Footprint) -> dict[str, Any]:
    """Cross-check against the exact reference: paths reported free beyond the exact first
    contact (must be 0), and the largest earliness [s] (the one-cell margin)."""
    spec = table.spec
    r = spec.resolution
    centres = spec.cell_centres(cells)
    boxes = np.concatenate([centres - r / 2, centres + r / 2], axis=1)
    free = table.query(cells)
    late, early = 0, 0.0
    for k, (v, w, hz) in enumerate(table.paths.array):
        # Only boxes the path can reach matter; prefilter by distance for speed.
        reach = fp.radius + abs(v) * hz + r
        near = boxes[np.hypot(centres[:, 0], centres[:, 1]) <= reach]
        exact = radhar.first_contact(v, w, hz, fp, near) if len(near) else None
        t_exact = hz if exact is None else exact
        if free[k] > t_exact + 1e-4:
            late += 1
        early = max(early, t_exact - float(free[k]))
    return {"late_paths": late, "max_early_s": early}


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Runs the benchmark and returns the result object."""
    quick = args.quick
    repeats = 30 if quick else args.repeats
    cold_repeats = 5 if quick else args.cold_repeats
    spec = radhar.GridSpec.paper()
    fp = radhar.Footprint.wheelchair()
    data = data_dir(args.data)
    sets = {1000: radhar.PathSet.paper_1000(), 200: radhar.PathSet.paper_200()}
    log = (lambda *a: None) if args.json else (lambda *a: print(*a, file=sys.stderr, flush=True))

    tables: dict[int, tuple[radhar.CollisionTable, float]] = {}
    for n, paths in sets.items():
        log(f"building the table for {n} paths ...")
        tables[n] = build_timed(paths, fp, spec, 1 if quick else args.builds)

    scenes: dict[str, np.ndarray] = {"corridor": corridor(spec)}
    rooms: dict[str, Any] = {}
    maps = data / "maps"
    for name, rel in list(ROOM_MAPS.items())[: 1 if quick else None]:
        if not (maps / rel).exists():
            log(f"skipping {name}: {rel} is not in {maps}")
            continue
        cells, pose = room(maps / rel, spec, fp)
        scenes[name] = cells
        rooms[name] = {"map": rel, "pose": pose}
    scenes["scattered_20000"] = scattered(spec, fp, 20_000)
    scenes["full"] = full(spec)
    scenes["full_outside_chair"] = full_outside_chair(spec, fp)

    out_scenes: list[dict[str, Any]] = []
    for n in (1000, 200):
        table, build_s = tables[n]
        for name, cells in scenes.items():
            log(f"{n} paths, {name} ({len(cells)} cells) ...")
            row: dict[str, Any] = {"name": name, "paths": n, "occupied_cells": len(cells)}
            row.update(measure_kernels(table, cells, repeats, cold_repeats))
            # The active path's figures at the top level, as before there were paths.
            row["kernel"] = radhar.kernel()
            row.update(row["kernels"][radhar.kernel()])
            row.update({"build_s": build_s, "table_bytes": table.nbytes})
            visits = table.stats()
            row["table_entries"] = int(visits["entries"])
            if name in rooms:
                row["room"] = rooms[name]
            if name == "corridor" or name.startswith("room_"):
                row["reference"] = late_paths(table, cells, fp)
            out_scenes.append(row)

    scaling: dict[str, list[dict[str, Any]]] = {"cells": [], "paths": []}
    if not quick:
        table = tables[1000][0]
        for n_cells in (1000, 2000, 5000, 10_000, 20_000, 50_000, 100_000):
            cells = scattered(spec, fp, n_cells, seed=n_cells)
            us = radhar._core.time_queries(table, cells, 0, repeats, False)
            scaling["cells"].append({"occupied_cells": n_cells, "paths": 1000, "query_us": _stats(us)})
        for nv, nw in ((5, 20), (5, 40), (10, 40), (25, 40), (25, 80)):
            paths = radhar.PathSet.grid(nv, nw, 1.0, 1.0, 4.0)
            t, b = build_timed(paths, fp, spec, 1)
            us = radhar._core.time_queries(t, scenes["corridor"], 0, repeats, False)
            scaling["paths"].append(
                {
                    "paths": len(paths),
                    "scene": "corridor",
                    "query_us": _stats(us),
                    "build_s": b,
                    "table_bytes": int(t.nbytes),
                }
            )

    overhead = python_overhead(tables[1000][0], scenes["corridor"], 500 if quick else 5000)

    peers: list[dict[str, Any]] = []
    peer_note = "skipped (--no-peers)"
    if not args.no_peers:
        ok, why = mrpt.mrpt_available()
        if not ok:
            peer_note = why
            log(f"MRPT peer not run: {why}")
        else:
            peer_note = f"MRPT {why}"
            peers = run_peer(scenes, fp, spec, args.peer_cache, 5 if quick else 30, log)

    return {
        "benchmark": "collision",
        "radhar_version": radhar.__version__,
        "machine": {
            "platform": platform.platform(),
            "cpu": cpu_name(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
        },
        "kernel": radhar.kernel(),
        "kernels": radhar.kernels(),
        "config": {
            "resolution": spec.resolution,
            "grid": {"nx": spec.nx, "ny": spec.ny, "extent": list(spec.extent)},
            "footprint": [p.tolist() for p in fp.polygons],
            "path_sets": {str(n): f"PathSet.paper_{n}" for n in sets},
            "repeats": repeats,
            "cold_repeats": cold_repeats,
        },
        "scenes": out_scenes,
        "scaling": scaling,
        "python_call": overhead,
        "peers": peers,
        "peer_status": peer_note,
    }


def run_peer(
    scenes: dict[str, np.ndarray],
    fp: radhar.Footprint,
    spec: radhar.GridSpec,
    cache: Path,
    repeats: int,
    log: Any,
) -> list[dict[str, Any]]:
    """Runs MRPT on the same scenes (obstacle points at cell centres), 1000 and 200 paths."""
    peers: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        fp_json = d / "footprint.json"
        fp_json.write_text(json.dumps({"polygon": fp.polygons[0].tolist()}))
        files = {}
        # The fully occupied grids take MRPT minutes per query: its peer runs on the
        # scenes a control loop meets.
        for name, cells in scenes.items():
            if name.startswith("full"):
                continue
            f = d / f"{name}.csv"
            np.savetxt(f, spec.cell_centres(cells), delimiter=",", header="x,y", comments="", fmt="%.5f")
            files[name] = f
        for n in (1000, 200):
            log(f"MRPT peer, {n} paths (its table build is cached in {cache}) ...")
            res = mrpt.run_mrpt(fp_json, files, n, spec.resolution, cache, repeats=repeats)
            # MRPT's table takes minutes to build and is cached: keep the time its build
            # took beside the cache, so that a run that loads it still reports it.
            times_file = cache / "radhar-build-times.json"
            times = json.loads(times_file.read_text()) if times_file.exists() else {}
            if not res.get("cached"):
                times[str(n)] = res.get("build_s")
                times_file.write_text(json.dumps(times))
            build_s = times.get(str(n), res.get("build_s"))
            for s in res["scenes"]:
                peers.append(
                    {
                        "name": "mrpt",
                        "scene": s["name"],
                        "paths": n,
                        "query_us": s["query_us"],
                        "lookup_only_us": s.get("lookup_only_us"),
                        "build_s": build_s,
                        "cached": res.get("cached"),
                        "table_bytes": res.get("table_bytes"),
                        "mrpt_version": res.get("mrpt_version"),
                    }
                )
    return peers


def report(res: dict[str, Any]) -> str:
    """The result as readable tables."""
    lines = []
    lines.append(f"radhar {res['radhar_version']} collision benchmark on {res['machine']['platform']}")
    lines.append(
        f"grid {res['config']['grid']['nx']}x{res['config']['grid']['ny']} at {res['config']['resolution']} m;"
        f" times in µs, median (min-max) of {res['config']['repeats']} hot / {res['config']['cold_repeats']} cold queries"
    )
    lines.append(
        f"cpu {res['machine'].get('cpu', '?')}; kernel paths {', '.join(res.get('kernels', []))}"
        f" (active: {res.get('kernel', '?')}); 'plain' is Algorithm 1 on lists of (path, step) per cell"
    )
    lines.append("'× avx512': hot time over the avx512 path's (or the first path's where it is missing);")
    lines.append("'plain ×': how many times faster than the plain Algorithm 1, same run")
    lines.append("")
    hdr = (
        f"{'scene':22} {'paths':>5} {'cells':>7} {'path':>8} {'hot µs':>22} {'cold µs':>10}"
        f" {'× avx512':>9} {'plain ×':>8} {'build s':>8} {'table MB':>8} {'late':>5}"
    )
    lines.append(hdr)
    lines.append("-" * len(hdr))
    for s in res["scenes"]:
        late = s.get("reference", {}).get("late_paths", "")
        kernels = s.get("kernels") or {s.get("kernel", "?"): s}
        plain = s.get("plain", {}).get("query_us", {}).get("median", float("nan"))
        first = kernels.get("avx512") or next(iter(kernels.values()))
        fastest = first["query_us"]["median"]
        rows = [(k, v["query_us"], v["query_cold_us"]["median"]) for k, v in kernels.items()]
        if "plain" in s:
            rows.append(("plain", s["plain"]["query_us"], float("nan")))
        for i, (k, q, cold) in enumerate(rows):
            head = f"{s['name']:22} {s['paths']:5d} {s['occupied_cells']:7d}" if i == 0 else " " * 36
            tail = f" {s['build_s']:8.3f} {s['table_bytes'] / 1e6:8.2f} {late!s:>5}" if i == 0 else ""
            lines.append(
                f"{head} {k:>8} "
                + f"{q['median']:9.2f} ({q['min']:.1f}-{q['max']:.1f})".ljust(22)
                + f" {cold:10.2f} {q['median'] / fastest:9.2f} {plain / q['median']:8.2f}{tail}"
            )
        if "plain" in s and not s["plain"]["same_free_times"]:
            lines.append(f"{'':36} plain Algorithm 1 gave other free times than the table: a bug")
    if res["scaling"]["cells"]:
        lines.append("")
        lines.append("query time against occupied cells (1000 paths, scattered):")
        for s in res["scaling"]["cells"]:
            lines.append(f"  {s['occupied_cells']:7d} cells  {s['query_us']['median']:9.2f} µs")
        lines.append("query time against path count (corridor):")
        for s in res["scaling"]["paths"]:
            lines.append(
                f"  {s['paths']:7d} paths  {s['query_us']['median']:9.2f} µs  build {s['build_s']:.3f} s"
                f"  table {s['table_bytes'] / 1e6:.2f} MB"
            )
    lines.append("")
    o = res["python_call"]
    lines.append(
        f"corridor from Python: table.query(cells, out=...) {o['python_call_us']:.2f} µs per call,"
        f" the core query {o['core_query_us']:.2f} µs: overhead {o['overhead_us']:.2f} µs"
    )
    lines.append("")
    lines.append(f"peer: {res['peer_status']}")
    ours = {(s["name"], s["paths"]): s for s in res["scenes"]}
    for p in res["peers"]:
        if p["scene"] == "corridor":
            if not p["cached"]:
                state = f"built in {p['build_s']:.1f} s"
            elif p["build_s"]:
                state = f"loaded from its cache, built in {p['build_s']:.1f} s"
            else:
                state = "loaded from a cache whose build time was not recorded"
            lines.append(f"  mrpt table, {p['paths']} paths: {state}, {(p['table_bytes'] or 0) / 1e6:.1f} MB")
        mine = ours.get((p["scene"], p["paths"]))
        ratio = p["query_us"]["median"] / mine["query_us"]["median"] if mine else float("nan")
        lines.append(
            f"  mrpt {p['scene']:32} {p['paths']:5d} paths {p['query_us']['median']:10.1f} µs"
            f"  radhar is {ratio:7.0f}x faster"
        )
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    """Entry point of ``radhar bench collision``."""
    if args.out is not None:  # before the work, not after it
        check_folder(args.out, ("collision.json",), force=args.force)
    res = run(args)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "collision.json").write_text(json.dumps(res, indent=2))
    if args.json:
        print(json.dumps(res))
    else:
        print(report(res))
        if args.out is not None:
            print(f"\nresults written to {args.out / 'collision.json'}")
    return 0
