"""The local executor: each mission in its own process, at most ``workers`` at a time, with a wall-time limit.

Processes come from a forkserver: forking a small, single-threaded server is cheap and safe (the
parent holds a tqdm thread and an SQLite connection, which a plain fork would copy), and preloading
the mission module there means each mission does not pay MuJoCo's import again.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from contextlib import contextmanager, suppress
from multiprocessing.connection import wait
from typing import Any

from hopsim.batch.worker import (
    CRASHED,
    DISK_FULL,
    TIMEOUT,
    MissionFn,
    MissionOutcome,
    MissionTask,
    child_main,
    failure_record,
)
from hopsim.status import OK

OnDone = Callable[[MissionOutcome], None]

# One BLAS/OpenMP thread per mission: N workers on N cores scale; N workers × M threads thrash.
# LP_NUM_THREADS: Mesa's llvmpipe (software EGL/OSMesa) otherwise starts one render thread per core.
THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS",
              "LP_NUM_THREADS")
KILL_GRACE_S = 2.0  # after SIGTERM, the mission gets this long before SIGKILL


GL_ENV = ("MUJOCO_GL", "PYOPENGL_PLATFORM")  # chosen once by the parent, before any mujoco import


def worker_env(threads: int) -> dict[str, str]:
    """Thread-limit variables (unless the user set them) and the parent's GL backend choice."""
    env = {k: os.environ.get(k, str(threads)) for k in THREAD_ENV}
    env.update({k: os.environ[k] for k in GL_ENV if os.environ.get(k)})
    return env


@contextmanager
def _env(values: dict[str, str]):
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _context(preload: Sequence[str], env: dict[str, str]) -> Any:
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(list(preload))
    # The forkserver inherits the environment at its start, so numpy is loaded there with one thread.
    with _env(env):
        from multiprocessing import forkserver

        forkserver.ensure_running()
    return ctx


def _kill(proc: Any) -> None:
    """Terminate the mission's process group, then SIGKILL what is left."""
    pid = proc.pid
    for sig, wait_s in ((signal.SIGTERM, KILL_GRACE_S), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(pid, sig)
        except (ProcessLookupError, PermissionError):
            with suppress(ProcessLookupError):
                os.kill(pid, sig)
        proc.join(wait_s)
        if not proc.is_alive():
            return


class _Running:
    def __init__(self, task: MissionTask, proc: Any, conn: Any, timeout_s: float) -> None:
        self.task, self.proc, self.conn, self.timeout_s = task, proc, conn, timeout_s
        self.deadline = time.monotonic() + timeout_s
        self.t0 = time.perf_counter()


def run_local(tasks: Iterable[MissionTask], mission_fn: MissionFn | None, *, workers: int, timeout_s: float,
              on_done: OnDone, preload: Sequence[str] = (), threads_per_worker: int = 1) -> None:
    """Run every task; ``on_done`` is called in this process, once per task, as each finishes."""
    env = worker_env(threads_per_worker)
    ctx = _context(preload, env)
    pending = deque(tasks)
    running: list[_Running] = []
    try:
        while pending or running:
            while pending and len(running) < workers:
                task = pending.popleft()
                recv, send = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=child_main, args=(task, mission_fn, send, env), daemon=False,
                                   name=f"mission-{task.key.scenario}-{task.key.planner}-{task.key.seed}")
                proc.start()
                send.close()  # only the child writes; EOF on recv then means the child is gone
                running.append(_Running(task, proc, recv, timeout_s))
            now = time.monotonic()
            next_deadline = min(r.deadline for r in running)
            wait([r.conn for r in running] + [r.proc.sentinel for r in running],
                 timeout=max(0.0, min(next_deadline - now, 1.0)))
            still: list[_Running] = []
            for r in running:
                outcome = _poll(r)
                if outcome is None:
                    still.append(r)
                else:
                    on_done(outcome)
            running = still
    finally:
        for r in running:  # interrupted (Ctrl-C, error in on_done): leave no mission behind
            _kill(r.proc)
            r.conn.close()


def _why(code: int | None) -> str:
    return f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"


def _poll(r: _Running) -> MissionOutcome | None:
    """The outcome of a running mission if it has one now (result, death or timeout), else None."""
    wall = time.perf_counter() - r.t0
    if r.conn.poll():
        try:
            kind, payload, _inner = r.conn.recv()
        except (EOFError, OSError):
            kind, payload = "died", None
        r.conn.close()
        r.proc.join(10.0)
        if r.proc.is_alive():
            _kill(r.proc)
        if kind == OK:
            return MissionOutcome(r.task.key, payload, None, wall)
        if kind == DISK_FULL:
            return MissionOutcome(r.task.key, failure_record(r.task, CRASHED, payload, wall), payload, wall,
                                  disk_full=payload)
        if kind == "error":
            return MissionOutcome(r.task.key, failure_record(r.task, CRASHED, payload, wall), payload, wall)
        msg = f"mission process died without a result ({_why(r.proc.exitcode)})"
        return MissionOutcome(r.task.key, failure_record(r.task, CRASHED, msg, wall), msg, wall)
    if not r.proc.is_alive():
        r.conn.close()
        msg = f"mission process died without a result ({_why(r.proc.exitcode)})"
        return MissionOutcome(r.task.key, failure_record(r.task, CRASHED, msg, wall), msg, wall)
    if time.monotonic() > r.deadline:
        _kill(r.proc)
        r.conn.close()
        msg = f"mission exceeded the wall-time limit of {r.timeout_s:g} s and was killed"
        return MissionOutcome(r.task.key, failure_record(r.task, TIMEOUT, msg, wall), msg, wall)
    return None
