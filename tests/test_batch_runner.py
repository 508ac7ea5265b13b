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
    from hopsim.batch.runner import _module_of

    assert _module_of(functools.partial(fakes.fake_mission, delay_s=1)) == ("hopsim.testing.fakes",)
    assert _module_of(None) == ("hopsim.mission.loop",)
