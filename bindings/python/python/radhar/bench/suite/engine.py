"""Engines that run a suite's jobs: local worker processes (:mod:`radhar.bench.pool`),
or a Ray cluster.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from typing import Any, Callable

from radhar import sim
from radhar.bench.suite.jobs import Job
from radhar.bench.suite.schema import SuiteError
from radhar.bench.suite.worker import _init_worker, failed_output, run_job_safe

Progress = Callable[[int, int], None]


def _run_local(
    jobs: Sequence[Job], workers: int, timeout: float | None, on_out: Callable[[dict[str, Any]], None]
) -> None:
    """Runs `jobs` on `workers` local processes (:mod:`radhar.bench.pool`), each
    episode within `timeout` [s] of wall-clock time; with one worker and no limit, in
    this process (the same numbers; a debugger can follow the driver)."""
    if workers <= 1 and timeout is None:
        _init_worker()
        for j in jobs:
            on_out(run_job_safe(j))
        return
    from radhar.bench.pool import run_pool

    run_pool(
        _longest_first(jobs),
        workers=workers,
        timeout=timeout,
        init=_init_worker,
        func=run_job_safe,
        on_done=on_out,
        on_fail=lambda job, kind, message: on_out(
            failed_output(
                job,
                kind,
                f"driver {job.driver}, episode {job.key}: {message}",
                (timeout or 0.0) if kind == "timeout" else 0.0,
            )
        ),
    )


def _cpus() -> int:
    """CPUs this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _longest_first(jobs: Sequence[Job]) -> list[Job]:
    """Jobs of the longest scenarios first (by the time limit), so that the workers
    finish together; the order of the results does not depend on it."""
    limits: dict[str, float] = {}
    for j in jobs:
        if j.scenario_file not in limits:
            limits[j.scenario_file] = float(sim.load_scenario(j.scenario_file).time_limit)
    return sorted(jobs, key=lambda j: (-limits[j.scenario_file], j.index))


def _ray_remote() -> Any:
    import ray

    @ray.remote(num_cpus=1)
    def run_remote(job: Job) -> dict[str, Any]:
        return run_job_safe(job)

    return run_remote


def _run_ray(
    jobs: Sequence[Job],
    address: str | None,
    timeout: float | None,
    on_out: Callable[[dict[str, Any]], None],
) -> int:
    """Runs `jobs` on Ray, at most one per cluster CPU at a time so that a job's clock
    starts about when it starts; one that runs past `timeout` [s] is cancelled (its
    worker killed) and becomes a failed row. Returns the cluster's CPU count."""
    try:
        import ray
    except ImportError:
        raise SuiteError("--engine ray needs Ray: pip install ray") from None
    started = False
    if not ray.is_initialized():
        kwargs: dict[str, Any] = {"log_to_driver": False, "logging_level": "ERROR"}
        where = (
            f"reach the Ray cluster at {address}"
            if address
            else "start a local Ray (or reach the one RAY_ADDRESS names)"
        )
        # No address and no RAY_ADDRESS: a fresh local Ray, never a stale cluster file's.
        target = address or os.environ.get("RAY_ADDRESS") or "local"
        try:
            ray.init(address=target, **kwargs)
        except ConnectionError as e:
            raise SuiteError(f"--engine ray: cannot {where}: {' '.join(str(e).split())}") from None
        started = True
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        remote = _ray_remote()
        todo = _longest_first(jobs)[::-1]
        running: dict[Any, tuple[Job, float]] = {}
        while todo or running:
            while todo and len(running) < max(1, cpus):
                job = todo.pop()
                running[remote.remote(job)] = (job, time.monotonic())
            wait_s = None
            if timeout is not None:
                first = min(t for _, t in running.values())
                wait_s = max(0.0, first + timeout - time.monotonic())
            done, _ = ray.wait(list(running), num_returns=1, timeout=wait_s)
            for ref in done:
                job, _ = running.pop(ref)
                try:
                    on_out(ray.get(ref))
                except ray.exceptions.RayError as e:
                    what = " ".join(str(e).split())[:300]
                    on_out(
                        failed_output(job, "worker_died", f"driver {job.driver}, episode {job.key}: {what}")
                    )
            if timeout is not None:
                now = time.monotonic()
                for ref, (job, t0) in list(running.items()):
                    if now - t0 >= timeout:
                        ray.cancel(ref, force=True)
                        del running[ref]
                        on_out(
                            failed_output(
                                job,
                                "timeout",
                                f"driver {job.driver}, episode {job.key}: ran past the per-episode "
                                f"wall-clock limit of {timeout:g} s (the suite's episode_timeout, "
                                "--episode-timeout); its Ray task was cancelled",
                                timeout,
                            )
                        )
        return cpus
    finally:
        if started:
            ray.shutdown()
