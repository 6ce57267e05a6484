"""Bayesian plan recognition: which local plan the driver means (paper section II).

The filter itself is native (:class:`radhar.PlanFilter`): at every tick the posterior
over the plans is the user model's likelihood of the joystick signal times a prior
carried over from the last posterior, normalised, in log space. This module builds
filters from plain dicts, runs them over simulated drives whose true intended plan is
known, and scores them:

* :func:`default_user_model`, :func:`default_prior` -- the models' parameters as dicts;
* :func:`make_filter` -- a filter over a path set;
* :func:`score` -- posterior mass on the true plan, top-1 and top-5 accuracy, log loss;
* :class:`PlanFollower` -- "follow a drive with a plan filter": the one piece that
  every follower of a drive uses (:func:`radhar.sim.run_episode` with ``recognise=``,
  :func:`radhar.sim.recognise_drive`, :func:`radhar.learn.evaluate`, the report's
  moments, ``radhar bench recognition`` and the browser's drive), showing the filter
  that acts on the chair where plan assistance runs one.

This module runs no episodes (it is below :mod:`radhar.sim`, which imports it):
``recognise_drive``, a simulated episode filtered tick by tick and scored against the
plan the driver meant, is :func:`radhar.sim.recognise_drive` (``radhar.recognition.
recognise_drive`` still finds it, for one release).

Example::

    from radhar.sim import recognise_drive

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
from radhar import _core
from radhar.types import TransitionPrior, UserModel

__all__ = ["PlanFollower", "default_prior", "default_user_model", "free_times", "make_filter", "score"]

#: Probability floor in the log loss, so that one tick with zero mass does not make it infinite.
LOG_LOSS_FLOOR: float = _core.LOG_LOSS_FLOOR


def default_user_model() -> UserModel:
    """The default parametric user model: ``{"kind": {"parametric": {...}}, "outlier"}``."""
    model: UserModel = json.loads(_core.default_user_model())
    return model


def default_prior() -> TransitionPrior:
    """The default transition prior: width, switch_rate [1/s], free_scale [s], limits."""
    prior: TransitionPrior = json.loads(_core.default_transition_prior())
    return prior


def make_filter(
    paths: radhar.PathSet,
    user_model: UserModel | Mapping[str, Any] | None = None,
    prior: TransitionPrior | Mapping[str, Any] | None = None,
) -> radhar.PlanFilter:
    """A :class:`radhar.PlanFilter` over `paths` (models as dicts; defaults when None)."""
    return radhar.PlanFilter(paths, user_model, prior)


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


def free_times(plans: Any, horizons: npt.ArrayLike) -> np.ndarray:
    """Collision-free times [s] as float32 for the core, a non-finite one (no contact
    within the horizon, as logs may hold it) read as the path's horizon [s]."""
    ft = np.asarray(plans, dtype=np.float32)
    return np.where(np.isfinite(ft), ft, np.asarray(horizons, dtype=np.float32))


class PlanFollower:
    """A plan filter following a drive tick by tick, and the score of what it saw.

    The one "follow a drive with a filter" piece: give it each tick's joystick and
    plans (:meth:`update`), or an episode's record (:meth:`follow`), and it keeps the
    posterior over `paths`, with the true plan of each tick (``intended_plan``) for
    :meth:`score`. Non-finite free times count as the path's horizon.

    Under a policy with ``plan_assist`` the chair's own filter acts on the command;
    then :meth:`follow` shows that filter's posterior
    (:meth:`radhar.Episode.acting_posterior`), not a second one of its own, unless a
    model of its own was asked for (`user_model` or `prior`; `acting` forces either
    way). :attr:`acting` says whose the last posterior was.

    :param keep: keep every tick's posterior for :meth:`score` (False for an endless
        drive: only the last is kept).
    """

    def __init__(
        self,
        paths: radhar.PathSet,
        user_model: Mapping[str, Any] | None = None,
        prior: Mapping[str, Any] | None = None,
        *,
        acting: bool | None = None,
        keep: bool = True,
    ) -> None:
        self.paths = paths
        self.filter = make_filter(paths, user_model, prior)
        self.prefer_acting = (user_model is None and prior is None) if acting is None else bool(acting)
        self.keep = keep
        self._horizons = np.asarray(paths.array, dtype=np.float64)[:, 2].astype(np.float32)
        #: The last posterior (None before the first tick).
        self.posterior: np.ndarray | None = None
        #: Whether the last posterior was the acting filter's.
        self.acting = False
        self.posteriors: list[np.ndarray] = []
        self.truth: list[int] = []

    @classmethod
    def for_model(
        cls, paths: radhar.PathSet, model: Mapping[str, Any] | None = None, **kwargs: Any
    ) -> PlanFollower:
        """A follower with the user model and prior of a model document
        (:func:`radhar.learn.fit`, :func:`radhar.learn.load_model`), or the defaults."""
        if model is None:
            return cls(paths, **kwargs)
        return cls(paths, model.get("user_model"), model.get("prior"), **kwargs)

    @classmethod
    def for_episode(
        cls,
        episode: radhar.Episode,
        paths: radhar.PathSet,
        user_model: Mapping[str, Any] | None = None,
        prior: Mapping[str, Any] | None = None,
        **kwargs: Any,
    ) -> PlanFollower:
        """A follower of `episode` with `user_model` and `prior`, each, where not
        given, the episode's own (its configuration's ``assist``: with the limits of
        its chair); it shows the acting filter unless a model was given (as
        :class:`PlanFollower`)."""
        kwargs.setdefault("acting", user_model is None and prior is None)
        assist = json.loads(episode.config())["assist"]
        return cls(
            paths,
            assist["user_model"] if user_model is None else user_model,
            assist["prior"] if prior is None else prior,
            **kwargs,
        )

    def update(
        self,
        joystick: Any,
        plans: Any,
        dt: float,
        *,
        intended: int = -1,
        acting: npt.ArrayLike | None = None,
    ) -> np.ndarray:
        """One tick: the joystick deflection (forward, turn), each path's free time
        [s] and the time since the last tick [s]; `intended` is the tick's true plan
        (-1: none), `acting` the posterior of a filter that acts (then this one is not
        updated). Returns the posterior."""
        if acting is not None:
            post = np.asarray(acting, dtype=np.float64)
            self.acting = True
        else:
            self.filter.update(tuple(joystick), free_times(plans, self._horizons), dt)
            post = self.filter.posterior
            self.acting = False
        self.posterior = post
        if self.keep:
            self.posteriors.append(post)
            self.truth.append(int(intended))
        return post

    def follow(self, episode: radhar.Episode, record: Mapping[str, Any], dt: float) -> np.ndarray:
        """One tick of `episode`, whose record (stepped with ``plans=True``) is `record`."""
        acting = episode.acting_posterior() if self.prefer_acting else None
        return self.update(
            record["joystick"], record["plans"], dt, intended=record.get("intended_plan", -1), acting=acting
        )

    def score(self) -> dict[str, Any] | None:
        """:func:`score` of the kept posteriors against the true plans, without the
        per-tick arrays; None when no tick had a true plan."""
        if not any(k >= 0 for k in self.truth):
            return None
        res = score(np.array(self.posteriors), np.array(self.truth))
        res.pop("per_tick")
        return res


def __getattr__(name: str) -> Any:
    # recognise_drive runs episodes, so it lives in radhar.sim (above this module);
    # the old name finds it for one release.
    if name == "recognise_drive":
        import warnings

        from radhar import sim

        warnings.warn(
            "radhar.recognition.recognise_drive is radhar.sim.recognise_drive now",
            DeprecationWarning,
            stacklevel=2,
        )
        return sim.recognise_drive
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
