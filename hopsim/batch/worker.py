"""One mission in one process: the task that travels to a worker and the outcome that comes back.

The same :func:`execute_task` runs in a local child process and in a Ray worker, so both executors
produce identical records. A mission's own exceptions never escape: they come back as a
``crashed`` outcome with the traceback, and the batch goes on.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import shutil
import signal
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.connection import wait
from pathlib import Path
from typing import Any

from hopsim.batch.spec import MissionKey
from hopsim.errors import disk_full
from hopsim.records.schema import MissionRecord
from hopsim.status import CRASHED, INFRA_STATUSES, OK, TIMEOUT

MissionFn = Callable[..., dict[str, Any]]  # run_mission(cfg, out_dir, *, save_artifacts) -> record
DISK_FULL = "disk_full"  # a worker's result kind: the mission could not write (the batch stops; not stored)

__all__ = ["CRASHED", "DISK_FULL", "INFRA_STATUSES", "TIMEOUT", "MissionOutcome", "MissionTask", "execute_task",
           "failure_record"]


def default_mission_fn() -> MissionFn:
    """The real mission loop, imported lazily (it pulls in MuJoCo, rendering and perception)."""
    from hopsim.mission.loop import run_mission

    return run_mission


@dataclass(frozen=True)
class MissionTask:
    """Everything a worker needs; ``cfg`` is the resolved ScenarioConfig (a picklable pydantic model)."""

    key: MissionKey
    perception: str
    cfg: Any
    out_dir: str  # absolute mission directory
    save_artifacts: bool = True


@dataclass
class MissionOutcome:
    """What the parent stores: the record (real or synthesized for crash/timeout) and the error."""

    key: MissionKey
    record: dict[str, Any]
    error: str | None = None  # traceback or reason, for crashed/timeout
    wall_time_s: float = 0.0  # measured by the executor, s
    extra: dict[str, Any] = field(default_factory=dict)
    disk_full: str | None = None  # the mission could not write its results (what failed): not a result

    @property
    def status(self) -> str:
        return str(self.record.get("status", CRASHED))


def failure_record(task: MissionTask, status: str, error: str, wall_time_s: float) -> dict[str, Any]:
    """A record in the mission schema for a mission that produced none (so tables stay uniform)."""
    cfg = task.cfg
    goal = [float(cfg.goal.x_m), float(cfg.goal.y_m)] if cfg is not None else None
    start = [float(cfg.start.x_m), float(cfg.start.y_m), None] if cfg is not None else None
    return MissionRecord.new(
        status=status, scenario=task.key.scenario, planner=task.key.planner, perception=task.perception,
        seed=task.key.seed, goal=goal, start=start, final_distance_to_goal=None, progress_m=None, n_hops=0,
        wall_time_s=wall_time_s, hops=[], error=error,
    ).to_json()


def prepare_dir(out_dir: str) -> Path:
    """An empty mission directory: a re-run after a kill must not inherit a half-written hop_XX."""
    p = Path(out_dir)
    if p.exists():
        shutil.rmtree(p)
    p.mkdir(parents=True)
    return p


def execute_task(task: MissionTask, mission_fn: MissionFn | None) -> tuple[str, Any]:
    """Run one mission here; ``("ok", record)``, ``("error", traceback)`` or, when a write found the disk
    full, ``("disk_full", what failed)``; never raises."""
    try:
        fn = mission_fn or default_mission_fn()
        out = prepare_dir(task.out_dir)
        record = fn(task.cfg, out, save_artifacts=task.save_artifacts)
        if not isinstance(record, dict) or "status" not in record:
            return "error", f"mission returned {type(record).__name__} without a status"
        return OK, record
    except BaseException as exc:
        full = disk_full(exc)
        if full is not None:  # not the mission's fault: the batch stops, a re-run runs it again
            return DISK_FULL, f"{type(full).__name__}: {full}"
        return "error", traceback.format_exc()


def _die_with_parent() -> None:
    """Kill this mission (and its process group) as soon as the batch process dies.

    A SIGKILLed batch must leave no orphans: they would keep writing into a mission directory
    that the resumed batch is re-running. Forkserver children outlive their parent otherwise
    (PR_SET_PDEATHSIG would watch the forkserver, which itself waits for its children), so a
    thread waits on multiprocessing's parent sentinel, which becomes ready when the parent exits.
    """
    parent = multiprocessing.parent_process()
    if parent is None or parent.sentinel is None:
        return

    def watch() -> None:
        wait([parent.sentinel])
        with contextlib.suppress(OSError):
            os.killpg(os.getpgid(0), signal.SIGKILL)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def child_main(task: MissionTask, mission_fn: MissionFn | None, conn: Any, env: dict[str, str]) -> None:
    """Entry point of a local mission process (started by the forkserver)."""
    with contextlib.suppress(OSError):
        os.setpgid(0, 0)  # own process group: a timeout kills the mission's helpers too
    _die_with_parent()
    os.environ.update(env)
    t0 = time.perf_counter()
    kind, payload = execute_task(task, mission_fn)
    try:
        conn.send((kind, payload, time.perf_counter() - t0))
    finally:
        conn.close()
