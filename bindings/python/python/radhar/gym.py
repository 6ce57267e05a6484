"""A Gymnasium environment over the radhar simulator, for people who learn policies.

:class:`WheelchairEnv` wraps one :class:`radhar.Episode`: the agent holds a joystick
deflection for ``decimation`` control ticks (100 Hz by default, so the agent acts at 10 Hz)
and observes what a controller on a real chair could know, in the RADHAR encoding:

* ``"free_time"`` -- Box(0, 4, (n_paths,), float32): each candidate path's collision-free
  time [s] on the last tick, from the scan-built local grid (the path-set encoding of the
  scene; 4 s = free over the whole horizon); paths are those of
  :meth:`radhar.PathSet.paper_1000`, in its order;
* ``"goal"`` -- Box((3,), float32): the current goal in the robot frame as estimated by the
  chair's odometry (dead reckoning, which drifts as on a real chair): x [m] forward,
  y [m] left (both within +-(the diagonal of the world and goals + 10 m), clipped there),
  and the heading error (goal heading - chair heading) [rad] in [-pi, pi];
* ``"velocity"`` -- Box((2,), float32): the chair's velocity, v [m/s] forward and
  omega [rad/s] counter-clockwise, within the chair's limits.

Reward per step: progress toward the current goal (decrease of the Euclidean distance from
the true pose [m]), minus ``collision_penalty`` (10) per contact event, minus ``time_cost``
(0.1 per simulated second), plus ``success_bonus`` (10) when the scenario succeeds. The
episode terminates on ``succeeded`` or ``collided`` and is truncated on ``timed_out`` (the
scenario's own time limit; no TimeLimit wrapper is needed).

Example::

    import gymnasium
    import radhar.gym  # registers "radhar/Wheelchair-v0"

    env = gymnasium.make("radhar/Wheelchair-v0", scenario="doorway")
    obs, info = env.reset(seed=1)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Requires ``gymnasium>=1.0,<2``.
"""

from __future__ import annotations

import math
import os
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

import radhar
from radhar import sim
from radhar.types import Event, StepRecord

__all__ = ["ENV_ID", "WheelchairEnv", "builtin_scenarios", "shared_collision_table"]

#: The id under which :class:`WheelchairEnv` is registered with Gymnasium.
ENV_ID = "radhar/Wheelchair-v0"

_SEED_LIMIT = 2**64  # the core's seeds are u64


def shared_collision_table(config: dict[str, Any] | str | None = None) -> radhar.CollisionTable:
    """The collision table the :class:`WheelchairEnv` of this process share for the
    chair `config` names (a configuration or a preset's name):
    :func:`radhar.sim.chair_table`, built once per process per chair; the default
    chair's without one."""
    return sim.chair_table(config)


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package: :func:`radhar.sim.scenario_names`."""
    return sim.scenario_names()


def _load_scenario(scenario: str | os.PathLike | radhar.Scenario) -> radhar.Scenario:
    # One lookup, one precedence: :func:`radhar.sim.load_scenario`'s.
    if not isinstance(scenario, (str, os.PathLike, radhar.Scenario)):
        raise TypeError(f"scenario must be a built-in name, a path or a radhar.Scenario, not {scenario!r}")
    return sim.load_scenario(scenario)


def _inside(u: np.ndarray, v: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Which points (u, v) lie inside the polygon `poly` (k, 2) (even-odd rule)."""
    inside = np.zeros(u.shape, dtype=bool)
    for (x0, y0), (x1, y1) in zip(poly, np.roll(poly, -1, axis=0)):
        if y0 == y1:
            continue
        crosses = (v >= min(y0, y1)) & (v < max(y0, y1))
        inside ^= crosses & (u < x0 + (v - y0) * (x1 - x0) / (y1 - y0))
    return inside


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


class WheelchairEnv(gymnasium.Env):
    """A radhar scenario as a Gymnasium environment (see the module docs for the spaces).

    Args:
        scenario: a built-in scenario name (see :func:`builtin_scenarios`), a path to a
            scenario YAML file, or a :class:`radhar.Scenario`.
        seed_config: overrides merged into the default episode configuration
            (:func:`radhar.sim.default_config`; nested dicts merge key by key, e.g.
            ``{"stop_on_collision": False, "chair": {"v_max": 0.6}}``), a chair preset
            among them (``{"chair": "whill_model_cr"}``, else the scenario's ``chair``)
            as :func:`radhar.sim.configure` resolves it: the episodes check their paths
            with that chair's table (:attr:`table`). It may not set ``"seed"``: seed
            through ``reset(seed=...)``.
        decimation: control ticks per environment step; the action is held over them.
        render_mode: ``None`` or ``"rgb_array"`` (a top-down uint8 image, numpy only).
        collision_penalty: reward subtracted per contact event.
        success_bonus: reward added on the step the scenario succeeds.
        time_cost: reward subtracted per simulated second [1/s].

    Actions are the joystick (forward, turn) in [-1, 1]^2 (turn > 0 turns left); finite
    values outside the box are clipped to it, and a non-finite action raises ``ValueError``
    before anything is integrated (the episode stays as it was).

    ``info`` holds ``t`` [s], ``status`` (the core's: ``running``, ``succeeded``,
    ``timed_out``, ``collided``), ``goal`` (index of the current goal), ``intended_plan``
    (the recognised plan's path index, -1 when none), ``pose`` (true pose x [m], y [m],
    theta [rad], world frame), ``events`` (the core's event dicts of this step),
    ``contacts`` (contact events this step) and, on the last step, ``metrics``
    (:meth:`radhar.Episode.metrics`).

    Reset stands the chair still for one scanner period (0.1 s with the default 10 Hz
    scanners, at least one tick) so that every scanner has reported before the first
    observation; that time counts toward the scenario's time limit.
    """

    # gymnasium.Env's own convention; each instance sets its render_fps from the tick rate
    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012

    def __init__(
        self,
        scenario: str | os.PathLike | radhar.Scenario = "doorway",
        *,
        seed_config: dict[str, Any] | None = None,
        decimation: int = 10,
        render_mode: str | None = None,
        collision_penalty: float = 10.0,
        success_bonus: float = 10.0,
        time_cost: float = 0.1,
    ) -> None:
        super().__init__()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        if isinstance(decimation, bool) or not isinstance(decimation, (int, np.integer)) or decimation < 1:
            raise ValueError(f"decimation must be an integer >= 1, not {decimation!r}")
        overrides = dict(seed_config or {})
        if "seed" in overrides:
            raise ValueError("seed_config may not set 'seed'; pass it to reset(seed=...)")

        self.scenario = _load_scenario(scenario)
        self.decimation = int(decimation)
        self.render_mode = render_mode
        self.collision_penalty = float(collision_penalty)
        self.success_bonus = float(success_bonus)
        self.time_cost = float(time_cost)

        # The chair the overrides or the scenario name, its settings and its table.
        self._config, self._table = sim.configure(self.scenario, overrides)
        self._world = radhar.World(self.scenario, float(self._config["world_resolution"]))
        self._goals = [
            (float(g["pose"]["x"]), float(g["pose"]["y"]), float(g["pose"]["theta"]))
            for g in self.scenario.to_dict()["goals"]
        ]
        # Fails early, as radhar.ConfigError, on a bad configuration.
        radhar.Episode(self.scenario, self._table, config=self._config, world=self._world)

        tick_hz = float(self._config["tick_hz"])
        self.dt = self.decimation / tick_hz  # [s] per environment step
        self.metadata = {**type(self).metadata, "render_fps": tick_hz / self.decimation}
        periods = [1.0 / float(s["rate"]) for s in self._config.get("scanners", []) if float(s["rate"]) > 0]
        self._warm_up_ticks = max(1, math.ceil(max(periods, default=0.0) * tick_hz - 1e-9))

        paths = radhar.PathSet.paper_1000()
        self.n_paths = len(paths)
        self._horizon = float(paths.max_horizon)
        chair = self._config["chair"]
        v_lo, v_hi = -float(chair["v_reverse_max"]), float(chair["v_max"])
        w_max = float(chair["omega_max"])
        self._v_lo = np.array([v_lo, -w_max], dtype=np.float32)
        self._v_hi = np.array([v_hi, w_max], dtype=np.float32)

        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        # Goal offsets are bounded by the diagonal of the box holding the world and the
        # goals, plus a margin for a chair that leaves it (they are clipped to that).
        xmin, ymin, xmax, ymax = self._world.extent
        for gx, gy, _ in self._goals:
            xmin, ymin, xmax, ymax = min(xmin, gx), min(ymin, gy), max(xmax, gx), max(ymax, gy)
        reach = float(math.ceil(math.hypot(xmax - xmin, ymax - ymin) + 10.0))
        pi = np.float32(np.pi)
        self._goal_hi = np.array([reach, reach, pi], dtype=np.float32)
        self.observation_space = spaces.Dict(
            {
                "free_time": spaces.Box(0.0, self._horizon, shape=(self.n_paths,), dtype=np.float32),
                "goal": spaces.Box(-self._goal_hi, self._goal_hi, dtype=np.float32),
                "velocity": spaces.Box(self._v_lo, self._v_hi, dtype=np.float32),
            }
        )

        self._episode: radhar.Episode | None = None
        self._record: StepRecord | None = None
        self._done = False
        self._trail: list[tuple[float, float]] = []
        self._background: np.ndarray | None = None

    @property
    def table(self) -> radhar.CollisionTable:
        """The collision table the episodes check their paths with: the configured chair's."""
        return self._table

    # -- Gymnasium API ------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Starts a fresh episode; ``seed`` is the core's episode seed (an int in [0, 2^64)).

        Without a seed, the episode seed is drawn from ``self.np_random`` (seeded by the
        last seeded reset), so a seeded first reset fixes every later episode too.
        ``options`` is accepted for the API and unused.
        """
        if seed is not None and not (0 <= int(seed) < _SEED_LIMIT):
            raise ValueError(f"seed must be in [0, 2^64), not {seed}")
        super().reset(seed=seed)
        episode_seed = int(seed) if seed is not None else int(self.np_random.integers(0, 2**63))
        config = dict(self._config, seed=episode_seed)
        self._episode = radhar.Episode(self.scenario, self._table, config=config, world=self._world)
        self._done = False
        self._trail = []
        events: list[Event] = []
        for _ in range(self._warm_up_ticks):
            rec = self._tick((0.0, 0.0))
            events.extend(rec.get("events", []))
            if rec["status"] != "running":
                self._done = True
                break
        return self._observation(), self._info(events, contacts=0)

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Holds the joystick ``action`` for ``decimation`` ticks (fewer if the episode ends)."""
        if self._episode is None:
            raise RuntimeError("call reset() before step()")
        if self._done:
            raise RuntimeError("the episode has ended; call reset()")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,), not {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action {a.tolist()} is not finite; nothing was integrated")
        joystick = (float(np.clip(a[0], -1.0, 1.0)), float(np.clip(a[1], -1.0, 1.0)))

        goal = self._goals[self._goal_index()] if self._goals else None
        before = self._distance(goal)
        t0 = float(self._record["t"]) if self._record is not None else 0.0
        events: list[Event] = []
        for _ in range(self.decimation):
            rec = self._tick(joystick)
            events.extend(rec.get("events", []))
            if rec["status"] != "running":
                break
        status = rec["status"]
        contacts = sum(1 for e in events if e.get("kind") == "contact")
        reward = before - self._distance(goal)
        reward -= self.collision_penalty * contacts
        reward -= self.time_cost * (float(rec["t"]) - t0)
        if status == "succeeded":
            reward += self.success_bonus
        terminated = status in ("succeeded", "collided")
        truncated = status == "timed_out"
        self._done = status != "running"
        return self._observation(), float(reward), terminated, truncated, self._info(events, contacts)

    def render(self) -> np.ndarray | None:
        """A top-down RGB image (uint8, (height, width, 3)); ``None`` unless render_mode is rgb_array.

        Obstacles black, the goal's tolerance disc green, people red, the chair's footprint
        blue with a yellow nose, and its path so far light blue.
        """
        if self.render_mode != "rgb_array":
            return None
        return self._draw()

    def close(self) -> None:
        self._episode = None
        self._record = None

    # -- internals ----------------------------------------------------------------------

    def _tick(self, joystick: tuple[float, float]) -> StepRecord:
        assert self._episode is not None
        rec = self._episode.step(joystick=joystick, plans=True)
        self._record = rec
        self._trail.append((float(rec["pose"][0]), float(rec["pose"][1])))
        return rec

    def _goal_index(self) -> int:
        if self._record is None or not self._goals:
            return 0
        return min(int(self._record["goal"]), len(self._goals) - 1)

    def _distance(self, goal: tuple[float, float, float] | None) -> float:
        if goal is None or self._record is None:
            return 0.0
        x, y = self._record["pose"][0], self._record["pose"][1]
        return math.hypot(goal[0] - x, goal[1] - y)

    def _observation(self) -> dict[str, np.ndarray]:
        rec = self._record
        assert rec is not None
        free = np.clip(np.asarray(rec["plans"], dtype=np.float32), 0.0, np.float32(self._horizon))
        x, y, th = (float(c) for c in rec["odom"])
        if self._goals:
            gx, gy, gth = self._goals[self._goal_index()]
            dx, dy = gx - x, gy - y
            c, s = math.cos(th), math.sin(th)
            goal = np.array([c * dx + s * dy, -s * dx + c * dy, _wrap(gth - th)], dtype=np.float32)
        else:
            goal = np.zeros(3, dtype=np.float32)
        goal = np.clip(goal, -self._goal_hi, self._goal_hi)
        velocity = np.clip(np.asarray(rec["velocity"], dtype=np.float32), self._v_lo, self._v_hi)
        return {"free_time": free, "goal": goal, "velocity": velocity}

    def _info(self, events: list[Event], contacts: int) -> dict[str, Any]:
        rec = self._record
        assert rec is not None and self._episode is not None
        info: dict[str, Any] = {
            "t": float(rec["t"]),
            "status": rec["status"],
            "goal": int(rec["goal"]),
            "intended_plan": int(rec["intended_plan"]),
            "pose": np.asarray(rec["pose"], dtype=np.float64),
            "events": events,
            "contacts": contacts,
        }
        if rec["status"] != "running":
            info["metrics"] = self._episode.metrics()
        return info

    # -- rendering ----------------------------------------------------------------------

    _MAX_SIDE = 400  # [px] the longer side of a rendered image, at most

    def _draw(self) -> np.ndarray:
        occ = np.asarray(self._world.occupancy, dtype=bool)  # (ny, nx), row 0 = lowest y
        xmin, ymin, _, _ = self._world.extent
        k = max(1, math.ceil(max(occ.shape) / self._MAX_SIDE))
        px = float(self._world.resolution) * k  # [m] per pixel
        if self._background is None:
            ny, nx = -(-occ.shape[0] // k), -(-occ.shape[1] // k)
            padded = np.zeros((ny * k, nx * k), dtype=bool)
            padded[: occ.shape[0], : occ.shape[1]] = occ
            blocks = np.any(padded.reshape(ny, k, nx, k), axis=(1, 3))[::-1]  # row 0 = highest y
            img = np.full((ny, nx, 3), 255, dtype=np.uint8)
            img[blocks] = (0, 0, 0)
            self._background = img
        img = self._background.copy()
        h, w = img.shape[:2]
        # world coordinates of the pixel centres
        xs = xmin + (np.arange(w) + 0.5) * px
        ys = ymin + (h - 1 - np.arange(h) + 0.5) * px
        gx, gy = np.meshgrid(xs, ys)

        def disc(cx: float, cy: float, r: float, colour: tuple[int, int, int]) -> None:
            img[(gx - cx) ** 2 + (gy - cy) ** 2 <= r * r] = colour

        if self._goals:
            goal = self.scenario.to_dict()["goals"][self._goal_index()]
            disc(goal["pose"]["x"], goal["pose"]["y"], max(float(goal["tolerance"][0]), px), (60, 180, 60))
        for x, y in self._trail[:: max(1, self.decimation)]:
            disc(x, y, px, (150, 190, 255))
        rec = self._record
        if rec is not None:
            for person in rec.get("people", []):
                disc(float(person[0]), float(person[1]), 0.25, (220, 40, 40))
            x, y, th = (float(c) for c in rec["pose"])
            c, s = math.cos(th), math.sin(th)
            u = c * (gx - x) + s * (gy - y)  # robot frame: forward
            v = -s * (gx - x) + c * (gy - y)  # robot frame: left
            # The chair's own upright footprint, its nose the front 0.2 m of it.
            body = np.zeros(u.shape, dtype=bool)
            for poly in self._table.footprints[0].polygons:
                body |= _inside(u, v, np.asarray(poly, dtype=np.float64))
            front = float(u[body].max()) if body.any() else 0.0
            img[body] = (40, 80, 220)
            img[body & (u >= front - 0.2) & (np.abs(v) <= 0.10)] = (250, 210, 40)
        return img


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="radhar.gym:WheelchairEnv")
