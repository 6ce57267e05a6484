"""Learning a driver's user model from their own driving (paper section II, ref. [8]).

From a calibration drive -- the driver follows a predefined sequence of destinations
(the ``home_tour`` scenario), so that afterwards the whole trajectory is known -- each
tick's joystick signal is paired with the local plan that best resembles the chair's
actual future path (the next :data:`MATCH_HORIZON` seconds: the chair's response to
every plan's command, compared pose by pose, heading included). A Gaussian process
(scikit-learn) regresses how the joystick signal departs from that plan's own
command on the plan's features: its normalised command (forward, turn) and its
collision-free time. Spasms and slips are separated from the GP's Gaussian noise by
hard EM, which also fits the user model's outlier fraction. The GP's predictive mean
and standard deviation, evaluated on every plan and band of collision-free time, are
exported to the core as a tabulated user model (:class:`radhar.PlanFilter` with
``{"kind": {"table": ...}}``), so that online use costs a table look-up per plan.

Model files are JSON with ``"radhar_model": 1``; :func:`load_model` refuses other
versions and files whose table does not fit the path set.

The transition prior's parameters are fitted so that the whole filter, a DBN over
the plans with the user model just fitted, best recognises the matched plans of the
calibration drive (:func:`fit_prior_filtered`: conditional maximum likelihood of the
plan sequence given the joystick); :func:`fit_prior` is the plain two-slice fit to
the matched sequence's transitions alone. Online adaptation, guarded, is
:class:`radhar.adaptation.AdaptiveRecogniser` (it refits with
:func:`fit_user_model` on a window of the drive).

Example::

    from radhar.learn import fit, save_model, evaluate

    doc = fit("calibration.mcap")
    save_model(doc, "model.json")
    print(evaluate("model.json", "drive.mcap"))
"""

from __future__ import annotations

import json
import math
import os
import warnings
from collections.abc import Mapping
from typing import Any, Callable, Union

import numpy as np
from threadpoolctl import threadpool_limits

import radhar
from radhar import _core, recognition

__all__ = [
    "BINS",
    "DEFAULT_CHAIR",
    "MATCH_HORIZON",
    "MODEL_VERSION",
    "ModelFileError",
    "chair_limits",
    "evaluate",
    "fit",
    "fit_delay",
    "fit_parametric",
    "fit_prior",
    "fit_prior_filtered",
    "fit_spasm",
    "fit_user_model",
    "label_agreement",
    "load_model",
    "match_arrays",
    "matched_plans",
    "route_plans",
    "save_model",
]

#: Version of the model files this build writes and reads.
MODEL_VERSION = 1
#: How far ahead the actual path is compared with each plan [s]. Short: over longer
#: stretches the driver changes plan (several times a second in the simulator), and
#: the match drifts from the plan meant now (measured on home-tour drives: 0.4 s
#: matches within about one plan step, 1.5 s within two to three).
MATCH_HORIZON = 0.4
#: Metres a radian of heading counts as when a plan is matched to the actual path
#: [m/rad]: without it, turning on the spot matches standing still.
HEADING_LENGTH = 0.5
#: Upper edges of the collision-free-time bands of the exported table [s].
BINS = (0.25, 0.5, 1.0, 2.0, 3.0, 1e9)
#: Smallest predictive standard deviation exported [deflection].
STD_FLOOR = 0.05
#: Shortest length scale of the GP over the plan features [1]: shorter ones learn
#: the label noise of the matching (which plan a stretch of path resembles) as if it
#: were the driver's habit, and do not carry over to another drive.
LENGTH_FLOOR = 0.5
#: Narrowest transition kernel the prior's fit may choose [deflection]: the
#: intention moves between neighbouring plans more often than the matched sequence
#: shows (in the simulator 5–7 times a second, by 0.06–0.1).
WIDTH_FLOOR = 0.08
#: Widest kernel [deflection]. It no longer costs time (the filter spreads the
#: posterior one axis at a time on a grid of plans, at any width), but the drives do
#: not pin the forward width down: the fit goes to whatever ceiling it is given (2.0
#: tried on the specificity drives: log loss 0.1-0.15 nat lower, top-1 within delta
#: the same or up to 0.03 lower). The ceiling is that prior's regulariser.
WIDTH_CEILING = 0.25
#: Fastest switch rate the prior's fit may choose [1/s].
SWITCH_CEILING = 20.0
#: Shortest free-time scale the prior's fit may choose [s].
FREE_SCALE_FLOOR = 0.01
#: Onset rates [1/s] and mean durations [s] a fitted spasm state may have.
SPASM_ONSET = (0.01, 5.0)
SPASM_DURATION = (0.05, 3.0)
#: A fitted spasm state is kept only if it lowers the calibration log loss by this [nat].
SPASM_GAIN = 0.01
#: The transition prior's fitted parameters, in the order of the fit's vector.
PRIOR_PARAMETERS = ("width[0]", "width[1]", "switch_rate", "free_scale")
#: A fitted log parameter this near its bound counts as on it [ln].
BOUND_MARGIN = 0.01
#: Hand lags tried by :func:`fit_delay` [s].
DELAYS = (0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.12, 0.15)
#: Residuals beyond this count as this much when the lag is fitted [deflection].
TRIM = 0.3
#: Hard-EM rounds that separate the driver's outliers (spasms, slips) from the GP's
#: Gaussian noise.
EM_ROUNDS = 4

PathLike = Union[str, "os.PathLike[str]"]


class ModelFileError(OSError):
    """A model file that cannot be used: the message names the file and what is wrong."""


def _open_log(log: Any) -> Any:
    """The episode log `log` (a path, or one already open). A recording cut short (its
    writer killed) gives its complete chunks, with a warning that says how much."""
    from radhar.io.episode_log import EpisodeLog

    if isinstance(log, EpisodeLog):
        return log
    opened = EpisodeLog.open(log, recover=True)
    if opened.recovered is not None:
        r = opened.recovered
        warnings.warn(
            f"{opened.path}: a cut recording; using the {len(opened.ticks)} ticks of its complete "
            f"chunks ({r['messages']} messages of a {r['bytes']}-byte file; {r['reason']})",
            stacklevel=3,
        )
    return opened


def _paths_of(log: Any) -> np.ndarray:
    paths = log.meta.get("paths")
    if not paths:
        raise ValueError(f"{log.path}: the log's meta has no 'paths' (record it with radhar.sim.run_episode)")
    return np.asarray(paths, dtype=np.float64)


#: The default chair's limits and motor response, when a log does not carry its own:
#: the core's (``radhar::sim::ChairParams::default``), not a copy of it.
DEFAULT_CHAIR: dict[str, float] = json.loads(_core.default_config())["chair"]


def chair_limits(chair: Mapping[str, float] | None = None) -> tuple[float, float, float]:
    """The chair's full-deflection limits (v_max [m/s], v_reverse_max [m/s],
    omega_max [rad/s]): `chair`'s own, the default chair's where it leaves one out."""
    c = {**DEFAULT_CHAIR, **(chair or {})}
    return (float(c["v_max"]), float(c["v_reverse_max"]), float(c["omega_max"]))


def _commands(paths: np.ndarray, chair: Mapping[str, float] | None = None) -> np.ndarray:
    """Each path's command as the joystick deflection (N, 2) that asks for it on
    `chair` (default :data:`DEFAULT_CHAIR`), clamped to [-1, 1]: the core's
    (``radhar::recognition::plan_commands``, the parametric user model's mean)."""
    return _core.plan_commands(radhar.PathSet(np.asarray(paths, dtype=np.float64)), chair_limits(chair))


def _responses(
    paths: np.ndarray, v0: float, w0: float, chair: Mapping[str, float], ahead: np.ndarray, dt: float
) -> np.ndarray:
    """Where the chair goes (poses (P, S, 3), robot frame) `ahead` [s] later (S,)
    when each path's command is held from speed `v0` and turn rate `w0`: the core's
    chair (``ChairParams::response``, the simulator's ``ChairState::advance`` with its
    exact arcs), stepped at the log's tick `dt` [s]."""
    ticks = [int(n) for n in np.maximum(np.rint(np.asarray(ahead) / dt), 1)]
    return _core.chair_responses(dict(chair), np.ascontiguousarray(paths[:, :2]), v0, w0, dt, ticks)


def matched_plans(
    log: Any, *, horizon: float = MATCH_HORIZON, samples: int = 8, ticks: Any = None
) -> np.ndarray:
    """For each tick, the plan whose command best explains the chair's actual next
    `horizon` seconds: the chair's response to each path's command, from the speed it
    had (the motors and acceleration limits of the log's chair), compared with the
    actual positions at `samples` times (mean squared error, in the tick's robot
    frame); -1 where the log ends too soon, and for ticks not in `ticks` (indices;
    None = all). Comparing with the bare arcs instead would match a chair speeding up
    to slower plans than the one commanded."""
    log = _open_log(log)
    chair = {**DEFAULT_CHAIR, **log.meta.get("chair", {})}
    a = log.arrays()
    return match_arrays(
        _paths_of(log), a["t"], a["pose"], a["velocity"], chair, horizon=horizon, samples=samples, ticks=ticks
    )


def match_arrays(
    paths: np.ndarray,
    t: np.ndarray,
    pose: np.ndarray,
    vel: np.ndarray,
    chair: Mapping[str, float] | None = None,
    *,
    horizon: float = MATCH_HORIZON,
    samples: int = 8,
    ticks: Any = None,
    return_errors: bool = False,
) -> np.ndarray:
    """:func:`matched_plans` on arrays: paths (N, 3), times t (T,) [s], poses (T, 3)
    [m, m, rad], velocities (T, 2) [m/s, rad/s], the chair's limits (default
    :data:`DEFAULT_CHAIR`); the chair is stepped at the log's tick (the median
    spacing of `t`). With `return_errors`, instead of the plans, each plan's error
    (T, N) [m², the mean squared pose error with heading counted as
    :data:`HEADING_LENGTH`], NaN for ticks not matched."""
    chair = {**DEFAULT_CHAIR, **(chair or {})}
    ts = np.linspace(horizon / samples, horizon, samples)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.01
    out = np.full(len(t), -1, dtype=np.int64)
    errors = np.full((len(t), len(paths)), np.nan) if return_errors else None
    for k in range(len(t)) if ticks is None else sorted(int(i) for i in ticks):
        idx = np.searchsorted(t, t[k] + ts)
        if idx[-1] >= len(t):
            continue
        c, s = math.cos(pose[k, 2]), math.sin(pose[k, 2])
        dx, dy = pose[idx, 0] - pose[k, 0], pose[idx, 1] - pose[k, 1]
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        dth = np.unwrap(pose[np.r_[k, idx], 2])[1:] - pose[k, 2]
        # At the log's own later ticks, not at the nominal sample times.
        r = _responses(paths, vel[k, 0], vel[k, 1], chair, t[idx] - t[k], dt)
        err = (
            (r[:, :, 0] - lx) ** 2 + (r[:, :, 1] - ly) ** 2 + (HEADING_LENGTH * (r[:, :, 2] - dth)) ** 2
        ).mean(axis=1)
        out[k] = int(np.argmin(err))
        if errors is not None:
            errors[k] = err
    return out if errors is None else errors


def route_plans(
    log: Any, *, scenario: Any = None, ticks: Any = None, return_scores: bool = False
) -> np.ndarray:
    """For each tick, the plan the calibration protocol says the driver means: the one
    that best follows the route through the scenario's world to the destination of
    the moment (the tick's ``goal``), from where the chair is, with the plans'
    collision-free times of that tick (``radhar::sim::RouteLabeller``). Unlike
    :func:`matched_plans` it does not look at where the chair went, so a distortion
    of the signal that the chair executes does not bend the labels. -1 for ticks
    without plans or goal, where no plan is free, and for ticks not in `ticks`
    (indices; None = all). `scenario` is the scenario driven (a name, file or
    :class:`radhar.Scenario`; default: the log's meta ``scenario``). With
    `return_scores`, instead of the plans, every plan's route score (T, N) [m of
    route], -inf where ruled out or not scored."""
    from radhar import sim

    log = _open_log(log)
    name = scenario if scenario is not None else log.meta.get("scenario")
    if name is None:
        raise ValueError(
            f"{log.path}: the log's meta names no scenario; pass scenario= or use labels='motion'"
        )
    try:
        scen = sim.load_scenario(name)
    except (OSError, ValueError) as e:
        raise ValueError(
            f"{log.path}: cannot load its scenario {name!r} for the route ({e}); pass scenario= or use labels='motion'"
        ) from e
    paths = _paths_of(log)
    a = log.arrays()
    n_ticks = len(a["t"])
    goals = np.array([-1 if g is None else g for g in log.values("goal")], dtype=np.int64)
    # The ticks with plans (a["plans"] row i is tick a["plans_tick"][i]) and a goal.
    idx = np.flatnonzero(goals[a["plans_tick"]] >= 0)
    if ticks is not None:
        idx = idx[np.isin(a["plans_tick"][idx], np.asarray(list(ticks), dtype=np.int64))]
    rows = a["plans_tick"][idx]
    out = np.full(n_ticks, -1, dtype=np.int64)
    if not len(rows):
        return np.full((n_ticks, len(paths)), -np.inf) if return_scores else out
    pose = a["pose"][rows]
    goal = goals[rows]
    free = np.ascontiguousarray(a["plans"][idx], dtype=np.float32)
    cfg = sim.default_config()
    scores = _core.route_scores(
        scen,
        radhar.PathSet(paths),
        goal,
        pose,
        free,
        resolution=float(cfg["nav_resolution"]),
        clearance=float(cfg["nav_clearance"]),
        world_resolution=float(cfg["world_resolution"]),
    )
    if return_scores:
        full = np.full((n_ticks, len(paths)), -np.inf)
        full[rows] = scores
        return full
    best = np.argmax(scores, axis=1)
    out[rows] = np.where(np.isfinite(scores[np.arange(len(rows)), best]), best, -1)
    return out


def label_agreement(
    labels: np.ndarray, truth: np.ndarray, cmds: np.ndarray, *, delta: float = recognition.DEFAULT_DELTA
) -> dict[str, Any]:
    """How often `labels` (T,) name the plan the driver meant, `truth` (T,) (the
    simulator's; -1 = unknown), over ticks where both are known: ``exact`` the same
    plan, ``within`` a plan whose command (`cmds` (N, 2), normalised deflections)
    lies within `delta` of the meant one's, ``ticks`` how many were compared."""
    labels, truth = np.asarray(labels), np.asarray(truth)
    both = (labels >= 0) & (truth >= 0)
    if not both.any():
        return {"ticks": 0, "exact": None, "within": None}
    a, b = labels[both], truth[both]
    dist = np.hypot(*(cmds[a] - cmds[b]).T)
    return {
        "ticks": int(both.sum()),
        "exact": float((a == b).mean()),
        "within": float((dist <= delta).mean()),
    }


def fit_prior(
    cmds: np.ndarray,
    plans: np.ndarray,
    free: np.ndarray,
    dt: float,
    *,
    start: Mapping[str, Any] | None = None,
) -> tuple[dict[str, Any], dict[str, float]]:
    """Maximum-likelihood transition prior from a sequence of plans (a two-slice DBN:
    the plan of a tick given the last one and the plans' collision-free times).

    `cmds` (N, 2) are the plans' normalised commands, `plans` (T,) the matched plan
    of consecutive ticks `dt` [s] apart, `free` (T, N) their collision-free times
    [s]. The probability of a transition j → i is the filter's prior for a posterior
    all on j: ((1 − ε) K_ij + ε / N) · w_i, normalised over i, with K the kernel of
    `width` (columns normalised), ε = 1 − exp(−switch_rate · dt) and
    w_i = 1 − exp(−free_i / free_scale). Fitted by Nelder–Mead on the log
    parameters. Returns the prior (as :func:`radhar.recognition.default_prior`) and
    the log-likelihood per transition of the default and of the fitted prior.
    """
    from scipy.optimize import minimize

    base: dict[str, Any] = dict(start or recognition.default_prior())
    n = len(cmds)
    src, dst = plans[:-1], plans[1:]
    w_free = np.maximum(free[1:], 0.0)
    # Ticks whose matched plan is blocked at once (the chair touching something: the
    # table's one-cell margin blocks every plan) say nothing about transitions, and
    # their zero prior would swamp the likelihood.
    keep = w_free[np.arange(len(dst)), dst] > 0.0
    if keep.sum() < 2:
        raise ValueError("fewer than two transitions into plans that are free: record more driving")
    src, dst, w_free = src[keep], dst[keep], w_free[keep]
    # Only the columns of plans the sequence comes from are needed.
    cols, inverse = np.unique(src, return_inverse=True)
    diff = cmds[:, None, :] - cmds[None, cols, :]  # (N, U, 2)

    def loglik(theta: np.ndarray) -> float:
        wv, ww, rate, scale = np.exp(np.clip(theta, LOW, HIGH))
        # The whole kernel, as the filter spreads it on a grid of plans.
        k = np.exp(-0.5 * ((diff[..., 0] / wv) ** 2 + (diff[..., 1] / ww) ** 2))
        k /= k.sum(axis=0, keepdims=True)
        eps = 1.0 - math.exp(-rate * dt)
        weight = 1.0 - np.exp(-w_free / scale)
        col = ((1.0 - eps) * k[:, inverse].T + eps / n) * weight  # (T-1, N): j → every i
        p = col[np.arange(len(dst)), dst] / np.maximum(col.sum(axis=1), 1e-300)
        return float(np.log(np.maximum(p, 1e-300)).mean())

    # Bounds [log]: widths 0.04–2 (half the paper set's step in speed: narrower, the
    # kernel keeps each plan to itself and a driver's step to the next plan looks
    # like a switch to any), switch rate 0.01–20 /s, free scale 0.01–10 s.
    LOW = np.log([WIDTH_FLOOR, WIDTH_FLOOR, 0.01, 0.01])
    HIGH = np.log([2.0, 2.0, 20.0, 10.0])
    x0 = np.log([base["width"][0], base["width"][1], base["switch_rate"], base["free_scale"]])
    res = minimize(
        lambda th: -loglik(th),
        x0,
        method="L-BFGS-B",
        bounds=list(zip(LOW, HIGH)),
        options={"maxiter": 100},
    )
    wv, ww, rate, scale = np.exp(np.clip(res.x, LOW, HIGH))
    prior = {**base, "width": [float(wv), float(ww)], "switch_rate": float(rate), "free_scale": float(scale)}
    return prior, {"default": loglik(x0), "fitted": -float(res.fun)}


def _label_log_loss(
    paths: np.ndarray, joystick: np.ndarray, free: np.ndarray, matched: np.ndarray
) -> Callable[[Mapping[str, Any], Mapping[str, Any] | None, float], float]:
    """The calibration log loss of a filter over `paths` on a stretch of drive:
    ``loss(user_model, prior, dt)`` = ``mean(-ln p(plan_k | u_1..k))`` over the
    ticks whose label `matched` (T,) is known (-1: none), the joystick (T, 2) and
    free times (T, N) [s] given. A ValueError when fewer than 20 ticks have one."""
    ps = radhar.PathSet(np.asarray(paths))
    u = np.ascontiguousarray(joystick, dtype=np.float64)
    f = np.ascontiguousarray(np.nan_to_num(free, nan=0.0, posinf=4.0), dtype=np.float32)
    rows = np.flatnonzero(np.asarray(matched) >= 0)
    if len(rows) < 20:
        raise ValueError(f"only {len(rows)} ticks have a label (a matched plan): record more driving")
    labels = np.asarray(matched)[rows]

    def loss(user_model: Mapping[str, Any], prior: Mapping[str, Any] | None, dt: float) -> float:
        _, post = recognition.make_filter(ps, user_model, prior).run(u, f, dt, posteriors=True)
        assert post is not None
        mass = post[rows, labels]
        return float(-np.log(np.maximum(mass, recognition.LOG_LOSS_FLOOR)).mean())

    return loss


def _at_bound(names: Any, theta: np.ndarray, low: np.ndarray, high: np.ndarray) -> list[str]:
    """The names of the log parameters `theta` that ended on (within
    :data:`BOUND_MARGIN` of) their bounds: a fit the drive does not pin down."""
    x = np.clip(theta, low, high)
    return [
        n for n, v, lo, hi in zip(names, x, low, high) if v <= lo + BOUND_MARGIN or v >= hi - BOUND_MARGIN
    ]


def fit_prior_filtered(
    paths: np.ndarray,
    user_model: Mapping[str, Any],
    joystick: np.ndarray,
    free: np.ndarray,
    matched: np.ndarray,
    dt: float,
    *,
    start: Mapping[str, Any] | None = None,
    max_evals: int = 30,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The transition prior that makes the whole filter -- this user model and the
    prior, a DBN over the plans -- best recognise the matched plans of a stretch of
    calibration drive: the conditional maximum likelihood of the plan sequence given
    the joystick, ``mean(-ln p(plan_k | u_1..k))`` over ticks `dt` [s] apart.

    `joystick` (T, 2), `free` (T, N) collision-free times [s], `matched` (T,) the
    matched plan of each tick (-1: none, not scored). Fitted by Nelder–Mead on the
    log parameters within widths :data:`WIDTH_FLOOR`–:data:`WIDTH_CEILING`, switch rate
    0.01–20 /s and free scale 0.01–10 s. Unlike :func:`fit_prior`, which scores the
    transitions of the matched sequence alone, this weighs the prior against what
    the user model already tells: a driver whose signal says it all gets a prior that
    forgets quickly. Returns the prior and the calibration log loss of the starting
    and of the fitted prior."""
    from scipy.optimize import minimize

    base: dict[str, Any] = dict(start or recognition.default_prior())
    log_loss = _label_log_loss(paths, joystick, free, matched)
    low = np.log([WIDTH_FLOOR, WIDTH_FLOOR, 0.01, FREE_SCALE_FLOOR])
    high = np.log([WIDTH_CEILING, WIDTH_CEILING, SWITCH_CEILING, 10.0])

    def prior_of(theta: np.ndarray) -> dict[str, Any]:
        wv, ww, rate, scale = np.exp(np.clip(theta, low, high))
        return {
            **base,
            "width": [float(wv), float(ww)],
            "switch_rate": float(rate),
            "free_scale": float(scale),
        }

    def loss(theta: np.ndarray) -> float:
        return log_loss(user_model, prior_of(theta), dt)

    x0 = np.clip(
        np.log([base["width"][0], base["width"][1], base["switch_rate"], max(base["free_scale"], 0.01)]),
        low,
        high,
    )
    res = minimize(
        loss, x0, method="Nelder-Mead", options={"maxfev": max_evals, "xatol": 0.05, "fatol": 1e-3}
    )
    # A parameter the loss pushes onto its bound is not pinned down by the drive:
    # say so rather than pass the bound off as a fit.
    at_bound = _at_bound(PRIOR_PARAMETERS, res.x, low, high)
    return prior_of(res.x), {"start": loss(x0), "fitted": float(res.fun), "at_bound": at_bound}


def fit_spasm(
    paths: np.ndarray,
    user_model: Mapping[str, Any],
    prior: Mapping[str, Any] | None,
    joystick: np.ndarray,
    free: np.ndarray,
    matched: np.ndarray,
    dt: float,
    *,
    max_evals: int = 20,
) -> tuple[dict[str, float] | None, dict[str, Any]]:
    """The hidden spasm state of the user model (``"spasm": {"onset_rate" [1/s],
    "duration" [s]}``) that makes the filter best recognise the labelled plans
    `matched` (T,) (-1: none) of a stretch of calibration drive, ticks `dt` [s]
    apart, as :func:`fit_prior_filtered` scores a prior: the conditional log loss
    ``mean(-ln p(plan_k | u_1..k))``, by Nelder–Mead on the log parameters within
    :data:`SPASM_ONSET` and :data:`SPASM_DURATION`. Kept only when it lowers that
    loss by at least :data:`SPASM_GAIN` against the model without one: a driver
    without spasms gets none. What it fits is what recognition gains most from, not
    the spasms' own statistics: it also takes in the moments the hand is between
    plans, so it comes out more frequent and shorter than the spasms are (the
    signal's likelihood, the other choice, hardly depends on the duration: a held
    push is foreseen as well as driving). Returns the spasm (or None) and
    ``{"fitted", "kept", "without", "with", "at_bound"}`` (the log losses without
    and with the fitted state, the parameters that ended on a bound)."""
    from scipy.optimize import minimize

    log_loss = _label_log_loss(paths, joystick, free, matched)
    low, high = np.log([SPASM_ONSET[0], SPASM_DURATION[0]]), np.log([SPASM_ONSET[1], SPASM_DURATION[1]])

    def loss_of(model: Mapping[str, Any]) -> float:
        return log_loss(model, prior, dt)

    def spasm_of(theta: np.ndarray) -> dict[str, float]:
        onset, duration = np.exp(np.clip(theta, low, high))
        return {"onset_rate": float(onset), "duration": float(duration)}

    res = minimize(
        lambda th: loss_of({**user_model, "spasm": spasm_of(th)}),
        np.log([0.3, 0.4]),
        method="Nelder-Mead",
        options={"maxfev": max_evals, "xatol": 0.05, "fatol": 1e-3},
    )
    at_bound = _at_bound(("spasm.onset_rate", "spasm.duration"), res.x, low, high)
    spasm = spasm_of(res.x)
    without, with_spasm = loss_of(user_model), float(res.fun)
    kept = with_spasm <= without - SPASM_GAIN
    fit = {"fitted": spasm, "kept": kept, "without": without, "with": with_spasm, "at_bound": at_bound}
    return (spasm if kept else None), fit


def _prior_vector(prior: Mapping[str, Any]) -> list[float]:
    """The prior's fitted parameters in the order of :data:`PRIOR_PARAMETERS`."""
    return [
        float(prior["width"][0]),
        float(prior["width"][1]),
        float(prior["switch_rate"]),
        float(prior["free_scale"]),
    ]


def _features(cmds: np.ndarray, free: np.ndarray) -> np.ndarray:
    return np.c_[cmds, np.minimum(free, 4.0) / 4.0]


def _robust_gp(
    x: np.ndarray, u: np.ndarray, *, seed: int, outlier: float
) -> tuple[list[Any], float, np.ndarray, list[list[str]]]:
    """GPs of the two joystick axes' departure `u` (M, 2) on features `x`, with an
    outlier component: the user model's mixture (Gaussian around the GP's mean with
    its predictive spread, or uniform over the joystick's square with probability
    `outlier`) fitted by hard EM -- each round refits the GPs on the samples the
    Gaussian explains better, then re-estimates the outlier fraction from the
    responsibilities. Plain GP regression would widen its noise to cover the
    spasms and bend its mean toward them. Returns the GPs, the outlier fraction
    (in [0.005, 0.5]), the final inlier mask and each GP's optimiser warnings."""
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    inliers = np.ones(len(u), dtype=bool)
    frac = float(outlier)
    gps: list[Any] = []
    caught: list[list[str]] = [[], []]
    start = [
        ConstantKernel(0.01, (1e-4, 1.0))
        * RBF(length_scale=[0.6, 0.6, 0.8], length_scale_bounds=(LENGTH_FLOOR, 10.0))
        + WhiteKernel(0.01, (1e-4, 1.0))
    ] * 2
    for _ in range(EM_ROUNDS):
        gps = []
        mean = np.zeros_like(u)
        std = np.zeros_like(u)
        for axis in range(2):
            # Each round starts from the last round's hyperparameters: the inliers
            # change little, and the optimiser then needs a few steps, not dozens.
            kernel = start[axis]
            # A zero prior mean on the departure (no normalisation of y).
            gp = GaussianProcessRegressor(kernel=kernel, normalize_y=False, random_state=seed)
            # The optimiser's warnings (a bound reached) go into the diagnostics.
            with warnings.catch_warnings(record=True) as w:
                warnings.simplefilter("always")
                gp.fit(x[inliers], u[inliers, axis])
            caught[axis] = sorted({str(m.message) for m in w})
            gps.append(gp)
            start[axis] = gp.kernel_
            mean[:, axis], std[:, axis] = gp.predict(x, return_std=True)
        std = np.maximum(std, STD_FLOOR)
        z = ((u - mean) / std) ** 2
        gauss = np.exp(-0.5 * z.sum(axis=1)) / (2.0 * math.pi * std[:, 0] * std[:, 1])
        resp = (1.0 - frac) * gauss / ((1.0 - frac) * gauss + frac * 0.25)
        frac = float(np.clip(1.0 - resp.mean(), 0.005, 0.5))
        new = resp > 0.5
        if new.sum() < 10 or np.array_equal(new, inliers):
            break
        inliers = new
    return gps, frac, inliers, caught


def _lead(joystick: np.ndarray, previous: np.ndarray, dt: float, delay: float) -> np.ndarray:
    """The signal with a hand lag of `delay` [s] undone, as the core's user models do."""
    return np.clip(joystick + delay / dt * (joystick - previous), -1.2, 1.2)


def fit_delay(cmds: np.ndarray, joystick: np.ndarray, previous: np.ndarray, dt: float) -> float:
    """The hand's lag [s] (one of :data:`DELAYS`) whose undoing brings the signal
    nearest the matched plans' commands `cmds` (M, 2): a trimmed squared error, so
    that spasms do not decide it. `previous` (M, 2) is each sample's signal one
    tick, `dt` [s], earlier."""

    def cost(delay: float) -> float:
        r = _lead(joystick, previous, dt, delay) - cmds
        return float(np.minimum(r**2, TRIM**2).sum(axis=1).mean())

    return min(DELAYS, key=cost)


def fit_parametric(
    cmds: np.ndarray,
    joystick: np.ndarray,
    previous: np.ndarray,
    dt: float,
    *,
    outlier: float = 0.05,
    chair: Mapping[str, float] | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The parametric user model (``{"kind": {"parametric": ...}, "outlier"}``) of
    samples: the meant plans' commands `cmds` (M, 2) [deflection], the joystick
    signals (M, 2) and each one's signal a tick `dt` [s] before, `previous` (M, 2).
    The hand's lag is :func:`fit_delay`'s; the noise's standard deviation per axis
    and the outlier fraction (starting from `outlier`) are the mixture's maximum
    likelihood (Gaussian around the command, or uniform over the joystick's square),
    by EM. The chair's limits (`chair`, default :data:`DEFAULT_CHAIR`) go into the
    model as they are. Returns the model and ``{"samples", "delay", "sigma",
    "outlier", "rounds"}``."""
    cmds, joystick = np.asarray(cmds, dtype=np.float64), np.asarray(joystick, dtype=np.float64)
    previous = np.asarray(previous, dtype=np.float64)
    for name, x in (("cmds", cmds), ("joystick", joystick), ("previous", previous)):
        if x.ndim != 2 or x.shape[1] != 2 or len(x) != len(cmds):
            raise ValueError(f"fit_parametric: {name} must be (M, 2) like cmds {cmds.shape}, got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError(f"fit_parametric: {name} must be finite")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"fit_parametric: dt {dt} s must be positive and finite")
    if len(cmds) < 20:
        raise ValueError(f"only {len(cmds)} samples: record more driving")
    delay = fit_delay(cmds, joystick, previous, dt)
    r = _lead(joystick, previous, dt, delay) - cmds
    frac = float(outlier)
    resp = np.ones(len(r))
    sigma = np.sqrt(np.mean(np.minimum(r**2, TRIM**2), axis=0))
    rounds = 0
    for rounds in range(1, 101):
        w = resp / resp.sum()
        new = np.maximum(np.sqrt((w[:, None] * r**2).sum(axis=0)), 1e-3)
        g = np.exp(-0.5 * ((r / new) ** 2).sum(axis=1)) / (2.0 * math.pi * new[0] * new[1])
        resp = (1.0 - frac) * g / ((1.0 - frac) * g + frac * 0.25)
        frac = float(np.clip(1.0 - resp.mean(), 1e-3, 0.5))
        done = np.allclose(new, sigma, rtol=1e-4)
        sigma = new
        if done:
            break
    v, vr, wm = chair_limits(chair)
    model = {
        "kind": {
            "parametric": {
                "sigma": [float(sigma[0]), float(sigma[1])],
                "delay": float(delay),
                "v_max": v,
                "v_reverse_max": vr,
                "omega_max": wm,
            }
        },
        "outlier": frac,
    }
    diag = {"samples": len(r), "delay": delay, "sigma": sigma.tolist(), "outlier": frac, "rounds": rounds}
    return model, diag


def fit_user_model(
    paths: np.ndarray,
    joystick: np.ndarray,
    plans: np.ndarray,
    free: np.ndarray,
    *,
    previous: np.ndarray | None = None,
    dt: float = 0.01,
    seed: int = 0,
    outlier: float = 0.05,
    chair: Mapping[str, float] | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The GP user model from samples: joystick signals (M, 2) [deflection], the plan
    each was matched to (M,), and that plan's collision-free time (M,) [s]; with
    `previous` (M, 2), the signal one tick (`dt` [s]) before each, the hand's lag is
    fitted too (:func:`fit_delay`) and undone before the GP. The plans' commands are
    the deflections that ask for them on `chair` (its limits; default
    :data:`DEFAULT_CHAIR`): a signal departs from what its plan needs on the chair
    that was driven. Returns the user model (a table over every plan and band of
    free time, as :class:`radhar.PlanFilter` reads it) and fit diagnostics."""
    cmds = _commands(paths, chair)
    free = np.nan_to_num(np.asarray(free, dtype=np.float64), nan=0.0, posinf=4.0)
    x = _features(cmds[plans], free)
    joystick = np.asarray(joystick, dtype=np.float64)
    delay = 0.0
    if previous is not None:
        previous = np.asarray(previous, dtype=np.float64)
        delay = fit_delay(cmds[plans], joystick, previous, dt)
        joystick = _lead(joystick, previous, dt, delay)
    # The GP learns how the driver's signal departs from the plan's own command: far
    # from the calibration data its mean falls back to the command (the default
    # model), not to the driver's average signal, which would fit every plan alike.
    u = joystick - cmds[plans]
    gps, frac, inliers, caught = _robust_gp(x, u, seed=seed, outlier=outlier)
    keep_mean, held_out = _mean_helps(x, u, seed=seed, outlier=outlier)
    diag: dict[str, Any] = {
        "outlier": frac,
        "inliers": int(inliers.sum()),
        "delay": delay,
        "mean_kept": keep_mean,
        "held_out_log_likelihood": held_out,
    }
    for axis, name in enumerate(("forward", "turn")):
        gp = gps[axis]
        diag[name] = {
            "kernel": str(gp.kernel_),
            "r2": float(gp.score(x[inliers], u[inliers, axis])),
            "log_marginal_likelihood": float(gp.log_marginal_likelihood_value_),
            "warnings": caught[axis],
        }
    # The table: every plan in every band of collision-free time.
    reps = np.array([min(b, 4.0) for b in BINS])
    grid_x = np.concatenate([_features(cmds, np.full(len(cmds), r)) for r in reps])
    order = np.arange(len(cmds) * len(reps)).reshape(len(reps), len(cmds)).T.ravel()
    mean = np.zeros((len(grid_x), 2))
    std = np.zeros((len(grid_x), 2))
    base = np.tile(cmds, (len(reps), 1))
    for axis, gp in enumerate(gps):
        m, sd = gp.predict(grid_x, return_std=True)
        mean[:, axis] = np.clip(base[:, axis] + (m if keep_mean[axis] else 0.0), -1.2, 1.2)
        std[:, axis] = np.maximum(sd, STD_FLOOR)
    mean, std = mean[order], std[order]
    model = {
        "kind": {"table": {"bins": list(BINS), "mean": mean.tolist(), "std": std.tolist(), "delay": delay}},
        "outlier": frac,
    }
    return model, diag


def _mixture_loglik(r: np.ndarray, std: np.ndarray, frac: float) -> float:
    """Mean log-likelihood of departures `r` under one axis of the user model: a
    Gaussian of spread `std` around zero, or uniform over [−1, 1] with `frac`."""
    g = np.exp(-0.5 * (r / std) ** 2) / (math.sqrt(2.0 * math.pi) * std)
    return float(np.log((1.0 - frac) * g + frac * 0.5).mean())


def _mean_helps(
    x: np.ndarray, u: np.ndarray, *, seed: int, outlier: float
) -> tuple[list[bool], dict[str, Any]]:
    """Whether the GP's mean departure foresees later driving better than none, per
    axis: fitted on the first half of the samples (in time order), scored on the
    second half against the plans' own commands with the same spread. Spasms that
    last longer than the gap between samples give the GP a structure that is not the
    driver's habit; then the table keeps the plans' commands as its means."""
    half = len(u) // 2
    if half < 20:
        return [False, False], {}
    gps, frac, _, _ = _robust_gp(x[:half], u[:half], seed=seed, outlier=outlier)
    keep: list[bool] = []
    scores: dict[str, Any] = {}
    for axis, name in enumerate(("forward", "turn")):
        m, sd = gps[axis].predict(x[half:], return_std=True)
        sd = np.maximum(sd, STD_FLOOR)
        r = u[half:, axis]
        with_mean, without = _mixture_loglik(r - m, sd, frac), _mixture_loglik(r, sd, frac)
        keep.append(with_mean > without)
        scores[name] = {"gp_mean": with_mean, "plan_command": without}
    return keep, scores


def fit(
    calibration: Any,
    *,
    max_points: int = 600,
    prior_ticks: int = 1500,
    seed: int = 0,
    outlier: float = 0.05,
    labels: str = "motion",
    scenario: Any = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Fits the GP user model (with its outlier fraction, starting from `outlier`)
    and the transition prior (:func:`fit_prior_filtered`) to a calibration drive's
    log; returns the model document. Each tick's label, the plan the driver meant,
    comes from `labels`: ``"motion"`` (default) the plan that explains the chair's
    next :data:`MATCH_HORIZON` seconds (:func:`matched_plans`), or ``"route"`` what
    the protocol knows, the plan that follows the route to the destination of the
    moment (:func:`route_plans`; `scenario` overrides the log's). The route does not
    bend with a distortion the chair executes, but it is not what a driver means who
    goes round a way it cannot take (the README gives both sources' agreement with
    the simulator's truth); the diagnostics say how often the labels name the meant
    plan where the log knows it. `progress`, when given,
    is told each stage as it begins (one line of text: what, and on how much)."""
    say = progress or (lambda _line: None)
    say(f"opening {os.fspath(getattr(calibration, 'path', calibration))}")
    log = _open_log(calibration)
    paths = _paths_of(log)
    a = log.arrays()
    t = a["t"]
    end = t[-1] - MATCH_HORIZON if len(t) else 0.0
    # Row i of a["plans"] is tick a["plans_tick"][i]; `plans_row` maps back.
    plans_row = {int(k): i for i, k in enumerate(a["plans_tick"])}
    rows = [int(k) for k in a["plans_tick"] if t[k] < end]
    if len(rows) < 20:
        raise ValueError(f"{log.path}: only {len(rows)} ticks with plans and a known future; record more")
    # The prior and the spasm state are fitted on a contiguous stretch (up to
    # `prior_ticks`), the user model on a sample of all: both are labelled at once.
    seq = rows[:prior_ticks]
    rng = np.random.default_rng(seed)
    if len(rows) > max_points:
        rows = sorted(rng.choice(rows, size=max_points, replace=False).tolist())
    if labels not in LABELS:
        raise ValueError(f"labels must be one of {', '.join(LABELS)}, got {labels!r}")
    labelled = sorted(set(rows) | set(seq))
    say(f"labelling {len(labelled)} of {len(t)} ticks with {LABEL_SOURCES[labels]}")
    match = _labels(log, labelled, labels, scenario)
    rows = [k for k in rows if match[k] >= 0]
    if len(rows) < 20:
        raise ValueError(f"{log.path}: only {len(rows)} ticks have a label; record more driving")
    plan = match[rows]
    free = np.array([a["plans"][plans_row[k], p] for k, p in zip(rows, plan)], dtype=np.float64)
    joystick = a["joystick"][rows]
    # The signal a tick before each sample (the first tick: itself), for the lag.
    previous = a["joystick"][np.maximum(np.asarray(rows) - 1, 0)]
    dt = float(np.median(np.diff(t[:200]))) if len(t) > 1 else 0.01
    chair = {**DEFAULT_CHAIR, **log.meta.get("chair", {})}
    say(f"fitting the user model (lag, outliers, Gaussian process) on {len(rows)} samples")
    # One BLAS thread: the GP's Cholesky factors are small (a few hundred rows),
    # where threads only contend (3x slower on a loaded 2-core machine), and the
    # fit is meant to take one core.
    with threadpool_limits(limits=1):
        user_model, diag = fit_user_model(
            paths, joystick, plan, free, previous=previous, dt=dt, seed=seed, outlier=outlier, chair=chair
        )
    # The prior from a contiguous stretch of ticks (up to `prior_ticks`), filtered
    # with the user model just fitted, scored against their matched plans.
    say(f"fitting the transition prior on {len(seq)} contiguous ticks")
    dt_seq = float(np.median(np.diff(t[seq]))) if len(seq) > 1 else dt
    seq_match = match[seq]
    seq_free = a["plans"][[plans_row[k] for k in seq]].astype(np.float64)
    seq_joy = a["joystick"][seq]
    # The prior's kernel over the plans' commands on the same chair.
    start = {**recognition.default_prior(), "limits": list(chair_limits(chair))}
    prior, prior_fit = fit_prior_filtered(
        paths, user_model, seq_joy, seq_free, seq_match, dt_seq, start=start
    )
    at_bound = prior_fit.pop("at_bound")
    diag["prior"] = {"ticks": len(seq), "calibration_log_loss": prior_fit, "at_bound": at_bound}
    for name, value in zip(PRIOR_PARAMETERS, _prior_vector(prior)):
        if name not in at_bound:
            continue
        warnings.warn(
            f"{log.path}: the transition prior's {name} ended on its bound ({value:.3g}); "
            "the calibration drive does not pin it down",
            stacklevel=2,
        )
    say(f"fitting the spasm state on {len(seq)} contiguous ticks")
    spasm, spasm_fit = fit_spasm(paths, user_model, prior, seq_joy, seq_free, seq_match, dt_seq)
    if spasm is not None:
        user_model = {**user_model, "spasm": spasm}
    diag["spasm"] = spasm_fit
    # How near the labels are to the intention, where the log knows it (a simulated drive).
    truth = a["intended_plan"][rows]
    diag["labels"] = {
        "source": labels,
        "agreement": label_agreement(match[rows], truth, _commands(paths, chair)),
    }
    say("done")
    return {
        "radhar_model": MODEL_VERSION,
        "kind": "gp_table",
        "source": os.fspath(log.path),
        "paths": paths.tolist(),
        "user_model": user_model,
        "prior": prior,
        "diagnostics": {"samples": len(rows), **diag},
    }


#: Where a calibration drive's labels come from (see :func:`fit`).
LABELS = ("route", "motion")
LABEL_SOURCES = {
    "route": "the plans that follow the route to each destination",
    "motion": "the plans that explain the chair's motion",
}


def _labels(log: Any, rows: list[int], labels: str, scenario: Any) -> np.ndarray:
    if labels == "route":
        return route_plans(log, scenario=scenario, ticks=rows)
    return matched_plans(log, ticks=rows)


def save_model(doc: Mapping[str, Any], path: PathLike) -> None:
    """Writes a model document as JSON."""
    with open(path, "w", encoding="utf-8") as f:
        json.dump(doc, f)


def load_model(path: PathLike) -> dict[str, Any]:
    """Reads a model file; refuses other versions and malformed files (ModelFileError)."""
    name = os.fspath(path)
    try:
        with open(name, encoding="utf-8") as f:
            doc = json.load(f)
    except OSError as e:
        raise ModelFileError(f"{name}: cannot read: {e.strerror or e}") from e
    except json.JSONDecodeError as e:
        raise ModelFileError(f"{name}: line {e.lineno}, column {e.colno}: not JSON: {e.msg}") from e
    if not isinstance(doc, dict) or doc.get("radhar_model") != MODEL_VERSION:
        got = doc.get("radhar_model") if isinstance(doc, dict) else None
        raise ModelFileError(f"{name}: field radhar_model: {got!r} is not version {MODEL_VERSION}")
    for key in ("paths", "user_model", "prior"):
        if key not in doc:
            raise ModelFileError(f"{name}: field {key} is missing")
    try:
        recognition.make_filter(radhar.PathSet(np.asarray(doc["paths"])), doc["user_model"], doc["prior"])
    except (ValueError, TypeError) as e:
        raise ModelFileError(f"{name}: {e}") from e
    return doc


def evaluate(model: PathLike | Mapping[str, Any] | None, drive: Any) -> dict[str, Any]:
    """Recognition quality of a model (a file, a document, or None for the default
    model) on a recorded drive whose true intended plan is known; see
    :func:`radhar.recognition.score` (without the per-tick arrays; blocked ticks
    apart, command-space scores for the log's chair)."""
    log = _open_log(drive)
    paths = _paths_of(log)
    if model is None:
        doc: Mapping[str, Any] = {"user_model": None, "prior": None, "paths": paths.tolist()}
    else:
        doc = load_model(model) if not isinstance(model, Mapping) else model
    if np.asarray(doc["paths"]).shape != paths.shape or not np.allclose(doc["paths"], paths):
        raise ValueError(f"{log.path}: the drive's path set is not the model's")
    follower = recognition.PlanFollower(
        radhar.PathSet(paths), doc["user_model"], doc["prior"], limits=chair_limits(log.meta.get("chair"))
    )
    a = log.arrays()
    last_t = None
    for i, k in enumerate(a["plans_tick"]):
        t = float(a["t"][k])
        dt = 0.01 if last_t is None else max(t - last_t, 1e-6)
        last_t = t
        follower.update(tuple(a["joystick"][k]), a["plans"][i], dt, intended=int(a["intended_plan"][k]))
    res = follower.score()
    if res is None:
        blocked = sum(k >= 0 and b for k, b in zip(follower.truth, follower.blocked, strict=True))
        raise ValueError(
            f"{log.path}: no tick with plans has a true plan that is not blocked "
            f"({blocked} blocked); nothing to score"
        )
    return res
