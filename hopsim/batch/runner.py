"""``hopsim batch``: run the scenario × planner × seed grid, store each result as it arrives, resume.

Resume works at mission granularity: a mission is either in the store (committed in one
transaction when it finished) or it is run again from an empty directory. Nothing in between
can exist, so a SIGKILL at any moment loses only the missions that were still running.
"""

from __future__ import annotations

import functools
import signal
import sys
from collections import defaultdict
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from hopsim.batch.lock import exclusive_run_dir
from hopsim.batch.spec import DEFAULT_TIMEOUT_S, BatchSpec, MissionKey, make_spec, mission_overrides
from hopsim.batch.store import SUCCESS, Store
from hopsim.batch.worker import MissionFn, MissionOutcome, MissionTask
from hopsim.errors import check_out_dir, disk_full
from hopsim.status import LOCAL_EXECUTOR, ORACLE, RAY_EXECUTOR

# Imported once in the forkserver, not once per mission process: the mission loop, and the modules its stages
# import lazily (terrain generation pulls in trimesh: ~0.15 s a mission). Vision adds pycolmap and Open3D
# (~1.3 s a mission); none of them starts a thread at import (the forkserver stays single-threaded).
DEFAULT_PRELOAD = ("hopsim.mission.loop", "hopsim.terrain.generators", "hopsim.evaluation.judge")
VISION_PRELOAD = ("pycolmap", "open3d", "open3d.core")


@dataclass
class BatchSummary:
    """What a batch did (the CLI prints it; tests check it)."""

    run_dir: Path
    n_total: int  # missions in the grid
    n_skipped: int  # already in the store (resume)
    n_run: int  # run by this call
    statuses: dict[str, int] = field(default_factory=dict)  # of the missions run by this call

    @property
    def n_left(self) -> int:
        """Missions of the grid not in the store (those a stopped batch interrupted included)."""
        return self.n_total - self.n_skipped - self.n_run

    def progress(self) -> str:
        """What a stopped batch leaves: finished in this call, and stored in all."""
        return (f"{self.n_run} missions finished in this call, {self.n_total - self.n_left} of {self.n_total} in "
                f"the grid are in {self.run_dir}")

    def line(self) -> str:
        st = ", ".join(f"{k} {v}" for k, v in sorted(self.statuses.items())) or "nothing to run"
        return (f"{self.run_dir}: {self.n_run} run, {self.n_skipped} already done, "
                f"{self.n_total} in the grid ({st})")


class BatchInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped the batch: what finished is in the store, the missions it interrupted are
    not (a plain re-run runs them). ``summary`` is what this call did; ``signal_name`` what stopped it."""

    def __init__(self, summary: BatchSummary, signal_name: str) -> None:
        super().__init__(signal_name)
        self.summary, self.signal_name = summary, signal_name

    def line(self) -> str:
        return (f"stopped by {self.signal_name}: {self.summary.progress()}; the {self.summary.n_left} others "
                f"(those interrupted included) run on a plain re-run of the same command")


class BatchDiskFullError(Exception):
    """A write found the disk full (a mission's files or the store): the batch stopped there. What
    finished is in the store and on disk, every record complete (records are written to a temporary file
    and renamed; the store commits a mission in one transaction); the mission that could not write and
    those interrupted are not stored, so a plain re-run after freeing space runs them."""

    def __init__(self, summary: BatchSummary, what: str) -> None:
        super().__init__(what)
        self.summary, self.what = summary, what

    def line(self) -> str:
        return (f"the disk is full ({self.what}): {self.summary.progress()}; free space, then re-run the same "
                f"command for the {self.summary.n_left} others")


class _DiskFullError(Exception):
    """Raised inside the run when a write found the disk full; :func:`execute_spec` turns it into
    :class:`BatchDiskFullError` with the summary."""


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt in the main thread, so a stopped batch unwinds like Ctrl-C: the
    running missions are killed, the store is closed, and the caller can say what finished."""
    def raise_interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt("SIGTERM")

    try:
        previous = signal.signal(signal.SIGTERM, raise_interrupt)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class _Progress:
    """tqdm bar with ETA and running success rates per planner (over all scenarios)."""

    def __init__(self, total: int, initial: int, planners: Sequence[str], enabled: bool,
                 prior: dict[str, list[int]]) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, initial=initial, unit="mission", disable=not enabled,
                        dynamic_ncols=True, file=sys.stderr, smoothing=0.1)
        self.planners = list(planners)
        self.wins: dict[str, list[int]] = defaultdict(lambda: [0, 0], {k: list(v) for k, v in prior.items()})
        self._postfix()

    def _postfix(self) -> None:
        parts = []
        for p in self.planners:
            ok, n = self.wins[p]
            parts.append(f"{p} {ok}/{n}" + (f" {100 * ok / n:.0f}%" if n else ""))
        self.bar.set_postfix_str(" | ".join(parts), refresh=False)

    def update(self, outcome: MissionOutcome) -> None:
        w = self.wins[outcome.key.planner]
        w[0] += int(outcome.status == SUCCESS)
        w[1] += 1
        self._postfix()
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()


def _preload(fn: MissionFn | None, tasks: Sequence[MissionTask]) -> tuple[str, ...]:
    """What the forkserver imports: the default mission's modules (with vision's libraries when the grid
    has a vision mission), or the module of a custom mission function."""
    if fn is None:
        return DEFAULT_PRELOAD + (VISION_PRELOAD if any(t.perception != ORACLE for t in tasks) else ())
    while isinstance(fn, functools.partial):
        fn = fn.func
    mod = getattr(fn, "__module__", None)
    return (mod,) if mod and mod != "__main__" else ()


def build_tasks(spec: BatchSpec, done: set[MissionKey]) -> list[MissionTask]:
    """Resolve every missing cell's config now, so a bad --set fails before any mission starts."""
    from hopsim.config import load_scenario

    src = {label: s for s, label in spec.labels.items()}
    root = spec.run_dir.resolve()
    tasks = []
    for key in spec.grid():
        if key in done:
            continue
        cfg = load_scenario(src[key.scenario], mission_overrides(spec, key))
        if cfg.name != key.scenario:  # the scenario file may name itself; paths/tables use the label
            cfg = cfg.model_copy(update={"name": key.scenario})
        tasks.append(MissionTask(key, spec.perception, cfg, str(root / key.rel_dir()), spec.save_artifacts))
    return tasks


def execute_spec(spec: BatchSpec, *, mission_fn: MissionFn | None = None, progress: bool = True,
                 threads_per_worker: int = 1) -> BatchSummary:
    """Run (or resume) a validated batch, holding the run directory's lock (:mod:`hopsim.batch.lock`).

    SIGINT or SIGTERM raises :class:`BatchInterrupted` with what this call finished, a full disk
    :class:`BatchDiskFullError`."""
    if spec.executor == RAY_EXECUTOR:
        from hopsim.batch.ray_executor import require_ray

        require_ray()  # fail with the install hint before touching the run directory
    check_out_dir(spec.run_dir)  # before any scenario is resolved or mission started
    if mission_fn is None:
        from hopsim.render.gl import select_gl_backend

        select_gl_backend()  # the workers (forkserver, Ray) inherit MUJOCO_GL before importing mujoco
    summary = BatchSummary(spec.run_dir, len(spec.grid()), 0, 0, {})
    try:
        with _sigterm_as_interrupt(), exclusive_run_dir(spec.run_dir):
            _execute(spec, summary, mission_fn, progress, threads_per_worker)
    except KeyboardInterrupt as exc:
        raise BatchInterrupted(summary, "SIGTERM" if str(exc) == "SIGTERM" else "SIGINT") from None
    except _DiskFullError as exc:
        raise BatchDiskFullError(summary, str(exc)) from None
    except Exception as exc:  # the store or batch.json could not be written
        full = disk_full(exc)
        if full is None:
            raise
        raise BatchDiskFullError(summary, f"{type(full).__name__}: {full}") from None
    return summary


def _execute(spec: BatchSpec, summary: BatchSummary, mission_fn: MissionFn | None, progress: bool,
             threads_per_worker: int) -> None:
    """Resume from the store and run the rest, counting into ``summary`` as missions finish."""
    with Store(spec.run_dir) as store:
        store.bind_spec(spec)
        done = store.done_keys(retry_failed=spec.retry_failed)
        grid = spec.grid()
        in_grid_done = [k for k in grid if k in done]
        summary.n_skipped = len(in_grid_done)
        done_here = set(in_grid_done)
        prior: dict[str, list[int]] = defaultdict(lambda: [0, 0])
        for row in store.missions():  # the bar's success rates start from the resumed results
            k = MissionKey(row["scenario"], row["planner"], int(row["seed"]))
            if k in done_here:
                prior[k.planner][0] += int(row["success"])
                prior[k.planner][1] += 1
        tasks = build_tasks(spec, done)
        bar = _Progress(len(grid), len(in_grid_done), spec.planners, progress, prior)

        def on_done(outcome: MissionOutcome) -> None:
            if outcome.disk_full is not None:
                raise _DiskFullError(f"mission {outcome.key.rel_dir()}: {outcome.disk_full}")
            try:
                store.put(outcome, spec.perception, str(outcome.key.rel_dir()))
            except Exception as exc:
                full = disk_full(exc)
                if full is None:
                    raise
                raise _DiskFullError(f"storing {outcome.key.rel_dir()} in {store.path}: {full}") from None
            summary.statuses[outcome.status] = summary.statuses.get(outcome.status, 0) + 1
            summary.n_run += 1
            bar.update(outcome)

        try:
            if not tasks:
                pass
            elif spec.executor == RAY_EXECUTOR:
                from hopsim.batch.ray_executor import run_ray

                run_ray(tasks, mission_fn, workers=spec.workers, timeout_s=spec.timeout_s, on_done=on_done,
                        address=spec.address, threads_per_worker=threads_per_worker)
            else:
                from hopsim.batch.executors import run_local

                run_local(tasks, mission_fn, workers=spec.workers, timeout_s=spec.timeout_s, on_done=on_done,
                          preload=_preload(mission_fn, tasks), threads_per_worker=threads_per_worker)
        finally:
            bar.close()


def run_batch(scenarios: Sequence[str], planners: str | Sequence[str] = "normal,protrusion",
              seeds: str | Sequence[int] = "0-9", *, perception: str = ORACLE, workers: int = 1,
              executor: str = LOCAL_EXECUTOR, timeout_s: float = DEFAULT_TIMEOUT_S, out: str | Path | None = None,
              overrides: Sequence[str] = (), address: str | None = None, retry_failed: bool = False,
              save_artifacts: bool = True, progress: bool = True, mission_fn: MissionFn | None = None,
              valid_planners: Sequence[str] | None = None, threads_per_worker: int = 1) -> BatchSummary:
    """The ``hopsim batch`` command as a function (user mistakes raise :class:`UserError`).

    ``mission_fn`` replaces the real mission loop (tests, benchmarks); it must be importable by
    name in worker processes (a module-level function or a functools.partial of one).
    ``valid_planners`` overrides the planner registry for validation (tests with fake planners).
    """
    spec = make_spec(scenarios, planners, seeds, perception=perception, overrides=overrides, workers=workers,
                     executor=executor, timeout_s=timeout_s, address=address, run_dir=out,
                     save_artifacts=save_artifacts, retry_failed=retry_failed, valid_planners=valid_planners)
    return execute_spec(spec, mission_fn=mission_fn, progress=progress, threads_per_worker=threads_per_worker)
