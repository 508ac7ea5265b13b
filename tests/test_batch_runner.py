"""The batch runner with fake missions: grid, crash/timeout/segfault recording, resume, pairing, SIGKILL."""

from __future__ import annotations

import functools
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hopsim.batch.runner import run_batch
from hopsim.batch.spec import MissionKey
from hopsim.batch.store import Store
from hopsim.testing import fakes

ROOT = Path(__file__).resolve().parent.parent
PLANNERS = ["normal", "protrusion"]
SCEN = "valley-plateau"


def _run(out: Path, seeds: str = "0-3", fn=fakes.fake_mission, **kw):
    kw.setdefault("workers", 2)
    return run_batch([SCEN], PLANNERS, seeds, out=out, mission_fn=fn, valid_planners=PLANNERS,
                     progress=False, **kw)


def test_grid_runs_and_writes_artefacts(tmp_path: Path) -> None:
    s = _run(tmp_path / "r")
    assert (s.n_total, s.n_run, s.n_skipped) == (8, 8, 0)
    with Store(tmp_path / "r") as store:
        rows = store.missions()
        assert [(r["planner"], r["seed"]) for r in rows] == [(p, i) for p in PLANNERS for i in range(4)]
        assert store.count() == 8 and len(store.hops()) == sum(r["n_hops"] for r in rows)
    for r in rows:
        mdir = tmp_path / "r" / "missions" / SCEN / r["planner"] / f"seed_{r['seed']}"
        assert r["mission_dir"] == str(mdir.relative_to(tmp_path / "r"))
        assert json.loads((mdir / "record.json").read_text())["status"] == r["status"]
        assert (mdir / "config.yaml").is_file()


def test_crashes_timeouts_and_dead_processes_are_recorded(tmp_path: Path) -> None:
    _run(tmp_path / "c", "0-3", fakes.crashing_mission)
    _run(tmp_path / "h", "0-2", fakes.hanging_mission, timeout_s=2.0)
    _run(tmp_path / "k", "1-2", fakes.segfault_mission)
    with Store(tmp_path / "c") as c, Store(tmp_path / "h") as h, Store(tmp_path / "k") as k:
        crashed = {(r["planner"], r["seed"]): r for r in c.missions() if r["status"] == "crashed"}
        assert set(crashed) == {("normal", 1), ("protrusion", 1)}
        assert "RuntimeError: fake crash on seed 1" in crashed[("normal", 1)]["error"]
        assert "Traceback" in c.record(MissionKey(SCEN, "normal", 1))["error"]
        timed = [r for r in h.missions() if r["status"] == "timeout"]
        assert [(r["seed"]) for r in timed] == [1, 1] and "wall-time limit of 2 s" in timed[0]["error"]
        assert all(r["wall_time_s"] < 10 for r in timed)
        assert h.count() == 6  # the batch went on after the timeouts
        dead = {r["seed"]: r for r in k.missions() if r["planner"] == "normal"}
        assert dead[2]["status"] == "crashed" and "signal 9" in dead[2]["error"]
        assert dead[1]["status"] != "crashed"


def test_resume_skips_done_and_retry_failed(tmp_path: Path) -> None:
    out = tmp_path / "r"
    _run(out, "0-2", fakes.crashing_mission)
    s = _run(out, "0-4", fakes.crashing_mission)
    assert (s.n_skipped, s.n_run) == (6, 4)
    s = _run(out, "0-4", fakes.fake_mission, retry_failed=True)
    assert s.n_run == 4  # seeds 1 and 4 crashed for both planners
    with Store(out) as store:
        assert store.count() == 10 and not [r for r in store.missions() if r["status"] == "crashed"]


def test_run_dir_refuses_other_settings(tmp_path: Path) -> None:
    from hopsim.errors import UserError

    _run(tmp_path / "r", "0")
    with pytest.raises(UserError, match="perception"):
        _run(tmp_path / "r", "0", perception="vision")


def test_same_seed_same_terrain_and_noise_across_planners(tmp_path: Path) -> None:
    _run(tmp_path / "r", "0-3")
    with Store(tmp_path / "r") as store:
        for seed in range(4):
            a, b = (store.record(MissionKey(SCEN, p, seed)) for p in PLANNERS)
            assert a["terrain_key"] == b["terrain_key"]
            assert a["hops"][0]["noise"] == b["hops"][0]["noise"]
        assert store.record(MissionKey(SCEN, "normal", 0))["terrain_key"] != \
            store.record(MissionKey(SCEN, "normal", 1))["terrain_key"]


def test_results_do_not_depend_on_worker_count(tmp_path: Path) -> None:
    _run(tmp_path / "one", "0-2", workers=1)
    _run(tmp_path / "two", "0-2", workers=2)
    with Store(tmp_path / "one") as a, Store(tmp_path / "two") as b:
        strip = lambda rec: {k: v for k, v in rec.items() if k != "wall_time_s"}  # noqa: E731
        assert [strip(r) for r in a.records()] == [strip(r) for r in b.records()]


_SLOW_BATCH = """
import functools, sys
from hopsim.testing import fakes
from hopsim.batch.runner import run_batch
run_batch(["valley-plateau"], ["normal", "protrusion"], "0-9", workers=2, out=sys.argv[1], progress=False,
          valid_planners=["normal", "protrusion"], mission_fn=functools.partial(fakes.fake_mission, delay_s=0.3))
"""


def _rows(db: Path) -> list[tuple]:
    try:
        with sqlite3.connect(db, timeout=10) as con:
            return con.execute("SELECT scenario, planner, seed, id, finished_at FROM missions").fetchall()
    except sqlite3.OperationalError:  # the batch has created the file but not yet its tables
        return []


def test_resume_after_sigkill(tmp_path: Path) -> None:
    out = tmp_path / "r"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-c", _SLOW_BATCH, str(out)], env=env)
    db = out / "results.sqlite"
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        if db.is_file() and len(_rows(db)) >= 4:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    before = _rows(db)
    assert 4 <= len(before) < 20, "kill came too late to test resume"
    # mission processes die with their parent (PDEATHSIG): no orphan may write a record afterwards
    time.sleep(0.3)
    n_records = len(list(out.glob("missions/*/*/*/record.json")))
    time.sleep(1.0)  # > the fake's 0.3 s: a surviving orphan would have finished by now
    assert len(list(out.glob("missions/*/*/*/record.json"))) == n_records
    res = subprocess.run([sys.executable, "-c", _SLOW_BATCH, str(out)], env=env, timeout=120)
    assert res.returncode == 0
    after = _rows(db)
    keys = [r[:3] for r in after]
    assert len(keys) == len(set(keys)) == 20
    assert set(before) <= set(after)  # nothing stored before the kill was lost or re-run
    for scen, planner, seed, *_ in after:
        rec = json.loads((out / "missions" / scen / planner / f"seed_{seed}" / "record.json").read_text())
        assert (rec["planner"], rec["seed"]) == (planner, seed)


def test_partial_mission_fn_preloads_its_module() -> None:
    from hopsim.batch.runner import DEFAULT_PRELOAD, VISION_PRELOAD, _preload
    from hopsim.batch.worker import MissionTask

    assert _preload(functools.partial(fakes.fake_mission, delay_s=1), []) == ("hopsim.testing.fakes",)
    key = MissionKey("flat-rocky", "normal", 0)
    oracle, vision = MissionTask(key, "oracle", None, "/x"), MissionTask(key, "vision", None, "/x")
    assert _preload(None, [oracle]) == DEFAULT_PRELOAD and "hopsim.mission.loop" in DEFAULT_PRELOAD
    assert _preload(None, [oracle, vision]) == DEFAULT_PRELOAD + VISION_PRELOAD


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads the thread count from /proc")
def test_the_preloaded_forkserver_stays_single_threaded() -> None:
    """The forkserver forks every mission: a library that started a thread at import would be forked mid-lock."""
    from hopsim.batch.runner import DEFAULT_PRELOAD, VISION_PRELOAD

    code = ("import importlib, sys\n"
            f"for m in {DEFAULT_PRELOAD + VISION_PRELOAD!r}: importlib.import_module(m)\n"
            "print([l.split()[1] for l in open('/proc/self/status') if l.startswith('Threads:')][0])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert out.stdout.strip() == "1", out.stdout + out.stderr


_SLOW_BATCH_REPORTING = """
import functools, sys
from hopsim.testing import fakes
from hopsim.batch.runner import BatchInterrupted, run_batch
try:
    s = run_batch(["valley-plateau"], ["normal", "protrusion"], "0-9", workers=2, out=sys.argv[1], progress=False,
                  valid_planners=["normal", "protrusion"],
                  mission_fn=functools.partial(fakes.fake_mission, delay_s=0.3))
    print("DONE", s.n_run, s.n_skipped, flush=True)
except BatchInterrupted as stop:
    print("STOPPED", stop.signal_name, stop.summary.n_run, stop.line(), flush=True)
    sys.exit(143)
except Exception as exc:
    print("ERROR", type(exc).__name__, exc, flush=True)
    sys.exit(2)
"""


def _wait_rows(db: Path, n: int, proc: subprocess.Popen | None = None) -> None:
    """Until the store holds ``n`` missions, ``proc`` has ended, or 90 s have passed."""
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        if (db.is_file() and len(_rows(db)) >= n) or (proc is not None and proc.poll() is not None):
            return
        time.sleep(0.05)


def test_a_second_batch_on_a_directory_in_use_stops_at_once(tmp_path: Path) -> None:
    """Two real batch processes on one --out: the second stops before any work, naming the first; once the
    first is gone (even SIGKILLed: the kernel drops its lock) the directory can be resumed."""
    out = tmp_path / "r"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    first = subprocess.Popen([sys.executable, "-c", _SLOW_BATCH_REPORTING, str(out)], env=env,
                             stdout=subprocess.PIPE, text=True)
    try:
        _wait_rows(out / "results.sqlite", 1, first)
        t0 = time.monotonic()
        second = subprocess.run([sys.executable, "-c", _SLOW_BATCH_REPORTING, str(out)], env=env,
                                capture_output=True, text=True, timeout=60)
        assert time.monotonic() - t0 < 20
        assert second.returncode == 2, second.stdout + second.stderr
        line = second.stdout.strip()
        assert line.startswith("ERROR UserError") and "in use by another hopsim batch" in line
        assert f"pid {first.pid}" in line and "\n" not in line
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait(30)
    n_before = len(_rows(out / "results.sqlite"))
    again = subprocess.run([sys.executable, "-c", _SLOW_BATCH_REPORTING, str(out)], env=env,
                           capture_output=True, text=True, timeout=120)
    assert again.returncode == 0 and again.stdout.startswith("DONE"), again.stdout + again.stderr
    keys = [r[:3] for r in _rows(out / "results.sqlite")]
    assert len(keys) == len(set(keys)) == 20 and n_before < 20  # every mission once, none twice


def test_sigterm_says_what_finished_and_a_plain_rerun_completes(tmp_path: Path) -> None:
    out = tmp_path / "r"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-c", _SLOW_BATCH_REPORTING, str(out)], env=env,
                            stdout=subprocess.PIPE, text=True)
    _wait_rows(out / "results.sqlite", 4, proc)
    proc.send_signal(signal.SIGTERM)
    stdout, _ = proc.communicate(timeout=30)
    assert proc.returncode == 143, stdout
    assert stdout.startswith("STOPPED SIGTERM") and "of 20 in the grid" in stdout and "plain re-run" in stdout
    before = _rows(out / "results.sqlite")
    assert 4 <= len(before) < 20
    res = subprocess.run([sys.executable, "-c", _SLOW_BATCH_REPORTING, str(out)], env=env,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and res.stdout.split()[:3] == ["DONE", str(20 - len(before)), str(len(before))]
    keys = [r[:3] for r in _rows(out / "results.sqlite")]
    assert len(keys) == len(set(keys)) == 20 and set(before) <= set(_rows(out / "results.sqlite"))


def test_the_cli_prints_one_line_with_the_resume_command(tmp_path: Path, monkeypatch, capsys) -> None:
    """hopsim batch on an interrupt: one stderr line with what finished and the command to resume."""
    import hopsim.batch.runner as runner
    from hopsim.batch.runner import BatchInterrupted, BatchSummary
    from hopsim.cli import main

    def stopped(*args, **kwargs):
        raise BatchInterrupted(BatchSummary(tmp_path, 20, 3, 5, {"success": 5}), "SIGTERM")

    monkeypatch.setattr(runner, "run_batch", stopped)
    argv = ["batch", "valley-plateau", "--seeds", "0-9", "--out", str(tmp_path)]
    monkeypatch.setattr(sys, "argv", ["hopsim", *argv])
    assert main(argv) == 143
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "stopped by SIGTERM: 5 missions finished in this call, 8 of 20" in err[0]
    assert err[0].endswith(f"resume: hopsim batch valley-plateau --seeds 0-9 --out {tmp_path}")
