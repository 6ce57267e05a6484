"""The result tables of a suite, printed with rich (:func:`print_tables`)."""

from __future__ import annotations

import sys
from typing import Any

from radhar.bench.suite.results import Results

#: Metrics shown in the printed tables and summarised, in this order, where present
#: (every metric of the core is kept in the rows): name -> (header, unit, format).
TABLE_METRICS: dict[str, tuple[str, str, str]] = {
    "completion_time": ("time", "s", "{:.1f}"),
    "collisions": ("collisions", "", "{:.0f}"),
    "min_clearance": ("clear.", "m", "{:.3f}"),
    "path_length": ("path", "m", "{:.1f}"),
    "effort": ("effort", "N", "{:.2f}"),
    "disagreement": ("disagr.", "", "{:.3f}"),
    "interventions": ("interv.", "", "{:.1f}"),
    "intervention_time": ("interv. t", "s", "{:.1f}"),
    "intervention_strength": ("interv. str.", "", "{:.3f}"),
    "guidance_force": ("guid. F", "N", "{:.2f}"),
    "recognition_top1": ("rec. top-1", "", "{:.3f}"),
    "recognition_mass": ("rec. mass", "", "{:.3f}"),
    "recognition_top1_within": ("rec. top-1 δ", "", "{:.3f}"),
    "recognition_mass_within": ("rec. mass δ", "", "{:.3f}"),
    "recognition_command_error": ("rec. cmd err", "", "{:.3f}"),
    "recognition_blocked": ("rec. blocked", "", "{:.1f}"),
}


def _fmt(v: Any, spec: str = "{:.2f}") -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return spec.format(v)
    return str(v)


#: Columns of the printed per-policy tables: outcomes, then what the assistance did.
_OUTCOME_COLUMNS = ("completion_time", "collisions", "min_clearance", "path_length")
_ASSIST_COLUMNS = tuple(m for m in TABLE_METRICS if m not in _OUTCOME_COLUMNS)


def print_tables(res: Results, console: Any = None) -> None:
    """Prints the result tables with rich: Table I, success per driver × policy, the
    outcomes and the assistance's metrics per policy, the timing."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    # Wide enough for Table I's ten runs when the output is a file or a pipe.
    console = console or Console(width=None if sys.stdout.isatty() else 140)
    doc = res.doc
    t1 = doc.get("table1")
    if t1:
        n = max(len(c["times"]) for c in t1.values())
        t = Table(
            title=escape(
                "Table I: backwards into the elevator, time of each run [s] (× failed: its duration)"
            ),
            caption="; ".join(f"{cond}: {c['what']}" for cond, c in t1.items()),
        )
        t.add_column("type")
        for k in range(n):
            t.add_column(str(k + 1), justify="right")
        for col in ("avg", "std", "collisions", "successes"):
            t.add_column(col, justify="right")
        for cond, c in t1.items():
            cells = [
                f"{tt:.1f}" if ok else f"×{tt:.1f}" if tt is not None else "×"
                for tt, ok in zip(c["times"], c["succeeded"])
            ]
            cells += [""] * (n - len(cells))
            t.add_row(
                cond,
                *cells,
                _fmt(c["mean"], "{:.1f}"),
                _fmt(c["stdev"], "{:.1f}"),
                str(c["collisions"]),
                f"{c['successes']}/{c['runs']}",
            )
        console.print(t)

    summary = doc["summary"]
    dp = summary["by_driver_policy"]
    if dp:
        policies = list(dict.fromkeys(r["policy"] for r in dp))
        drivers = list(dict.fromkeys(r["driver"] for r in dp))
        cell = {(r["driver"], r["policy"]): r for r in dp}
        t = Table(title=escape("Success per driver and policy [% of runs] (runs with a collision)"))
        t.add_column("driver")
        for p in policies:
            t.add_column(p, justify="right")
        for d in drivers:
            t.add_row(
                d,
                *[
                    f"{100 * cell[d, p]['success_rate']:.0f} ({cell[d, p]['collided']})"
                    if (d, p) in cell
                    else "–"
                    for p in policies
                ],
            )
        console.print(t)

    bp = summary["by_policy"]
    for title, columns, lead in (
        (
            "Outcomes per policy (means over every scenario, driver and seed; collisions: total)",
            _OUTCOME_COLUMNS,
            True,
        ),
        ("What the assistance did, per policy (means)", _ASSIST_COLUMNS, False),
    ):
        shown = [m for m in columns if any(r.get(m) is not None for r in bp)]
        if not bp or not shown:
            continue
        t = Table(title=title)
        t.add_column("policy")
        if lead:
            t.add_column("runs", justify="right")
            t.add_column("success", justify="right")
        for m in shown:
            head, unit, _ = TABLE_METRICS[m]
            t.add_column(escape(f"{head} [{unit}]") if unit else head, justify="right")
        for r in bp:
            first = [str(r["runs"]), f"{100 * r['success_rate']:.0f} %"] if lead else []
            t.add_row(r["policy"], *first, *[_fmt(r.get(m), TABLE_METRICS[m][2]) for m in shown])
        console.print(t)
    failures = doc.get("failures", [])
    if failures:
        t = Table(title=escape(f"Episodes that failed ({len(failures)} of {doc['episodes']}; no metrics)"))
        for col in ("scenario", "driver", "policy", "seed", "kind", "error"):
            t.add_column(col, overflow="fold")
        for f in failures:
            t.add_row(
                escape(str(f["scenario"])),
                escape(str(f["driver"])),
                escape(str(f["policy"])),
                str(f["seed"]),
                escape(str(f["error_kind"])),
                escape(str(f["error"])),
            )
        console.print(t)
    tm = doc["timing"]
    chair = doc["suite"].get("chair")
    if chair:
        fields = ", ".join(f"{k} {v}" for k, v in chair["fields"].items())
        by = {"--chair": "--chair", "suite": "the suite's", "scenarios": "each scenario's own"}[chair["by"]]
        console.print(escape(f"chair: {chair['preset']}{f' with {fields}' if fields else ''} ({by})"))
    console.print(
        f"{tm['episodes']} episodes in {tm['wall_s']:.1f} s on {tm['workers']} "
        f"{'workers' if tm['engine'] == 'local' else 'Ray CPUs'}: "
        f"{_fmt(tm['episodes_per_s_per_core'])} episodes/s per core, "
        f"{tm['simulated_s'] / tm['wall_s']:.0f} simulated s per wall s; "
        f"kernel path {doc.get('versions', {}).get('kernel', '?')}; digest {doc['digest']}"
        + (f"; {tm['episodes_resumed']} episodes kept from the journal" if tm.get("episodes_resumed") else "")
        + (f"; [bold red]{len(failures)} episodes failed[/]" if failures else "")
    )
