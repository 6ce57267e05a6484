"""``radhar bench recognition``: the cost of one recognition update and its quality.

The update: one :meth:`radhar.PlanFilter.update` over the paper's 1000 plans with the
collision-free times of a real scene (the scan-built grid of the corridor scenario),
timed in the core, one thread; median of ``--repeats``. Quality: simulated drives of
the driver groups on the built-in scenarios, filtered tick by tick and scored against
the plan each driver meant (:func:`radhar.recognition.score`).

With ``--out``, it also draws the paper's Fig. 2 for one tick of an expert's drive
(``fig2_plans.png``).

For the spastic driver and the driver who cannot turn left, a learned model (user
model and prior, :func:`radhar.learn.fit` on a recorded home-tour calibration drive of
the same group) is scored beside the default one (rows with ``"model": "learned"``;
the default is :func:`radhar.recognition.default_user_model`, the fitted ordinary
hand, not the broader model the assistance acts with),
and the update is timed with it; ``--no-learned`` (or ``--quick``) skips that.

JSON (``--json``)::

    {"update_us": {"min", "median", "max"}, "update_model", "plans",
     "update_us_by_width": [{"width", "median"}, ...],
     "drivers": [{"name", "scenario", "model", "top1", "top5", "true_plan_mass",
                  "log_loss", "top1_within", "top5_within", "mass_within",
                  "command_error", "delta", "ticks", "blocked_ticks"}, ...],

The scores are :func:`radhar.recognition.score`'s, pooled per scored tick over the
seeds: ticks where every plan was blocked are counted apart (``blocked_ticks``) and in
no score; ``_within`` scores and ``command_error`` are in command space (deflections
normalised by the chair's limits, tolerance ``delta``).
     "kernel", "machine": {"cpu"}}

``kernel`` is the path the drives' collision queries ran (``RADHAR_KERNEL`` picks
another); the update itself runs none.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import radhar
from radhar import recognition, sim
from radhar.bench import _args
from radhar.bench.collision import cpu_name
from radhar.io.outputs import check_folder

DRIVERS = ("expert", "starter", "spastic", "tremor", "no_left_turn")
#: Driver groups that also get a learned model (the issue's cases).
LEARNED = ("spastic", "no_left_turn")
#: Kernel widths of the transition prior [deflection] at which the update is also
#: timed (``update_us_by_width``).
WIDTHS = (0.08, 0.25, 0.5)
#: Seed of the calibration drives (the scored drives use 0, 1, ...).
CALIBRATION_SEED = 100
SCENARIOS = ("doorway", "home_tour")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Adds the benchmark's options to ``p``."""
    p.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    p.add_argument("--out", type=Path, help="also write recognition.json into this folder")
    p.add_argument("--force", action="store_true", help="overwrite results already in --out")
    p.add_argument("--repeats", type=_args.count, default=2000, help="timed updates (default 2000)")
    p.add_argument("--seeds", type=_args.count, default=2, help="drives per driver and scenario (default 2)")
    p.add_argument("--quick", action="store_true", help="one scenario, two drivers, one seed, no learning")
    p.add_argument(
        "--specificity",
        action="store_true",
        help="only the specificity table: a model learned on each of four drivers, scored on each (minutes)",
    )
    p.add_argument(
        "--fit-default",
        action="store_true",
        help="only fit the default user model on the expert's drives and print it beside the core's",
    )
    p.add_argument(
        "--no-learned",
        action="store_true",
        help="skip the learned models (each needs a recorded calibration drive and a GP fit: minutes)",
    )


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Runs the benchmark; returns the results dict."""
    if args.repeats < 1 or args.seeds < 1:
        raise ValueError("--repeats and --seeds must be at least 1")
    table = sim.default_table()
    ep = sim.make_episode("corridor", table=table)
    for _ in range(100):
        rec = ep.step(plans=True)
    free = np.asarray(rec["plans"], dtype=np.float32)
    drivers: tuple[str, ...] = DRIVERS
    scenarios: tuple[str, ...] = SCENARIOS
    seeds = range(args.seeds)
    if args.quick:
        drivers, scenarios, seeds = ("expert", "spastic"), ("doorway",), range(1)
    # Learned models: one per driver group, from its own calibration drive.
    learned = {} if args.quick or args.no_learned else {d: calibrate(d, table) for d in LEARNED}
    timed_model = next(iter(learned.values()), None)
    f = recognition.make_filter(
        table.paths,
        None if timed_model is None else timed_model["user_model"],
        None if timed_model is None else timed_model["prior"],
    )
    f.update((0.5, 0.1), free, 0.01)
    us = f.time_updates((0.5, 0.1), free, 0.01, args.repeats)
    # The prior's kernel width does not change the cost (a product per axis on the
    # paper's grid of plans): the default models, with the kernel at each width.
    by_width = []
    for w in WIDTHS:
        fw = recognition.make_filter(table.paths, None, {**recognition.default_prior(), "width": [w, w]})
        fw.update((0.5, 0.1), free, 0.01)
        uw = fw.time_updates((0.5, 0.1), free, 0.01, max(1, args.repeats // 4))
        by_width.append({"width": w, "median": float(np.median(uw))})
    rows = []
    for scen in scenarios:
        for d in drivers:
            models: list[tuple[str, Any]] = [("default", None)]
            if d in learned:
                models.append(("learned", learned[d]))
            for name, doc in models:
                runs = [
                    sim.recognise_drive(
                        scen,
                        driver=d,
                        seed=s,
                        table=table,
                        user_model=recognition.default_user_model() if doc is None else doc["user_model"],
                        prior=None if doc is None else doc["prior"],
                    )
                    for s in seeds
                ]
                rows.append(pool(runs, {"name": d, "scenario": scen, "model": name}))
    return {
        "update_us": {"min": float(us.min()), "median": float(np.median(us)), "max": float(us.max())},
        "update_model": "default" if timed_model is None else "learned",
        "update_us_by_width": by_width,
        "plans": len(table),
        "drivers": rows,
        # The update runs no kernel path of its own; the drives' queries do.
        "kernel": radhar.kernel(),
        "machine": {"cpu": cpu_name()},
    }


#: The scores :func:`pool` weighs by scored ticks.
SCORES = (
    "top1",
    "top5",
    "true_plan_mass",
    "log_loss",
    "top1_within",
    "top5_within",
    "mass_within",
    "command_error",
)


def pool(runs: list[dict[str, Any]], row: dict[str, Any]) -> dict[str, Any]:
    """`row` with the scores of `runs` (:func:`radhar.recognition.score` each) pooled
    per scored tick, and their scored and blocked ticks summed."""
    ticks = sum(r["ticks"] for r in runs)
    out = {**row, "ticks": ticks, "blocked_ticks": sum(r["blocked_ticks"] for r in runs)}
    out["delta"] = runs[0]["delta"]
    for key in SCORES:
        have = [r for r in runs if r[key] is not None]
        out[key] = sum(r[key] * r["ticks"] for r in have) / ticks if have and ticks else None
    return out


def calibrate(driver: str | dict[str, Any], table: Any) -> dict[str, Any]:
    """The learned model of a driver (a group name or parameters): a recorded
    calibration drive (the home tour, seed :data:`CALIBRATION_SEED`, apart from the
    scored drives' seeds), fitted with :func:`radhar.learn.fit`."""
    from radhar import learn

    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "calibration.mcap"
        sim.run_episode(
            "home_tour",
            driver=driver,
            seed=CALIBRATION_SEED,
            log=log,
            plans_every=1,
            table=table,
            config={"stop_on_collision": False},
        )
        return learn.fit(log)


#: The drivers of the specificity table (``--specificity``): the expert, two groups
#: with physical limits, and a driver on a distorted joystick that no group has: a
#: stick rotated by 15° to the right whose signal comes in steps of 0.1 (a worn,
#: coarse controller; ``coarse_rotated`` of the ``signal_maps`` suite), which the
#: driver's hand adapts to as a person does.
SPECIFIC: dict[str, Any] = {
    "expert": "expert",
    "spastic": "spastic",
    "no_left_turn": "no_left_turn",
    "coarse_rotated": {"signal_rotation": -0.2618, "signal_step": 0.1},
}
#: The impaired drivers of the table, whose own model must beat the default.
IMPAIRED = ("spastic", "no_left_turn", "coarse_rotated")
#: How much better than the default an impaired driver's own model must recognise
#: (top-1 within δ) [1], and how much worse than the default any learned model may
#: be on the expert.
GAIN, EXPERT_SLACK = 0.20, 0.02


def _driver(spec: str | dict[str, Any]) -> str | dict[str, Any]:
    return spec if isinstance(spec, str) else {**sim.driver_params("expert"), **spec}


def specificity(
    table: Any, *, seeds: range = range(2), scenarios: tuple[str, ...] = SCENARIOS
) -> dict[str, Any]:
    """Models learned on each driver of :data:`SPECIFIC` (its own calibration drive,
    :func:`calibrate`), and the default, each scored on every driver's drives
    (`scenarios` × `seeds`, none of them fitted on), pooled per scored tick; with the
    issue's checks: on every driver its own model is best (top-1 within δ), an
    impaired driver's own model beats the default by :data:`GAIN` with a lower log
    loss, and no learned model is worse than the default on the expert by more than
    :data:`EXPERT_SLACK`."""
    models: dict[str, Any] = {"default": None}
    for name, spec in SPECIFIC.items():
        models[name] = calibrate(_driver(spec), table)
    cells = []
    for driver, spec in SPECIFIC.items():
        for model, doc in models.items():
            runs = [
                sim.recognise_drive(
                    scen,
                    driver=_driver(spec),
                    seed=s,
                    table=table,
                    user_model=recognition.default_user_model() if doc is None else doc["user_model"],
                    prior=None if doc is None else doc["prior"],
                )
                for scen in scenarios
                for s in seeds
            ]
            cells.append(pool(runs, {"driver": driver, "model": model}))
    at = {(c["driver"], c["model"]): c for c in cells}
    checks = []
    for driver in SPECIFIC:
        own, default = at[(driver, driver)], at[(driver, "default")]
        best = max((m for m in models if m != "default"), key=lambda m: at[(driver, m)]["top1_within"])
        checks.append(
            {"check": f"{driver}: its own model is the best learned one", "ok": best == driver, "best": best}
        )
        if driver in IMPAIRED:
            gain = own["top1_within"] - default["top1_within"]
            checks.append(
                {
                    "check": f"{driver}: own model beats the default by ≥ {GAIN} top-1 within δ, lower log loss",
                    "ok": gain >= GAIN and own["log_loss"] < default["log_loss"],
                    "gain": gain,
                    "log_loss": [own["log_loss"], default["log_loss"]],
                }
            )
    # Read as written: every learned model, the other drivers' included (which
    # specificity expects to be worse on the expert); the expert's own beside it.
    default_expert = at[("expert", "default")]["top1_within"]
    worst = min((m for m in models if m != "default"), key=lambda m: at[("expert", m)]["top1_within"])
    loss = default_expert - at[("expert", worst)]["top1_within"]
    checks.append(
        {
            "check": f"expert: no learned model worse than the default by > {EXPERT_SLACK}",
            "ok": loss <= EXPERT_SLACK,
            "worst": worst,
            "loss": loss,
        }
    )
    own = default_expert - at[("expert", "expert")]["top1_within"]
    checks.append(
        {
            "check": f"expert: its own learned model not worse than the default by > {EXPERT_SLACK}",
            "ok": own <= EXPERT_SLACK,
            "loss": own,
        }
    )
    return {
        "models": list(models),
        "drivers": list(SPECIFIC),
        "cells": cells,
        "checks": checks,
        "diagnostics": {
            name: {
                "labels": doc["diagnostics"]["labels"],
                "mean_kept": doc["diagnostics"]["mean_kept"],
                "delay": doc["diagnostics"]["delay"],
                "outlier": doc["diagnostics"]["outlier"],
                "prior_at_bound": doc["diagnostics"]["prior"]["at_bound"],
                "spasm": doc["user_model"].get("spasm"),
            }
            for name, doc in models.items()
            if doc is not None
        },
    }


def specificity_report(res: dict[str, Any]) -> str:
    """The specificity table: top-1 within δ (log loss) of each model on each driver."""
    at = {(c["driver"], c["model"]): c for c in res["cells"]}
    width = max(len(m) for m in res["models"]) + 2
    lines = [
        "specificity: top-1 within δ (log loss) of each model (columns) on each driver's drives (rows)",
        f"{'driver':<16}" + "".join(f"{m:>{width + 8}}" for m in res["models"]),
    ]
    for d in res["drivers"]:
        lines.append(
            f"{d:<16}"
            + "".join(
                f"{at[(d, m)]['top1_within']:>{width}.3f} ({at[(d, m)]['log_loss']:4.2f})"
                for m in res["models"]
            )
        )
    for c in res["checks"]:
        extra = {k: v for k, v in c.items() if k not in ("check", "ok")}
        lines.append(f"  [{'met' if c['ok'] else 'NOT MET'}] {c['check']}  {extra}")
    for name, d in res["diagnostics"].items():
        a = d["labels"]["agreement"]
        lines.append(
            f"  {name}: labels ({d['labels']['source']}) name the meant plan on {a['exact']:.1%}, within δ "
            f"{a['within']:.1%}; lag {d['delay']:.2f} s; outliers {d['outlier']:.3f}; GP mean kept "
            f"{d['mean_kept']}; spasm state {d['spasm'] or 'none'}; prior on its bounds: "
            f"{d['prior_at_bound'] or 'none'}"
        )
    return "\n".join(lines)


#: Drives the fair default user model is fitted on (:func:`fit_default`): the
#: expert on each built-in recognition scenario, seeds apart from the scored ones.
DEFAULT_FIT_SEEDS = (200, 201, 202)


def fit_default(
    table: Any = None, *, driver: str = "expert", seeds: tuple[int, ...] = DEFAULT_FIT_SEEDS
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The parametric user model fitted on `driver`'s simulated drives of
    :data:`SCENARIOS` (seeds `seeds`) against the plans the driver meant
    (:func:`radhar.learn.fit_parametric`): every tick whose meant plan is known and
    free, the hand's lag, noise and outlier fraction. How the core's default user
    model (``radhar::recognition::UserModel::default``) was fitted, once; rerun with
    ``radhar bench recognition --fit-default``."""
    from radhar import learn

    table = table or sim.default_table()
    chair = learn.DEFAULT_CHAIR
    cmds_all = learn._commands(table.paths.array, chair)
    cmds, joy, prev = [], [], []
    dt = 0.01
    for scen in SCENARIOS:
        for seed in seeds:
            ep = sim.make_episode(scen, driver=driver, seed=seed, table=table)
            dt = 1.0 / float(json.loads(ep.config())["tick_hz"])
            last = None
            while True:
                rec = ep.step(plans=True)
                u = tuple(rec["joystick"])
                k = rec["intended_plan"]
                if k >= 0 and last is not None and rec["plans"][k] > 0.0:
                    cmds.append(cmds_all[k])
                    joy.append(u)
                    prev.append(last)
                last = u
                if rec["status"] != "running":
                    break
    return learn.fit_parametric(np.array(cmds), np.array(joy), np.array(prev), dt, chair=chair)


def report(res: dict[str, Any]) -> str:
    """The results as tables."""
    u = res["update_us"]
    head = (
        f"one update, {res['plans']} plans, {res['update_model']} model: median {u['median']:.1f} µs "
        f"(min {u['min']:.1f}, max {u['max']:.1f}); target ≤ 200 µs; "
        f"cpu {res['machine']['cpu']}, kernel path {res['kernel']}"
    )
    delta = next((r["delta"] for r in res["drivers"]), recognition.DEFAULT_DELTA)
    widths = ", ".join(f"{b['width']:g}: {b['median']:.1f} µs" for b in res.get("update_us_by_width", []))
    lines = [
        head,
        f"one update, default models, by the prior's kernel width: {widths}",
        "",
        (
            f"{'driver':<14} {'scenario':<10} {'model':<8} {'top-1':>6} {'top-5':>6} {'mass':>6} {'log loss':>8} "
            f"{'top-1 δ':>7} {'top-5 δ':>7} {'mass δ':>6} {'cmd err':>7} {'ticks':>6} {'blocked':>7}"
        ),
    ]

    def f(v: Any, spec: str) -> str:
        return "–".rjust(int(spec.split(".")[0][1:])) if v is None else format(v, spec)

    for r in res["drivers"]:
        lines.append(
            f"{r['name']:<14} {r['scenario']:<10} {r['model']:<8} {r['top1']:>6.3f} {r['top5']:>6.3f} "
            f"{r['true_plan_mass']:>6.3f} {r['log_loss']:>8.2f} {f(r['top1_within'], '>7.3f')} "
            f"{f(r['top5_within'], '>7.3f')} {f(r['mass_within'], '>6.3f')} {f(r['command_error'], '>7.3f')} "
            f"{r['ticks']:>6} {r['blocked_ticks']:>7}"
        )
    lines.append(
        "(per scored tick, weighted by ticks over seeds; chance top-1 = 1/plans; ties count against; "
        f"blocked ticks, where every plan was blocked, counted apart and in no score; δ = {delta} "
        "in deflections normalised by the chair's limits; cmd err: posterior-weighted distance to "
        "the meant plan's command)"
    )
    lines += [f"  {line}" for line in compare(res)]
    return "\n".join(lines)


def compare(res: dict[str, Any]) -> list[str]:
    """Learned against default, per driver and scenario: by how much."""
    rows = {(r["name"], r["scenario"], r["model"]): r for r in res["drivers"]}
    out = []
    for (name, scen, model), r in rows.items():
        d = rows.get((name, scen, "default"))
        if model != "learned" or d is None:
            continue
        out.append(
            f"learned vs default, {name} on {scen}: true-plan mass ×{r['true_plan_mass'] / d['true_plan_mass']:.2f}, "
            f"top-1 {r['top1'] - d['top1']:+.3f}, top-5 {r['top5'] - d['top5']:+.3f}, "
            f"top-1 within δ {_diff(r['top1_within'], d['top1_within'])}, "
            f"log loss {r['log_loss'] - d['log_loss']:+.2f}"
        )
    return out


def _diff(a: float | None, b: float | None) -> str:
    return "–" if a is None or b is None else f"{a - b:+.3f}"


def figure(path: Path, *, scenario: str = "doorway", tick: int = 400, ahead: int = 160) -> None:
    """Writes the paper's Fig. 2 for one tick of an expert's drive (see
    :func:`radhar.plots.plans_figure`): the plans, their posterior, the path driven next."""
    from radhar import plots

    table = sim.default_table()
    ep = sim.make_episode(scenario, table=table)
    follower = recognition.PlanFollower(table.paths, keep=False)
    poses, rec, post, cells = [], None, None, None
    for k in range(tick + ahead):
        r = ep.step(plans=True)
        follower.follow(ep, r, 0.01)
        poses.append(r["pose"])
        if k == tick:
            rec, post, cells = r, follower.posterior, ep.local_cells()
        if r["status"] != "running":
            break
    if rec is None or post is None or cells is None:
        raise ValueError(f"the {scenario} drive ended before tick {tick}")
    x0, y0, th = rec["pose"]
    c, s = np.cos(th), np.sin(th)
    xy = np.asarray(poses[tick:])[:, :2] - (x0, y0)
    future = np.c_[c * xy[:, 0] + s * xy[:, 1], -s * xy[:, 0] + c * xy[:, 1]]
    fig = plots.plans_figure(table, cells, np.asarray(rec["plans"]), post, future=future)
    fig.savefig(path, dpi=100)


def main(args: argparse.Namespace) -> int:
    """Entry point of ``radhar bench recognition``."""
    if args.specificity:
        if args.out is not None:
            check_folder(args.out, ("specificity.json",), force=args.force)
        spec = specificity(sim.default_table(), seeds=range(args.seeds))
        if args.out is not None:
            args.out.mkdir(parents=True, exist_ok=True)
            (args.out / "specificity.json").write_text(json.dumps(spec, indent=2))
        print(json.dumps(spec) if args.json else specificity_report(spec))
        return 0
    if args.fit_default:
        model, diag = fit_default()
        print(
            json.dumps(
                {"fitted": model, "core_default": recognition.default_user_model(), "fit": diag}, indent=2
            )
        )
        return 0
    if args.out is not None:  # before the work, not after it
        check_folder(args.out, ("recognition.json", "fig2_plans.png"), force=args.force)
    res = run(args)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "recognition.json").write_text(json.dumps(res, indent=2))
        figure(args.out / "fig2_plans.png")
    if args.json:
        print(json.dumps(res))
    else:
        print(report(res))
    return 0
