"""Bayesian plan recognition: which local plan the driver means (paper section II).

The filter itself is native (:class:`radhar.PlanFilter`): at every tick the posterior
over the plans is the user model's likelihood of the joystick signal times a prior
carried over from the last posterior, normalised, in log space. This module builds
filters from plain dicts, runs them over simulated drives whose true intended plan is
known, and scores them:

* :func:`default_user_model`, :func:`default_prior` -- the models' parameters as dicts;
* :func:`make_filter` -- a filter over a path set;
* :func:`score` -- posterior mass on the true plan, top-1 and top-5 accuracy, log loss,
  and the same within a tolerance in command space; blocked ticks apart;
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

__all__ = [
    "PlanFollower",
    "blocked",
    "default_prior",
    "default_user_model",
    "free_times",
    "make_filter",
    "score",
]

#: Probability floor in the log loss, so that one tick with zero mass does not make it infinite.
LOG_LOSS_FLOOR: float = _core.LOG_LOSS_FLOOR

#: The default tolerance δ of :func:`score` in command space [1, deflection].
DEFAULT_DELTA: float = _core.DEFAULT_DELTA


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


def score(
    posteriors: npt.ArrayLike,
    true_plans: npt.ArrayLike,
    *,
    blocked: npt.ArrayLike | None = None,
    commands: npt.ArrayLike | None = None,
    delta: float = DEFAULT_DELTA,
) -> dict[str, Any]:
    """Recognition quality of posteriors (T, N) against the true plan of each tick (T,).

    The core's scorer (``radhar::recognition::score``), the one the episode's
    ``recognition_*`` metrics use. Ticks whose true plan is -1 (none yet) are left
    out; ticks flagged in `blocked` (T,; every plan's free time 0 s, see
    :func:`blocked`) are counted apart in ``blocked_ticks``, never hits and in no rate.
    Over the rest (``ticks``) it returns ``true_plan_mass`` (mean posterior probability
    of the true plan), ``top1`` and ``top5`` (fraction of ticks whose true plan's rank
    is below 1, or 5), ``log_loss`` (mean of -ln p(true plan), floored at
    :data:`LOG_LOSS_FLOOR`), and ``per_tick`` arrays of the mass and the rank of the
    true plan on each scored tick.

    With `commands` (N, 2), each plan's command as a joystick deflection
    (as ``radhar::recognition::plan_commands`` gives them: v / v_max forward, v / v_reverse_max backward,
    omega / omega_max), it also scores in command space, distances Euclidean in
    deflections [1]: ``top1_within`` (the most probable plan commands within `delta`
    of the true plan's command, the boundary included), ``top5_within`` (some plan of
    rank below 5 does), ``mass_within`` (mean posterior mass of the plans within
    `delta`) and ``command_error`` (mean posterior-weighted distance to the true
    plan's command); each None without `commands`. ``delta`` is echoed.

    The rank is the number of other plans at least as probable: **ties count against
    the true plan**, so a uniform posterior scores no top-1 hit (``[[0.5, 0.5]]``
    with true plan 1 has rank 1), and a tie at the top names no plan for
    ``top1_within`` either.
    """
    post = np.ascontiguousarray(posteriors, dtype=np.float64)
    truth = np.ascontiguousarray(true_plans, dtype=np.int64)
    if post.ndim != 2 or truth.shape != (post.shape[0],):
        raise ValueError(f"posteriors must be (T, N) and true_plans (T,); got {post.shape} and {truth.shape}")
    flags = None if blocked is None else np.ascontiguousarray(blocked, dtype=np.bool_)
    if flags is not None and flags.shape != truth.shape:
        raise ValueError(f"blocked must be (T,) = {truth.shape}; got {flags.shape}")
    cmds = None if commands is None else np.ascontiguousarray(commands, dtype=np.float64)
    if cmds is not None and cmds.shape != (post.shape[1], 2):
        raise ValueError(f"commands must be (N, 2) = ({post.shape[1]}, 2); got {cmds.shape}")
    res = _core.score_recognition(post, truth, flags, cmds, float(delta))
    res["per_tick"] = {"mass": res.pop("mass"), "rank": res.pop("rank")}
    return res


def blocked(plans: npt.ArrayLike) -> bool:
    """Whether a tick is blocked: every plan's collision-free time [s] is 0 (none
    free), so the filter's posterior is reset to uniform and carries no information
    (its update says ``"all_blocked"``). A non-finite time counts as free (the
    path's horizon, as :func:`free_times` reads it)."""
    ft = np.asarray(plans, dtype=np.float64)
    return not bool(np.any(np.where(np.isfinite(ft), ft, 1.0) > 0.0))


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
    :param limits: the chair's (v_max [m/s], v_reverse_max [m/s], omega_max
        [rad/s]), for :meth:`score`'s scores in command space; :meth:`follow` reads
        them from the episode when not given.
    """

    def __init__(
        self,
        paths: radhar.PathSet,
        user_model: Mapping[str, Any] | None = None,
        prior: Mapping[str, Any] | None = None,
        *,
        acting: bool | None = None,
        keep: bool = True,
        limits: tuple[float, float, float] | None = None,
    ) -> None:
        self.paths = paths
        self.limits = limits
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
        #: Per kept tick: every plan was blocked (:func:`blocked`).
        self.blocked: list[bool] = []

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
        updated). Returns the posterior. A tick is blocked when this filter says
        ``"all_blocked"``, or, following one that acts, when every free time is 0."""
        ft = free_times(plans, self._horizons)
        if acting is not None:
            post = np.asarray(acting, dtype=np.float64)
            self.acting = True
            stuck = blocked(ft)
        else:
            stuck = self.filter.update(tuple(joystick), ft, dt) == "all_blocked"
            post = self.filter.posterior
            self.acting = False
        self.posterior = post
        if self.keep:
            self.posteriors.append(post)
            self.truth.append(int(intended))
            self.blocked.append(stuck)
        return post

    def follow(self, episode: radhar.Episode, record: Mapping[str, Any], dt: float) -> np.ndarray:
        """One tick of `episode`, whose record (stepped with ``plans=True``) is `record`."""
        if self.limits is None:
            chair = json.loads(episode.config())["chair"]
            self.limits = (float(chair["v_max"]), float(chair["v_reverse_max"]), float(chair["omega_max"]))
        acting = episode.acting_posterior() if self.prefer_acting else None
        return self.update(
            record["joystick"], record["plans"], dt, intended=record.get("intended_plan", -1), acting=acting
        )

    def commands(self) -> np.ndarray | None:
        """Each plan's command as a deflection (N, 2) for the chair's limits; None
        before they are known."""
        return None if self.limits is None else _core.plan_commands(self.paths, self.limits)

    def score(self, delta: float = DEFAULT_DELTA) -> dict[str, Any] | None:
        """:func:`score` of the kept posteriors against the true plans, blocked ticks
        apart, in command space within `delta` when the chair's limits are known;
        without the per-tick arrays. None when no tick had a true plan, or every one
        that had was blocked (then nothing can be scored)."""
        live = [k >= 0 and not b for k, b in zip(self.truth, self.blocked, strict=True)]
        if not any(live):
            return None
        res = score(
            np.array(self.posteriors),
            np.array(self.truth),
            blocked=np.array(self.blocked),
            commands=self.commands(),
            delta=delta,
        )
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
