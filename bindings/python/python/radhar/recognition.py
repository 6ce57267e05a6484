"""Bayesian plan recognition: which local plan the driver means (paper section II).

The filter itself is native (:class:`radhar.PlanFilter`): at every tick the posterior
over the plans is the user model's likelihood of the joystick signal times a prior
carried over from the last posterior, normalised, in log space. This module builds
filters from plain dicts, runs them over simulated drives whose true intended plan is
known, and scores them:

* :func:`default_user_model`, :func:`default_prior` -- the models' parameters as dicts;
* :func:`make_filter` -- a filter over a path set;
* :func:`score` -- posterior mass on the true plan, top-1 and top-5 accuracy, log loss;
* :func:`recognise_drive` -- a simulated episode with a driver model, filtered tick by
  tick, scored against the plan the driver meant.

Example::

    from radhar.recognition import recognise_drive

    res = recognise_drive("doorway", driver="spastic", seed=1)
    print(res["top1"], res["top5"], res["true_plan_mass"], res["log_loss"])
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

import radhar
from radhar import _core, sim

__all__ = ["default_prior", "default_user_model", "make_filter", "recognise_drive", "score"]

#: Probability floor in the log loss, so that one tick with zero mass does not make it infinite.
LOG_LOSS_FLOOR: float = _core.LOG_LOSS_FLOOR


def default_user_model() -> dict[str, Any]:
    """The default parametric user model: ``{"kind": {"parametric": {...}}, "outlier"}``."""
    model: dict[str, Any] = json.loads(_core.default_user_model())
    return model


def default_prior() -> dict[str, Any]:
    """The default transition prior: width, switch_rate [1/s], free_scale [s], limits."""
    prior: dict[str, Any] = json.loads(_core.default_transition_prior())
    return prior


def make_filter(
    paths: radhar.PathSet,
    user_model: Mapping[str, Any] | None = None,
    prior: Mapping[str, Any] | None = None,
) -> radhar.PlanFilter:
    """A :class:`radhar.PlanFilter` over `paths` (models as dicts; defaults when None)."""
    return radhar.PlanFilter(
        paths,
        None if user_model is None else json.dumps(user_model),
        None if prior is None else json.dumps(prior),
    )


def score(posteriors: npt.ArrayLike, true_plans: npt.ArrayLike) -> dict[str, Any]:
    """Recognition quality of posteriors (T, N) against the true plan of each tick (T,).

    The core's scorer (``radhar::recognition::score``), the one the episode's
    ``recognition_top1`` uses. Ticks whose true plan is -1 (none yet) are left out.
    Returns ``true_plan_mass`` (mean posterior probability of the true plan), ``top1``
    and ``top5`` (fraction of ticks whose true plan's rank is below 1, or 5),
    ``log_loss`` (mean of -ln p(true plan), floored at :data:`LOG_LOSS_FLOOR`),
    ``ticks``, and ``per_tick`` arrays of the mass and the rank of the true plan.

    The rank is the number of other plans at least as probable: **ties count against
    the true plan**, so a uniform posterior scores no top-1 hit (``[[0.5, 0.5]]``
    with true plan 1 has rank 1).
    """
    post = np.ascontiguousarray(posteriors, dtype=np.float64)
    truth = np.ascontiguousarray(true_plans, dtype=np.int64)
    if post.ndim != 2 or truth.shape != (post.shape[0],):
        raise ValueError(f"posteriors must be (T, N) and true_plans (T,); got {post.shape} and {truth.shape}")
    ticks, mass, top1, top5, log_loss, per_mass, per_rank = _core.score_recognition(post, truth)
    return {
        "ticks": ticks,
        "true_plan_mass": mass,
        "top1": top1,
        "top5": top5,
        "log_loss": log_loss,
        "per_tick": {"mass": per_mass, "rank": per_rank},
    }


def recognise_drive(
    scenario: sim.ScenarioLike,
    *,
    driver: str | Mapping[str, Any] = "expert",
    seed: int = 0,
    user_model: Mapping[str, Any] | None = None,
    prior: Mapping[str, Any] | None = None,
    config: Mapping[str, Any] | None = None,
    table: radhar.CollisionTable | None = None,
) -> dict[str, Any]:
    """Runs a simulated episode with a driver model and filters its joystick signal tick
    by tick (plans: the table's paths with the chair's collision-free times); returns
    :func:`score` against the plan the driver meant, plus ``status``."""
    table = table or sim.default_table()
    ep = sim.make_episode(scenario, driver=driver, seed=seed, config=config, table=table)
    f = make_filter(table.paths, user_model, prior)
    dt = 1.0 / float(json.loads(ep.config())["tick_hz"])
    posts, truth = [], []
    status = "running"
    while status == "running":
        rec = ep.step(plans=True)
        status = rec["status"]
        f.update(tuple(rec["joystick"]), np.asarray(rec["plans"], dtype=np.float32), dt)
        posts.append(f.posterior)
        truth.append(rec["intended_plan"])
    res = score(np.array(posts), np.array(truth))
    res["status"] = status
    return res
