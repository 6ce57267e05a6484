"""Online adaptation of the user model while the driver drives, guarded.

A driver's habits change (fatigue, a new chair, a bad day). :class:`AdaptiveRecogniser`
keeps the last ``window`` seconds of driving, and every ``refit_every`` seconds fits
a new GP user model to them (:func:`radhar.learn.fit_user_model` on the plans matched
to the chair's actual path, as for a calibration drive, so a stretch is usable once
:data:`radhar.learn.MATCH_HORIZON` has passed): a windowed GP.

The guard: the default model, the model the recogniser started with (a calibration
fit) and the adapted one each run a :class:`radhar.PlanFilter` on every tick,
and each one's log evidence -- how well it foresaw the joystick signal, the plans
summed out (:attr:`radhar.PlanFilter.log_evidence`) -- is averaged over the last
``memory`` seconds. The posterior handed out is the one of the filter with the best
average; a filter younger than ``memory`` seconds is not eligible. A new fit runs
beside them as a candidate for ``memory`` seconds, and replaces the adapted model
only if it foresaw the signal better. The true plan is
unknown online, so the evidence is the measure: a bad stretch of data makes a model
that foresees the signal worse than the default one, and the default model's
posterior is used instead until a better fit comes.

Example::

    rec = AdaptiveRecogniser(table.paths, model=learn.load_model("me.json"))
    while driving:
        rec.update(t, pose, velocity, joystick, free_time, dt)
        plan = int(np.argmax(rec.posterior))
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np

import radhar
from radhar import learn, recognition

__all__ = ["AdaptiveRecogniser"]

#: An underflow (no plan explained the signal) counts as this log evidence.
UNDERFLOW_EVIDENCE = -50.0


class AdaptiveRecogniser:
    """Plan recognition whose user model keeps learning, guarded by the evidence.

    `paths` is the path set; `model` a model document (:func:`radhar.learn.fit` or
    :func:`radhar.learn.load_model`) or None to start from the default model alone.
    Times in seconds; `max_points` samples per refit (the GP's cost grows with
    their cube: about a second for 200 on one core); `chair` the chair's limits for
    the matching (default :data:`radhar.learn.DEFAULT_CHAIR`).
    """

    def __init__(
        self,
        paths: radhar.PathSet,
        model: Mapping[str, Any] | None = None,
        *,
        window: float = 60.0,
        refit_every: float = 15.0,
        memory: float = 5.0,
        max_points: int = 200,
        sample_every: int = 5,
        chair: Mapping[str, float] | None = None,
        seed: int = 0,
    ) -> None:
        for name, v in (("window", window), ("refit_every", refit_every), ("memory", memory)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number of seconds, got {v!r}")
        if max_points < 20 or sample_every < 1:
            raise ValueError("max_points must be at least 20 and sample_every at least 1")
        self.paths = paths
        self._array = np.asarray(paths.array)
        self.window, self.refit_every, self.memory = window, refit_every, memory
        self.max_points, self.sample_every = max_points, sample_every
        self.chair = dict(chair or {})
        self.seed = seed
        self._prior = None if model is None else model.get("prior")
        self._filters: dict[str, Any] = {"default": recognition.make_filter(paths)}
        if model is not None:
            self._filters["model"] = recognition.make_filter(paths, model["user_model"], model["prior"])
        self._born: dict[str, float] = dict.fromkeys(self._filters, -math.inf)
        self._score: dict[str, float] = dict.fromkeys(self._filters, 0.0)
        # Every tick's time, pose and velocity (for the matching); every
        # `sample_every`-th tick's joystick and free times (the GP's samples).
        self._track: deque[tuple[float, tuple[float, ...], tuple[float, ...]]] = deque()
        self._samples: deque[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = deque()
        self._last_joystick: np.ndarray | None = None
        self._dt = 0.01
        self._ticks = 0
        self._t = -math.inf
        self._next_refit: float | None = None
        self.in_use = "model" if model is not None else "default"
        #: Number of adapted models fitted so far.
        self.refits = 0
        #: The adapted user model in the running (None before one has proved itself).
        self.adapted_model: dict[str, Any] | None = None
        self._candidate_model: dict[str, Any] | None = None
        #: Diagnostics of the latest refit.
        self.last_refit: dict[str, Any] | None = None

    @property
    def posterior(self) -> np.ndarray:
        """Probability of each plan, from the filter in use (:attr:`in_use`)."""
        return np.asarray(self._filters[self.in_use].posterior)

    @property
    def evidence(self) -> dict[str, float]:
        """Each filter's log evidence averaged over the last `memory` seconds."""
        return dict(self._score)

    def update(
        self,
        t: float,
        pose: Any,
        velocity: Any,
        joystick: tuple[float, float],
        free_time: np.ndarray,
        dt: float,
    ) -> str:
        """One tick at time `t` [s]: the chair's pose (x, y, θ) [m, m, rad] and
        velocity (v, ω) [m/s, rad/s], the joystick (forward, turn), every plan's
        collision-free time [s] and `dt` [s]. Every filter is updated (the same
        errors as :meth:`radhar.PlanFilter.update`); returns the status of the one in
        use."""
        if not t > self._t:
            raise ValueError(f"time must increase: {t!r} after {self._t!r}")
        for name, value, n in (("pose", pose, 3), ("velocity", velocity, 2)):
            arr = np.asarray(value, dtype=np.float64)
            if arr.shape != (n,) or not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be {n} finite numbers, got {value!r}")
        free = np.asarray(free_time, dtype=np.float32)
        statuses = {}
        rate = 1.0 - math.exp(-dt / self.memory)
        for name, f in self._filters.items():
            statuses[name] = f.update(joystick, free, dt)
            ev = f.log_evidence
            if math.isnan(ev):
                continue
            ev = max(ev, UNDERFLOW_EVIDENCE)
            self._score[name] += rate * (ev - self._score[name])
        self._t = t
        self._track.append((t, tuple(pose), tuple(velocity)))
        if self._ticks % self.sample_every == 0:
            u = np.asarray(joystick, dtype=np.float64)
            prev = u if self._last_joystick is None else self._last_joystick
            self._samples.append((self._ticks, u, prev, free.copy()))
        self._last_joystick = np.asarray(joystick, dtype=np.float64)
        self._dt = dt
        self._ticks += 1
        while self._track and self._track[0][0] < t - self.window:
            self._track.popleft()
        first = self._ticks - len(self._track)
        while self._samples and self._samples[0][0] < first:
            self._samples.popleft()
        if self._next_refit is None:
            self._next_refit = t + self.refit_every
        elif t >= self._next_refit:
            self._next_refit = t + self.refit_every
            self._refit()
        if "candidate" in self._filters and t - self._born["candidate"] >= self.memory:
            # A new fit replaces the adapted model only once it foresees the signal
            # better; either way the candidate's slot is freed for the next fit.
            cand = (self._filters.pop("candidate"), self._born.pop("candidate"), self._score.pop("candidate"))
            if cand[2] > self._score.get("adapted", -math.inf):
                self._filters["adapted"], self._born["adapted"], self._score["adapted"] = cand
                statuses["adapted"] = statuses["candidate"]
                self.adapted_model = self._candidate_model
        eligible = [n for n in self._filters if n != "candidate" and t - self._born[n] >= self.memory]
        self.in_use = max(eligible, key=lambda n: self._score[n])
        return str(statuses[self.in_use])

    def _refit(self) -> None:
        """A GP user model from the window's samples whose future is known."""
        first = self._ticks - len(self._track)
        times = np.array([r[0] for r in self._track])
        poses = np.array([r[1] for r in self._track], dtype=np.float64)
        vels = np.array([r[2] for r in self._track], dtype=np.float64)
        rows = [k - first for k, _, _, _ in self._samples]
        rows = [r for r in rows if times[r] <= times[-1] - learn.MATCH_HORIZON]
        if len(rows) > self.max_points:
            rng = np.random.default_rng(self.seed + self.refits)
            rows = sorted(rng.choice(rows, size=self.max_points, replace=False).tolist())
        if len(rows) < 20:
            return
        match = learn.match_arrays(self._array, times, poses, vels, self.chair, ticks=rows)
        by_row = {k - first: (u, p, f) for k, u, p, f in self._samples}
        keep = [r for r in rows if match[r] >= 0]
        if len(keep) < 20:
            return
        plans = match[keep]
        joy = np.array([by_row[r][0] for r in keep])
        prev = np.array([by_row[r][1] for r in keep])
        free = np.array([by_row[r][2][p] for r, p in zip(keep, plans)], dtype=np.float64)
        model, diag = learn.fit_user_model(
            self._array, joy, plans, free, previous=prev, dt=self._dt, seed=self.seed, chair=self.chair
        )
        self._filters["candidate"] = recognition.make_filter(self.paths, model, self._prior)
        self._born["candidate"] = self._t
        # The new filter starts from the default model's standing, not from zero.
        self._score["candidate"] = self._score["default"]
        self._candidate_model = model
        self.refits += 1
        self.last_refit = {"t": self._t, "samples": len(keep), **diag}
