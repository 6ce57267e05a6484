"""A suite run into its :class:`Results` (:func:`run_suite`): the rows in the order of
the definition, their digest, the summaries, Table I, the versions and the timing;
and the files they are written to (:func:`write_results`).
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import platform
import statistics
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import radhar
from radhar import sim
from radhar.bench.suite.engine import Progress, _cpus, _run_local, _run_ray
from radhar.bench.suite.jobs import Job, expand
from radhar.bench.suite.schema import SUITE_FORMAT, TABLE1_CONDITIONS, Suite, SuiteError, suite_chair
from radhar.io.limits import LimitError, load_yaml


@dataclass
class Results:
    """A finished suite: `doc` is what ``suite.json`` holds, `trajectories` each row's
    (t, x, y, theta) array by row key, `suite` the definition it ran."""

    doc: dict[str, Any]
    trajectories: dict[str, np.ndarray]
    suite: Suite


def _mean(values: Iterable[float]) -> float | None:
    vals = list(values)
    return math.fsum(vals) / len(vals) if vals else None


def _numeric(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def summarise(rows: Sequence[Mapping[str, Any]], by: Sequence[str]) -> list[dict[str, Any]]:
    """Rows grouped by the fields `by`, in the order the groups first appear: runs,
    errors (runs that failed to run to their end: status ``"error"``, counted among
    the runs, as unsuccessful), successes, success rate, collisions (total) and
    collided runs, the completion time
    [s] averaged over the successful runs and every other numeric metric averaged over
    the runs that have it (null where none has)."""
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in by), []).append(r)
    skip = {"seed", "success", "collisions", "completion_time", "first_collision"}
    metric_names: list[str] = []
    for r in rows:
        for k, v in r.items():
            if k not in skip and k not in metric_names and _numeric(v):
                metric_names.append(k)
    out = []
    for key, rs in groups.items():
        s: dict[str, Any] = dict(zip(by, key))
        succ = [r for r in rs if r.get("success")]
        s["runs"] = len(rs)
        s["errors"] = sum(1 for r in rs if r.get("status") == "error")
        s["successes"] = len(succ)
        s["success_rate"] = len(succ) / len(rs)
        s["collisions"] = int(sum(int(r.get("collisions") or 0) for r in rs))
        s["collided"] = sum(1 for r in rs if (r.get("collisions") or 0) > 0)
        s["completion_time"] = _mean(
            float(r["completion_time"]) for r in succ if _numeric(r.get("completion_time"))
        )
        for m in metric_names:
            s[m] = _mean(float(r[m]) for r in rs if _numeric(r.get(m)))
        out.append(s)
    return out


def table1(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The paper's Table I from the rows of the elevator experiment: per condition the
    time of each run [s] (the completion time, or the duration of a run that failed),
    which runs succeeded, successes, collisions (total), and the mean and sample
    standard deviation of the times of the successful runs [s] (null with fewer than
    1 and 2 successes)."""
    out: dict[str, Any] = {}
    for cond, c in TABLE1_CONDITIONS.items():
        rs = sorted(
            (r for r in rows if r["part"] == "table1" and r["condition"] == cond), key=lambda r: r["seed"]
        )
        if not rs:
            continue
        times = [
            r["completion_time"]
            if r.get("success") and r.get("completion_time") is not None
            else r.get("duration")
            for r in rs
        ]
        ok = [bool(r.get("success")) for r in rs]
        good = [float(t) for t, s in zip(times, ok) if s and t is not None]
        out[cond] = {
            "what": c["what"],
            "policy": c["policy"],
            "look_back": c["params"]["look_back"],
            "seeds": [r["seed"] for r in rs],
            "times": times,
            "succeeded": ok,
            "successes": sum(ok),
            "runs": len(rs),
            "collisions": int(sum(int(r.get("collisions") or 0) for r in rs)),
            "mean": _mean(good),
            "stdev": statistics.stdev(good) if len(good) >= 2 else None,
        }
    return out


def digest(rows: Sequence[Mapping[str, Any]]) -> str:
    """sha256 of the rows as canonical JSON: equal digests, equal numbers bit for bit."""
    return hashlib.sha256(json.dumps(rows, sort_keys=True).encode()).hexdigest()


def _file_hashes(suite: Suite) -> dict[str, dict[str, str]]:
    """sha256 of every scenario file of the suite, and of the map files a scenario stands on."""
    files: dict[str, Path] = {sc.name: sc.file for sc in suite.scenarios}
    if suite.table1 is not None:
        files[suite.table1["scenario"].name] = suite.table1["scenario"].file
    for m in suite.moments:
        files[m.scenario.name] = m.scenario.file
    out: dict[str, dict[str, str]] = {}
    for name, f in sorted(files.items()):
        entry = {"file": str(f), "sha256": hashlib.sha256(f.read_bytes()).hexdigest()}
        map_path = sim.load_scenario(f).map_path
        if map_path:
            mp = Path(map_path)
            if mp.is_file():
                entry["map"] = str(mp)
                entry["map_sha256"] = hashlib.sha256(mp.read_bytes()).hexdigest()
                image = _map_image(mp)
                if image is not None and image.is_file():
                    entry["map_image_sha256"] = hashlib.sha256(image.read_bytes()).hexdigest()
        out[name] = entry
    return out


def _map_image(map_yaml: Path) -> Path | None:
    import yaml  # type: ignore[import-untyped]

    try:
        doc = load_yaml(map_yaml.read_text())
    except (OSError, yaml.YAMLError, UnicodeDecodeError, LimitError):
        return None
    image = doc.get("image") if isinstance(doc, Mapping) else None
    return map_yaml.parent / image if isinstance(image, str) else None


def versions() -> dict[str, str]:
    """Versions of what produced the numbers: radhar, the sha256 of its native core (a
    rebuilt core from the same version shows), Python, numpy, the platform."""
    from radhar import _core

    core = Path(_core.__file__ or "")
    return {
        "radhar": radhar.__version__,
        "core_sha256": hashlib.sha256(core.read_bytes()).hexdigest() if core.is_file() else "",
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(),
        "machine": platform.machine(),
        "kernel": radhar.kernel(),
    }


def _journal_header(suite: Suite, jobs: Sequence[Job], seed_offset: int) -> dict[str, Any]:
    from radhar.bench.journal import jobs_sha256

    return {
        "suite": {"name": suite.name, "file": suite.source, "sha256": suite.sha256},
        # The command line's --chair, which a resume puts the suite on again.
        "chair": suite.chair,
        "seeds": list(suite.seeds),
        "seed_offset": seed_offset,
        "scenario_files": _file_hashes(suite),
        "jobs": len(jobs),
        "jobs_sha256": jobs_sha256(jobs),
    }


def run_suite(
    suite: Suite,
    *,
    engine: str = "local",
    workers: int | None = None,
    ray_address: str | None = None,
    seed_offset: int = 0,
    progress: Progress | None = None,
    episode_timeout: float | None | str = "suite",
    journal: str | os.PathLike[str] | None = None,
    resume: bool = False,
) -> Results:
    """Runs every job of `suite` on `engine` (``"local"``: `workers` processes, default
    one per CPU; ``"ray"``: the Ray cluster at `ray_address`, default ``RAY_ADDRESS``
    or a local one); returns the :class:`Results`. `progress(done, total)` is called
    as episodes finish.

    An episode that fails (its Python driver raises or exits, or moves the joystick
    out of range, or it runs past `episode_timeout` [s] of wall-clock time: the
    suite's ``episode_timeout`` unless given, None for no limit) is a row with
    status ``"error"``, ``error_kind`` and ``error``, and the suite goes on.

    With `journal` (a folder, ``--out``), every finished episode is appended to its
    ``episodes.jsonl`` as it finishes (:mod:`radhar.bench.journal`); with `resume`,
    the episodes already there are kept and only the missing ones run, which gives
    the rows (and the digest) of an uninterrupted run. Raises :class:`SuiteError` when
    the journal is another suite's."""
    from radhar.bench.journal import JOURNAL_NAME, Journal, JournalError, read_journal

    jobs = expand(suite, seed_offset)
    timeout = suite.episode_timeout if episode_timeout == "suite" else episode_timeout
    if timeout is not None and (
        isinstance(timeout, (bool, str)) or not (math.isfinite(timeout) and timeout > 0)
    ):
        raise SuiteError(f"episode timeout: a positive number of seconds, got {timeout!r}")
    outs: list[dict[str, Any]] = []
    writer: Journal | None = None
    if journal is not None:
        path = Path(journal) / JOURNAL_NAME
        header = _journal_header(suite, jobs, seed_offset)
        if resume:
            try:
                old, outs, keep = read_journal(path)
            except JournalError as e:
                raise SuiteError(str(e)) from None
            if old.get("chair") != header["chair"]:
                raise SuiteError(
                    f"{path}: its episodes ran on chair {old.get('chair') or 'of the suite'}, "
                    f"this run is on chair {header['chair'] or 'of the suite'}; resume on the same chair "
                    "(--chair as the run began), or start afresh with --force"
                )
            for k in ("suite", "seeds", "seed_offset", "scenario_files", "jobs_sha256"):
                if old.get(k) != header[k]:
                    raise SuiteError(
                        f"{path}: written by another suite or other scenario files ({k} differs); "
                        "resume with the same suite, or start afresh with --force"
                    )
            outs = [
                o for o in outs if 0 <= o["index"] < len(jobs) and o["row"]["key"] == jobs[o["index"]].key
            ]
            writer = Journal(path, None, keep)
        else:
            Path(journal).mkdir(parents=True, exist_ok=True)
            writer = Journal(path, header)
    resumed = len(outs)
    have = {o["index"] for o in outs}
    todo = [j for j in jobs if j.index not in have]

    def on_out(o: dict[str, Any]) -> None:
        if writer is not None:
            writer.write(o)
        outs.append(o)
        if progress is not None:
            progress(len(outs), len(jobs))

    if progress is not None and outs:
        progress(len(outs), len(jobs))
    t0 = time.perf_counter()
    try:
        if engine == "local":
            n = workers if workers is not None else max(1, min(_cpus(), len(todo) or 1))
            _run_local(todo, n, timeout, on_out)
        elif engine == "ray":
            n = _run_ray(todo, ray_address, timeout, on_out)
        else:
            raise SuiteError(f"unknown engine {engine!r}; choose local or ray")
    finally:
        if writer is not None:
            writer.close()
    wall = time.perf_counter() - t0
    outs.sort(key=lambda o: o["index"])
    rows = [o["row"] for o in outs]
    failures = [
        {k: r.get(k) for k in ("key", "scenario", "driver", "policy", "seed", "error_kind", "error")}
        for r in rows
        if r.get("status") == "error"
    ]
    grid = [r for r in rows if r["part"] == "grid"]
    doc: dict[str, Any] = {
        "format": "radhar-suite-results",
        "format_version": SUITE_FORMAT,
        "suite": {
            "name": suite.name,
            "file": suite.source,
            "sha256": suite.sha256,
            "seed_offset": seed_offset,
            "chair": suite_chair(suite),
            "definition": suite.definition,
        },
        "versions": versions(),
        "scenario_files": _file_hashes(suite),
        "episodes": len(rows),
        "rows": rows,
        "digest": digest(rows),
        "failed": len(failures),
        "failures": failures,
        "summary": {
            "by_driver_policy": summarise(grid, ("driver", "policy")),
            "by_scenario_policy": summarise(grid, ("scenario", "policy")),
            "by_policy": summarise(grid, ("policy",)),
        },
    }
    if suite.table1 is not None:
        doc["table1"] = table1(rows)
    cpu = math.fsum(o["wall_s"] for o in outs)
    ran = len(rows) - resumed
    doc["timing"] = {
        "engine": engine,
        "workers": n,
        "episodes": len(rows),
        "episodes_resumed": resumed,
        "episode_timeout_s": timeout,
        "wall_s": wall,
        "episodes_per_s": ran / wall if wall > 0 else None,
        "episodes_per_s_per_core": ran / wall / n if wall > 0 else None,
        "episode_s_total": cpu,
        "simulated_s": math.fsum(float(r.get("duration") or 0.0) for r in rows),
    }
    trajectories = {o["row"]["key"]: o["trajectory"] for o in outs}
    return Results(doc=doc, trajectories=trajectories, suite=suite)


def _csv_value(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    return str(v)


def write_results(res: Results, out: str | os.PathLike[str], *, report: bool = True) -> dict[str, Path]:
    """Writes ``suite.json``, ``suite.csv``, ``trajectories.npz`` and (with `report`)
    ``report.html`` into `out`; returns their paths by kind."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {
        "json": folder / "suite.json",
        "csv": folder / "suite.csv",
        "trajectories": folder / "trajectories.npz",
    }
    rows = res.doc["rows"]
    columns: list[str] = []
    for r in rows:
        for k in r:
            if k not in columns:
                columns.append(k)
    with open(paths["csv"], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([_csv_value(r.get(c)) for c in columns])
    arrays: dict[str, Any] = {k.replace("/", "__"): v for k, v in res.trajectories.items()}
    np.savez_compressed(paths["trajectories"], **arrays)
    if report:
        from radhar.bench import report as report_mod

        t0 = time.perf_counter()
        paths["report"] = report_mod.write_report(res, folder / "report.html")
        res.doc["timing"]["report_s"] = time.perf_counter() - t0
    paths["json"].write_text(json.dumps(res.doc, indent=1) + "\n")
    return paths
