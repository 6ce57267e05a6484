"""The HTML report of a benchmark suite (:mod:`radhar.bench.suite`), with matplotlib plots.

One self-contained file (the figures are inline PNGs):

* the paper's Table I and Fig. 11 -- the elevator experiment's runs of each condition
  drawn over the map (solid: succeeded, dashed and ×: failed);
* outcomes per driver and policy -- success rate and collided runs (heat maps), and
  the assistance's metrics per policy (effort [N], disagreement, interventions, ...);
* trajectories per condition -- per scenario, one panel per policy, the first seed's
  run of every driver over the map;
* force fields and posteriors at chosen moments (the suite's ``report.moments``): the
  paper's Fig. 10 (the haptic guidance over the joystick's workspace) and Fig. 2 (the
  plans shaded by the recognised posterior) at those instants of an episode;
* the summary tables per driver × policy and per scenario × policy.

Example::

    from radhar.bench import report, suite
    res = suite.run_suite(suite.load_suite("quick"))
    report.write_report(res, "report.html")
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import radhar
from radhar import sim

__all__ = ["moment_figures", "write_report"]

_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1200px; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { background: #f0f0f0; }
img { max-width: 100%; }
code { background: #f4f4f4; padding: 0 0.2em; }
.small { color: #666; font-size: 0.85em; }
"""


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _png(fig: Any, dpi: int = 80) -> str:
    """The figure as an inline ``<img>`` (PNG, base64); closes it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    _plt().close(fig)
    return f'<img src="data:image/png;base64,{base64.b64encode(buf.getvalue()).decode()}">'


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return html.escape(str(v))


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_fmt(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _world(file: str) -> radhar.World:
    return radhar.World(sim.load_scenario(file), 0.02)


def _draw_map(ax: Any, world: radhar.World, scen: radhar.Scenario) -> None:
    """The world's occupancy in grey, the start (green) and the goals (blue) [m]."""
    xmin, ymin, xmax, ymax = world.extent
    ax.imshow(
        world.occupancy,
        origin="lower",
        extent=(xmin, xmax, ymin, ymax),
        cmap="Greys",
        vmin=0,
        vmax=1.4,
        interpolation="nearest",
    )
    x, y, th = scen.start
    ax.plot([x], [y], "o", color="tab:green", ms=5)
    ax.arrow(x, y, 0.3 * math.cos(th), 0.3 * math.sin(th), color="tab:green", width=0.02)
    for g in scen.to_dict()["goals"]:
        p = g["pose"]
        ax.plot([p["x"]], [p["y"]], "*", color="tab:blue", ms=9)
    ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]")


def _draw_runs(ax: Any, runs: Sequence[tuple[Mapping[str, Any], np.ndarray]], color: Any = None) -> None:
    cmap = _plt().get_cmap("tab10")
    for k, (row, traj) in enumerate(runs):
        if len(traj) == 0:
            continue
        c = color if color is not None else cmap(k % 10)
        ok = bool(row.get("success"))
        ax.plot(traj[:, 1], traj[:, 2], "-" if ok else "--", color=c, lw=1.0, alpha=0.85)
        if not ok:
            ax.plot(traj[-1, 1], traj[-1, 2], "x", color="tab:red", ms=6)


def _zoom(ax: Any, trajs: Sequence[np.ndarray], world: radhar.World, margin: float = 0.8) -> None:
    pts = [t[:, 1:3] for t in trajs if len(t)]
    xmin, ymin, xmax, ymax = world.extent
    if not pts:
        return
    allp = np.concatenate(pts)
    lo, hi = allp.min(axis=0) - margin, allp.max(axis=0) + margin
    ax.set_xlim(max(xmin, lo[0]), min(xmax, hi[0]))
    ax.set_ylim(max(ymin, lo[1]), min(ymax, hi[1]))


def _scenario_file(doc: Mapping[str, Any], name: str) -> str | None:
    entry = doc.get("scenario_files", {}).get(name)
    return None if entry is None else str(entry["file"])


def _table1_section(res: Any) -> str:
    doc = res.doc
    t1 = doc.get("table1")
    if not t1:
        return ""
    n = max(len(c["times"]) for c in t1.values())
    rows = []
    for cond, c in t1.items():
        cells = [
            (f"{t:.1f}" if ok else f"× {t:.1f}") if t is not None else "×"
            for t, ok in zip(c["times"], c["succeeded"])
        ]
        cells += [""] * (n - len(cells))
        rows.append(
            [
                f"{cond}: {c['what']}",
                *cells,
                c["mean"],
                c["stdev"],
                c["collisions"],
                f"{c['successes']}/{c['runs']}",
            ]
        )
    header = ["condition", *[str(k + 1) for k in range(n)], "avg [s]", "std [s]", "collisions", "successes"]
    out = ["<h2>The elevator experiment (the paper's Table I and Fig. 11)</h2>"]
    out.append(
        "<p>Backwards into the elevator from the fixed start; the time of each run [s] "
        "(× a failed run: its duration), the mean and standard deviation over the successful runs.</p>"
    )
    out.append(_table(header, rows))
    scen_name = next((r["scenario"] for r in doc["rows"] if r["part"] == "table1"), None)
    file = None if scen_name is None else _scenario_file(doc, scen_name)
    if file is not None:
        plt = _plt()
        scen, world = sim.load_scenario(file), _world(file)
        fig, axes = plt.subplots(
            1, len(t1), figsize=(5 * len(t1), 4.2), constrained_layout=True, squeeze=False
        )
        for ax, (cond, c) in zip(axes[0], t1.items()):
            runs = [
                (r, res.trajectories.get(r["key"], np.empty((0, 4))))
                for r in doc["rows"]
                if r["part"] == "table1" and r["condition"] == cond
            ]
            _draw_map(ax, world, scen)
            _draw_runs(ax, runs)
            _zoom(ax, [t for _, t in runs], world)
            ax.set_title(f"{cond}: {c['what']}\n{c['successes']}/{c['runs']} succeeded", fontsize=9)
        out.append(_png(fig))
        out.append(
            "<p class='small'>Solid: succeeded; dashed, ending in ×: failed (collided or timed out).</p>"
        )
    return "\n".join(out)


def _heat(
    ax: Any,
    data: np.ndarray,
    rows: Sequence[str],
    cols: Sequence[str],
    title: str,
    fmt: str,
    cmap: str,
    vmax: float,
) -> Any:
    im = ax.imshow(data, cmap=cmap, aspect="auto", vmin=0, vmax=vmax)
    ax.set_xticks(range(len(cols)), cols, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(rows)), rows, fontsize=8)
    for i in range(len(rows)):
        for j in range(len(cols)):
            if not np.isnan(data[i, j]):
                dark = cmap == "Reds" and data[i, j] > 0.6 * vmax
                ax.text(
                    j,
                    i,
                    fmt.format(data[i, j]),
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="w" if dark else "k",
                )
    ax.set_title(title, fontsize=10)
    return im


def _outcomes_section(res: Any) -> str:
    from radhar.bench.suite import TABLE_METRICS

    summary = res.doc["summary"]
    dp = summary["by_driver_policy"]
    if not dp:
        return ""
    plt = _plt()
    drivers = list(dict.fromkeys(r["driver"] for r in dp))
    policies = list(dict.fromkeys(r["policy"] for r in dp))
    cell = {(r["driver"], r["policy"]): r for r in dp}

    def grid(field: str) -> np.ndarray:
        a = np.full((len(drivers), len(policies)), np.nan)
        for i, d in enumerate(drivers):
            for j, p in enumerate(policies):
                v = cell.get((d, p), {}).get(field)
                if v is not None:
                    a[i, j] = float(v)
        return a

    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 0.45 * len(drivers) + 2.5), constrained_layout=True)
    im = _heat(
        a, 100 * grid("success_rate"), drivers, policies, "success [% of runs]", "{:.0f}", "RdYlGn", 100.0
    )
    fig.colorbar(im, ax=a, shrink=0.8)
    runs = grid("runs")
    im = _heat(
        b,
        grid("collided") / runs,
        drivers,
        policies,
        "runs with a collision [fraction]",
        "{:.2f}",
        "Reds",
        1.0,
    )
    fig.colorbar(im, ax=b, shrink=0.8)
    out = ["<h2>Outcomes per driver and policy</h2>", _png(fig)]
    sp = summary.get("by_scenario_policy", [])
    if sp:
        scenarios = list(dict.fromkeys(r["scenario"] for r in sp))
        by = {(r["scenario"], r["policy"]): r for r in sp}
        rate = np.full((len(scenarios), len(policies)), np.nan)
        for i, sc in enumerate(scenarios):
            for j, p in enumerate(policies):
                if (sc, p) in by:
                    rate[i, j] = 100 * float(by[sc, p]["success_rate"])
        fig, ax = plt.subplots(figsize=(7, 0.45 * len(scenarios) + 2.2), constrained_layout=True)
        im = _heat(
            ax, rate, scenarios, policies, "success per scenario [% of runs]", "{:.0f}", "RdYlGn", 100.0
        )
        fig.colorbar(im, ax=ax, shrink=0.8)
        out.append(_png(fig))

    bp = summary["by_policy"]
    shown = [m for m in TABLE_METRICS if any(r.get(m) is not None for r in bp)]
    if shown:
        cols = 4
        nrow = math.ceil(len(shown) / cols)
        fig, axes = plt.subplots(nrow, cols, figsize=(13, 2.8 * nrow), constrained_layout=True, squeeze=False)
        for ax, m in zip(axes.ravel(), shown):
            unit = TABLE_METRICS[m][1]
            vals = [np.nan if r.get(m) is None else float(r[m]) for r in bp]
            ax.bar(range(len(bp)), vals, color="tab:blue")
            ax.set_xticks(range(len(bp)), [r["policy"] for r in bp], rotation=30, ha="right", fontsize=7)
            ax.set_title(f"{m} [{unit}]" if unit else m, fontsize=9)
        for ax in axes.ravel()[len(shown) :]:
            ax.axis("off")
        out.append("<p>Means per policy over every scenario, driver and seed:</p>")
        out.append(_png(fig))
    return "\n".join(out)


def _trajectories_section(res: Any) -> str:
    doc = res.doc
    grid_rows = [r for r in doc["rows"] if r["part"] == "grid"]
    if not grid_rows:
        return ""
    plt = _plt()
    scenarios = list(dict.fromkeys(r["scenario"] for r in grid_rows))
    policies = list(dict.fromkeys(r["policy"] for r in grid_rows))
    drivers = list(dict.fromkeys(r["driver"] for r in grid_rows))
    first_seed = min(r["seed"] for r in grid_rows)
    cmap = plt.get_cmap("tab10")
    colour = {d: cmap(k % 10) for k, d in enumerate(drivers)}
    out = [
        "<h2>Trajectories per condition</h2>",
        (
            f"<p>Seed {first_seed}: every driver's run (colour) under each policy; "
            "dashed, ending in ×: failed.</p>"
        ),
    ]
    for s in scenarios:
        file = _scenario_file(doc, s)
        if file is None:
            continue
        scen, world = sim.load_scenario(file), _world(file)
        ncol = min(3, len(policies))
        nrow = math.ceil(len(policies) / ncol)
        fig, axes = plt.subplots(
            nrow, ncol, figsize=(5 * ncol, 3.6 * nrow), constrained_layout=True, squeeze=False
        )
        for ax, p in zip(axes.ravel(), policies):
            _draw_map(ax, world, scen)
            trajs = []
            for d in drivers:
                for r in grid_rows:
                    if (
                        r["scenario"] == s
                        and r["policy"] == p
                        and r["driver"] == d
                        and r["seed"] == first_seed
                    ):
                        t = res.trajectories.get(r["key"], np.empty((0, 4)))
                        _draw_runs(ax, [(r, t)], color=colour[d])
                        trajs.append(t)
            ax.set_title(f"{s}, {p}", fontsize=9)
        for ax in axes.ravel()[len(policies) :]:
            ax.axis("off")
        handles = [plt.Line2D([], [], color=colour[d], label=d) for d in drivers]
        fig.legend(handles=handles, loc="outside right upper", fontsize=7)
        out.append(f"<h3>{html.escape(s)}</h3>")
        out.append(_png(fig))
    return "\n".join(out)


def moment_figures(moment: Any, config: Mapping[str, Any] | None = None) -> list[tuple[str, Any, Any]]:
    """For a :class:`radhar.bench.suite.Moment`: the episode stepped with a plan filter
    following the joystick (:class:`radhar.recognition.PlanFollower`: plan assistance's
    own filter where the policy runs one, else one with the episode's own models), on
    the suite's configuration `config` (its chair among it) under the moment's policy;
    at each chosen instant, the caption, the paper's Fig. 10 (force field) and Fig. 2
    (plans and posterior)."""
    from radhar import plots, recognition

    # The suite's configuration (`config`: its chair among it) under the policy's.
    cfg = sim.merge_config(config or {}, moment.policy.config)
    params = dict(moment.driver.params)
    scen = sim.load_scenario(moment.scenario.file)
    _, table = sim.configure(scen, cfg)
    times = list(moment.times)
    if moment.fractions:
        ep = sim.make_episode(scen, driver=params, seed=moment.seed, config=cfg, table=table)
        ep.run()
        times += [f * ep.time for f in moment.fractions]
    times = sorted(times)
    ep = sim.make_episode(scen, driver=params, seed=moment.seed, config=cfg, table=table)
    full = json.loads(ep.config())
    guidance = None
    if isinstance(full.get("haptic"), Mapping):
        try:
            guidance = radhar.HapticGuidance(full["haptic"])
        except ValueError:
            guidance = None
    dt = 1.0 / float(full["tick_hz"])
    # The filter that acts where plan assistance runs, the default one beside it otherwise.
    follower = recognition.PlanFollower.for_episode(ep, table.paths, keep=False)
    snaps: list[tuple[float, dict[str, Any], np.ndarray, np.ndarray]] = []
    poses: list[list[float]] = []
    pending = list(times)
    status = "running"
    while status == "running" and (pending or snaps):
        r = ep.step(plans=True)
        status = r["status"]
        free = np.asarray(r["plans"], dtype=np.float32)
        post = follower.follow(ep, r, dt)
        poses.append(list(r["pose"]))
        while pending and (r["t"] >= pending[0] - 1e-9 or status != "running"):
            pending.pop(0)
            snaps.append(
                (
                    float(r["t"]),
                    {"pose": r["pose"], "plans": free, "k": len(poses) - 1},
                    ep.local_cells().copy(),
                    np.array(post, copy=True),
                )
            )
        if not pending and len(poses) - snaps[-1][1]["k"] > 200:
            break
    figures = []
    for t, rec, cells, post in snaps:
        x0, y0, th = rec["pose"]
        c, s = math.cos(th), math.sin(th)
        xy = np.asarray(poses[rec["k"] :])[:, :2] - (x0, y0)
        future = np.c_[c * xy[:, 0] + s * xy[:, 1], -s * xy[:, 0] + c * xy[:, 1]]
        f10 = plots.force_field_figure(table, cells, rec["plans"], guidance=guidance)
        f2 = plots.plans_figure(table, cells, rec["plans"], post, future=future)
        caption = (
            f"{scen.name}, driver {moment.driver.name}, policy {moment.policy.name}, seed {moment.seed}: "
            f"t = {t:.2f} s"
        )
        figures.append((caption, f10, f2))
    return figures


def _moments_section(res: Any) -> str:
    moments = getattr(res.suite, "moments", [])
    if not moments:
        return ""
    out = [
        "<h2>Force fields and posteriors at chosen moments</h2>",
        (
            "<p>The paper's Fig. 10 (the collision-free paths and the haptic guidance over the "
            "joystick's workspace) and Fig. 2 (the plans shaded by the posterior the recognition "
            "gives, with the path the chair drove next), robot frame.</p>"
        ),
    ]
    for m in moments:
        for caption, f10, f2 in moment_figures(m, getattr(res.suite, "config", None)):
            out.append(f"<h3>{html.escape(caption)}</h3>")
            out.append(_png(f10))
            out.append(_png(f2))
    return "\n".join(out)


def _summary_tables(res: Any) -> str:
    from radhar.bench.suite import TABLE_METRICS

    out = []
    for key, by, title in (
        ("by_driver_policy", ("driver", "policy"), "Per driver and policy"),
        ("by_scenario_policy", ("scenario", "policy"), "Per scenario and policy"),
    ):
        rows = res.doc["summary"].get(key, [])
        if not rows:
            continue
        shown = [m for m in TABLE_METRICS if m != "collisions" and any(r.get(m) is not None for r in rows)]
        header = [*by, "runs", "failed", "success", "collisions", "collided runs"]
        header += [f"{m} [{TABLE_METRICS[m][1]}]" if TABLE_METRICS[m][1] else m for m in shown]
        body = [
            [
                *(r[b] for b in by),
                r["runs"],
                r.get("errors", 0),
                f"{100 * r['success_rate']:.0f} %",
                r["collisions"],
                r["collided"],
            ]
            + [r.get(m) for m in shown]
            for r in rows
        ]
        out.append(f"<h2>{title}</h2>")
        out.append(_table(header, body))
    return "\n".join(out)


def _failures_section(res: Any) -> str:
    """The episodes that failed (a driver that raised, hung or moved the joystick out of
    range): counted in the runs as unsuccessful, listed here with their errors."""
    failures = res.doc.get("failures", [])
    if not failures:
        return ""
    header = ["scenario", "driver", "policy", "seed", "kind", "error"]
    body = [[f[k] for k in ("scenario", "driver", "policy", "seed", "error_kind", "error")] for f in failures]
    return "\n".join(
        [
            f"<h2 class='failed'>Episodes that failed: {len(failures)} of {res.doc['episodes']}</h2>",
            "<p>Counted among the runs, as unsuccessful, without metrics.</p>",
            _table(header, body),
        ]
    )


def write_report(res: Any, path: str | os.PathLike[str]) -> Path:
    """Writes the self-contained HTML report of a suite's :class:`~radhar.bench.suite.Results`."""
    doc = res.doc
    tm = doc["timing"]
    v = doc["versions"]
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>radhar bench: {html.escape(doc['suite']['name'])}</title><style>{_CSS}</style></head><body>",
        f"<h1>radhar benchmark of navigation assistance: suite <code>{html.escape(doc['suite']['name'])}</code></h1>",
        f"<p>{html.escape(doc['suite']['definition'].get('description', ''))}</p>",
        (
            f"<p class='small'>{doc['episodes']} episodes; radhar {html.escape(v['radhar'])}, Python "
            f"{html.escape(v['python'])}, numpy {html.escape(v['numpy'])}, {html.escape(v['platform'])}; "
            f"rows digest <code>{doc['digest'][:16]}</code>; {tm['wall_s']:.1f} s on {tm['workers']} "
            f"{'workers' if tm['engine'] == 'local' else 'Ray CPUs'} "
            f"({_fmt(tm['episodes_per_s_per_core'], 2)} episodes/s per core).</p>"
        ),
        _failures_section(res),
        _table1_section(res),
        _outcomes_section(res),
        _trajectories_section(res),
        _moments_section(res),
        _summary_tables(res),
        "</body></html>",
    ]
    out = Path(path)
    out.write_text("\n".join(p for p in parts if p))
    return out
