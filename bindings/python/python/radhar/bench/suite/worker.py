"""One episode of a suite in this process (:func:`run_job`), and its row when it fails
(:func:`run_job_safe`, :class:`EpisodeFailure`); what every engine's workers run.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from typing import Any, Callable

import numpy as np
import radhar
from radhar import sim
from radhar.bench.suite.drivers import _load_class
from radhar.bench.suite.jobs import Job
from radhar.types import StepRecord

_SCENARIOS: dict[str, radhar.Scenario] = {}
_WORLDS: dict[tuple[str, float], radhar.World] = {}


def _init_worker() -> None:
    """Process initializer: the collision table, built once per worker process."""
    sim.default_table()


def _scenario_and_world(file: str, resolution: float) -> tuple[radhar.Scenario, radhar.World]:
    scen = _SCENARIOS.get(file)
    if scen is None:
        scen = _SCENARIOS[file] = sim.load_scenario(file)
    world = _WORLDS.get((file, resolution))
    if world is None:
        world = _WORLDS[(file, resolution)] = radhar.World(scen, resolution)
    return scen, world


def _clean(value: Any) -> Any:
    """JSON-safe metrics: numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, Mapping):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_clean(v) for v in value]
    return value


class EpisodeFailure(Exception):
    """An episode that could not run to its end: `kind` is ``"exception"`` (the
    Python driver raised, or exited), ``"bad_action"`` (its ``act`` returned what is
    not a joystick deflection), ``"timeout"`` or ``"worker_died"``; the message names
    the driver and the episode."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


def _stick(value: Any, job: Job, t: float) -> tuple[tuple[float, float], dict[str, Any]]:
    """`value` as a joystick deflection (forward, turn) and what the driver says it
    means (:func:`radhar.sim.driver_action`), or :class:`EpisodeFailure` naming the
    driver, the episode and the time [s]."""
    try:
        return sim.driver_action(value)
    except (TypeError, ValueError) as e:
        raise EpisodeFailure(
            "bad_action",
            f"driver {job.driver}, episode {job.key}: act returned {value!r:.80} at t = {t:.2f} s; {e}",
        ) from None


def _step_loop(ep: radhar.Episode, act: Callable[[Any], Any], job: Job) -> str:
    """Steps `ep` in Python to its end (or the job's `max_time` [s]) with a Python
    driver moving the joystick; returns the status. A deflection the core refuses
    (non-finite or outside [-1, 1] under policy ``none``; under another policy the
    core brakes the chair, as for any broken joystick signal) is an
    :class:`EpisodeFailure` naming the driver and the episode."""
    hz = float(json.loads(ep.config())["tick_hz"])
    max_time = job.max_time
    record: StepRecord | None = None
    status = "running"
    while status == "running" and (max_time is None or ep.time < max_time - 0.5 / hz):
        stick, meant = ((0.0, 0.0), {}) if record is None else _stick(act(record), job, ep.time)
        try:
            record = ep.step(joystick=stick, plans=True, **meant)
        except ValueError:
            raise EpisodeFailure(
                "bad_action",
                f"driver {job.driver}, episode {job.key}: act returned ({stick[0]!r}, {stick[1]!r}) "
                f"at t = {ep.time:.2f} s; the joystick is (forward, turn), each finite and in [-1, 1], "
                "and a meant_plan a plan of the path set",
            ) from None
        status = record["status"]
    return ep.status


def _job_fields(job: Job) -> dict[str, Any]:
    """The fields of a row that name its episode (before the status), in row order."""
    return {
        "key": job.key,
        "part": job.part,
        "condition": job.condition,
        "scenario": job.scenario,
        "driver": job.driver,
        "policy": job.policy,
        "seed": job.seed,
    }


def failed_output(job: Job, kind: str, message: str, wall_s: float = 0.0) -> dict[str, Any]:
    """The output of an episode that failed: a row with the job's fields, status
    ``"error"``, ``error_kind`` (see :class:`EpisodeFailure`) and ``error`` (the
    message), no metrics, and an empty trajectory."""
    row: dict[str, Any] = {
        **_job_fields(job),
        "status": "error",
        "error_kind": kind,
        "error": message,
    }
    return {"index": job.index, "row": row, "trajectory": np.empty((0, 4)), "wall_s": wall_s}


def run_job_safe(job: Job) -> dict[str, Any]:
    """:func:`run_job`, with a failure of the episode (an exception, ``SystemExit``
    included, in the driver's constructor, ``reset`` or ``act``, or in the episode)
    returned as :func:`failed_output` instead of raised. ``KeyboardInterrupt`` is
    not caught: an interruption is the user's, not the episode's."""
    t0 = time.perf_counter()
    try:
        return run_job(job)
    except EpisodeFailure as e:
        return failed_output(job, e.kind, str(e), time.perf_counter() - t0)
    except (Exception, SystemExit) as e:  # noqa: BLE001 -- a driver may raise anything
        what = " ".join(str(e).split()) or "(no message)"
        if isinstance(e, SystemExit):
            what = f"the driver called exit ({e.code!r}); a driver returns a deflection instead"
        message = f"driver {job.driver}, episode {job.key}: {type(e).__name__}: {what}"
        return failed_output(job, "exception", message, time.perf_counter() - t0)


def run_job(job: Job) -> dict[str, Any]:
    """Runs one job in this process; returns ``{"index", "row", "trajectory", "wall_s"}``.

    The row holds the job's fields, the status and every metric of the core (floats
    exactly as the core gives them; a non-finite one as None). `trajectory` is (n, 4):
    t [s], x [m], y [m], theta [rad] at 10 Hz.
    """
    t0 = time.perf_counter()
    config = json.loads(job.config)
    resolution = float(sim.merge_config(sim.default_config(), config).get("world_resolution", 0.02))
    scen, world = _scenario_and_world(job.scenario_file, resolution)
    params = json.loads(job.driver_params) if job.driver_params is not None else "expert"
    # No table given: the chair's (the default, or the preset the configuration or
    # the scenario names), built once per process.
    ep = sim.make_episode(scen, driver=params, seed=job.seed, config=config, world=world)
    if job.driver_class is not None:
        obj = _load_class(job.driver_class)(**json.loads(job.driver_args))
        if hasattr(obj, "reset"):
            obj.reset(job.seed)
        status = _step_loop(ep, obj.act, job)
    else:
        status = ep.run(job.max_time)
    # The core's own 10 Hz record of the true pose, whoever drove.
    traj = np.asarray(ep.trajectory(), dtype=np.float64).reshape(-1, 4)
    row: dict[str, Any] = {
        **_job_fields(job),
        "status": status,
    }
    for k, v in ep.metrics().items():
        if k not in row:
            row[k] = _clean(v)
    return {"index": job.index, "row": row, "trajectory": traj, "wall_s": time.perf_counter() - t0}
