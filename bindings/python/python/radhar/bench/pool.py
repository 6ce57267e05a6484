"""Episodes on worker processes that can be killed: the suite's local engine.

A :class:`concurrent.futures.ProcessPoolExecutor` cannot end one task that hangs (a
Python driver that sleeps or loops forever), nor survive a worker that dies (a driver
calling ``os._exit``, a crash in an extension). This pool gives every worker its own
pipe, sends it one job at a time and waits on all pipes and process sentinels at
once, so that it can

* kill the worker whose job has run past the per-episode wall-clock limit [s] and
  report that job as failed (``on_fail(job, kind, message)``), then start a fresh
  worker for the jobs still to run;
* report the job of a worker that died as failed, with its exit code;
* kill every worker when the caller is interrupted (Ctrl-C, SIGTERM turned into an
  exception by the CLI): nothing keeps running behind the user's back.

A job's clock starts when it is handed to a worker that has finished its set-up (the
collision table), so the limit is the episode's own time. Workers are started with
``spawn`` (the same fresh interpreter on every platform, no fork of a process whose
threads hold locks), ignore SIGINT (the parent decides what an interruption means) and,
on Linux, are killed by the kernel when the parent dies (SIGKILL included).
"""

from __future__ import annotations

import multiprocessing
import signal
import sys
import time
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any

__all__ = ["run_pool"]

#: A job's output, as the worker function returns it (plain, picklable data).
Output = Any


def _die_with_parent() -> None:
    """On Linux, asks the kernel to SIGKILL this process when its parent exits: a
    suite killed with SIGKILL leaves no worker (and no hung driver) behind."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


def _worker_main(conn: Connection, init: Callable[[], None], func: Callable[[Any], Output]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent()
    init()
    conn.send(("ready", None))
    while True:
        try:
            job = conn.recv()
        except EOFError:  # the parent has gone
            return
        if job is None:
            return
        conn.send(("done", func(job)))


class _Worker:
    def __init__(self, ctx: Any, init: Callable[[], None], func: Callable[[Any], Output]) -> None:
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child, init, func), daemon=True)
        self.proc.start()
        child.close()
        self.ready = False
        self.job: Any = None
        self.deadline = float("inf")

    def kill(self) -> None:
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join()
        self.conn.close()


def run_pool(
    jobs: Sequence[Any],
    *,
    workers: int,
    timeout: float | None,
    init: Callable[[], None],
    func: Callable[[Any], Output],
    on_done: Callable[[Output], None],
    on_fail: Callable[[Any, str, str], None],
) -> None:
    """Runs ``func(job)`` for every job on `workers` processes (``init()`` once in each),
    in the order given, calling ``on_done(output)`` as each finishes. A job that runs
    longer than `timeout` [s] (None: no limit) has its worker killed and is reported as
    ``on_fail(job, "timeout", message)``; one whose worker dies as
    ``on_fail(job, "worker_died", message)``. `init` and `func` must be importable
    module-level functions (they are sent to spawned interpreters)."""
    ctx = multiprocessing.get_context("spawn")
    todo = list(jobs)[::-1]  # popped from the end
    pool: list[_Worker] = []
    try:
        for _ in range(min(workers, len(todo))):
            pool.append(_Worker(ctx, init, func))
        while pool:
            now = time.monotonic()
            for w in list(pool):
                if w.job is not None and now >= w.deadline:
                    job = w.job
                    w.kill()
                    pool.remove(w)
                    on_fail(
                        job,
                        "timeout",
                        f"ran past the per-episode wall-clock limit of {timeout:g} s "
                        "(the suite's episode_timeout, --episode-timeout); its worker was killed",
                    )
                    if todo:
                        pool.append(_Worker(ctx, init, func))
            if not pool:
                break
            deadline = min(w.deadline for w in pool)
            wait_s = None if deadline == float("inf") else max(0.0, deadline - time.monotonic())
            handles: dict[Any, _Worker] = {}
            for w in pool:
                handles[w.conn] = w
                handles[w.proc.sentinel] = w
            for h in wait(list(handles), timeout=wait_s):
                w = handles[h]
                if w not in pool:
                    continue
                message = None
                try:
                    # A dead worker's pipe reads as EOF; a live one's as a message.
                    if w.conn.poll():
                        message = w.conn.recv()
                except (EOFError, OSError):
                    message = None
                if message is None:
                    if w.proc.is_alive() and h is w.conn:
                        continue
                    w.proc.join()
                    code = w.proc.exitcode
                    job = w.job
                    w.kill()
                    pool.remove(w)
                    if job is not None:
                        on_fail(job, "worker_died", f"its worker process died (exit code {code})")
                        if todo:
                            pool.append(_Worker(ctx, init, func))
                    elif not w.ready:
                        raise RuntimeError(f"a suite worker failed to start (exit code {code})")
                    continue
                kind, payload = message
                if kind == "done":
                    w.job, w.deadline = None, float("inf")
                    on_done(payload)
                w.ready = True
                if todo:
                    w.job = todo.pop()
                    w.deadline = float("inf") if timeout is None else time.monotonic() + timeout
                    w.conn.send(w.job)
                else:
                    w.conn.send(None)
                    w.proc.join()
                    w.conn.close()
                    pool.remove(w)
    finally:
        for w in pool:
            w.kill()
