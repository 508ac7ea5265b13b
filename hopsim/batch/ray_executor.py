"""The Ray executor: the same tasks and the same :func:`execute_task`, on a Ray cluster.

At most ``workers`` missions are in flight, so a mission's wall-time clock starts when it is
submitted and its limit means the same as locally. ``max_calls=1`` gives each mission a fresh
worker process (MuJoCo/GL state never leaks from one mission into the next).
Artefacts are written by the worker into the run directory, which must be on a shared filesystem
for multi-node clusters; the record itself always comes back to the driver and into the store.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from hopsim.batch.executors import OnDone, worker_env
from hopsim.batch.worker import (
    CRASHED,
    DISK_FULL,
    TIMEOUT,
    MissionFn,
    MissionOutcome,
    MissionTask,
    execute_task,
    failure_record,
)
from hopsim.errors import UserError
from hopsim.status import OK

INSTALL_HINT = "--executor ray needs Ray, which is not installed; install it with: pip install 'hopsim[ray]'"


def require_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise UserError(INSTALL_HINT) from None
    return ray


def _ray_entry(task: MissionTask, mission_fn: MissionFn | None, env: dict[str, str]) -> tuple[str, Any, float]:
    os.environ.update(env)
    t0 = time.perf_counter()
    kind, payload = execute_task(task, mission_fn)
    return kind, payload, time.perf_counter() - t0


def run_ray(tasks: Iterable[MissionTask], mission_fn: MissionFn | None, *, workers: int, timeout_s: float,
            on_done: OnDone, address: str | None = None, threads_per_worker: int = 1) -> None:
    """Run every task on Ray; ``on_done`` is called here, once per task, as each finishes."""
    ray = require_ray()
    started_here = False
    if not ray.is_initialized():
        try:
            if address:
                ray.init(address=address, include_dashboard=False, log_to_driver=False)
            else:  # a local instance; its workers must find hopsim even when it is not pip-installed
                root = str(Path(__file__).resolve().parents[2])
                path = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                         runtime_env={"env_vars": {"PYTHONPATH": path}})
        except ConnectionError as exc:
            raise UserError(f"--address {address}: cannot connect to the Ray cluster ({exc})") from None
        started_here = True
    env = worker_env(threads_per_worker)
    remote = ray.remote(num_cpus=1, max_retries=0, max_calls=1)(_ray_entry)
    pending = list(tasks)
    pending.reverse()  # pop() from the end keeps grid order
    inflight: dict[Any, tuple[MissionTask, float]] = {}
    try:
        while pending or inflight:
            while pending and len(inflight) < workers:
                task = pending.pop()
                inflight[remote.remote(task, mission_fn, env)] = (task, time.monotonic())
            first_deadline = min(t0 + timeout_s for _, t0 in inflight.values())
            ready, _ = ray.wait(list(inflight), num_returns=1,
                                timeout=max(0.0, min(first_deadline - time.monotonic(), 1.0)))
            for ref in ready:
                task, t0 = inflight.pop(ref)
                on_done(_collect(ray, ref, task, time.monotonic() - t0))
            now = time.monotonic()
            for ref, (task, t0) in list(inflight.items()):
                if now - t0 > timeout_s:
                    ray.cancel(ref, force=True)
                    inflight.pop(ref)
                    msg = f"mission exceeded the wall-time limit of {timeout_s:g} s and was killed"
                    on_done(MissionOutcome(task.key, failure_record(task, TIMEOUT, msg, now - t0), msg, now - t0))
    finally:
        for ref in inflight:
            ray.cancel(ref, force=True)
        if started_here:
            ray.shutdown()


def _collect(ray: Any, ref: Any, task: MissionTask, wall: float) -> MissionOutcome:
    try:
        kind, payload, _inner = ray.get(ref)
    except Exception as exc:  # worker died (segfault, OOM kill): Ray raises instead of returning
        msg = f"mission worker died: {type(exc).__name__}: {exc}"
        return MissionOutcome(task.key, failure_record(task, CRASHED, msg, wall), msg, wall)
    if kind == OK:
        return MissionOutcome(task.key, payload, None, wall)
    return MissionOutcome(task.key, failure_record(task, CRASHED, payload, wall), payload, wall,
                          disk_full=payload if kind == DISK_FULL else None)
