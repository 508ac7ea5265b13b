"""A full disk ends a batch with one line and loses nothing (issue 25, item 5): what finished is in the
store and on disk, readable; the store rebuilds from the records; a plain re-run after freeing space
runs the rest, each mission once. Tested with a real size-limited file system where the machine lets
the test mount one (root with CAP_SYS_ADMIN), and with ENOSPC injected at a worker's and at the
store's write call everywhere."""

from __future__ import annotations

import functools
import json
import os
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from hopsim.batch import runner
from hopsim.batch.runner import BatchDiskFullError, run_batch
from hopsim.batch.store import Store, mission_records
from hopsim.errors import disk_full
from hopsim.records.schema import load_record
from hopsim.testing import fakes

ROOT = Path(__file__).resolve().parent.parent
PLANNERS = ["normal", "protrusion"]
SCEN = "valley-plateau"


def _run(out: Path, seeds: str, fn, **kw):
    kw.setdefault("workers", 1)
    return run_batch([SCEN], PLANNERS, seeds, out=out, mission_fn=fn, valid_planners=PLANNERS, progress=False, **kw)


def _each_once(out: Path, n: int) -> None:
    with Store(out) as store:
        rows = store.missions()
        keys = [(r["planner"], r["seed"]) for r in rows]
        assert len(keys) == len(set(keys)) == n
        assert all(r["status"] != "crashed" for r in rows)
    assert len(mission_records(out)) == n
    for path in mission_records(out).values():
        load_record(path)  # every record on disk complete and readable


def test_disk_full_is_found_through_the_exception_chain() -> None:
    full = OSError(28, "No space left on device")
    try:
        try:
            raise full
        except OSError as exc:
            raise RuntimeError("while saving the hop") from exc
    except RuntimeError as wrapped:
        assert disk_full(wrapped) is full
    assert disk_full(sqlite3.OperationalError("database or disk is full")) is not None
    assert disk_full(OSError(13, "Permission denied")) is None and disk_full(ValueError("x")) is None


def test_a_mission_that_finds_the_disk_full_stops_the_batch_and_reruns(tmp_path: Path) -> None:
    out = tmp_path / "r"
    with pytest.raises(BatchDiskFullError) as stop:
        _run(out, "0-4", functools.partial(fakes.disk_full_mission, full_from_seed=2))
    line = stop.value.line()
    assert "\n" not in line and "the disk is full" in line and "No space left on device" in line
    assert "4 missions finished in this call, 4 of 10 in the grid" in line and "re-run the same command" in line
    with Store(out) as store:  # the mission that could not write is not a result: not stored, not crashed
        assert [(r["planner"], r["seed"]) for r in store.missions()] == [(p, s) for p in PLANNERS for s in (0, 1)]
    again = _run(out, "0-4", fakes.fake_mission)
    assert (again.n_skipped, again.n_run) == (4, 6)
    _each_once(out, 10)


def test_a_store_that_finds_the_disk_full_stops_the_batch_and_rebuilds(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "s"
    real_put, calls = Store.put, []

    def put(self: Store, *args, **kwargs) -> None:
        calls.append(1)
        if len(calls) == 3:
            raise sqlite3.OperationalError("database or disk is full")
        real_put(self, *args, **kwargs)

    monkeypatch.setattr(Store, "put", put)
    with pytest.raises(BatchDiskFullError, match="disk is full"):
        _run(out, "0-3", fakes.fake_mission)
    monkeypatch.setattr(Store, "put", real_put)
    assert len(mission_records(out)) == 3  # the third mission's record reached the disk, not the store
    with Store(out) as store:  # opening re-indexes it: the store rebuilds from the records
        assert store.count() == 3
    (out / "results.sqlite").unlink()
    with Store(out) as store:
        assert store.count() == 3
    again = _run(out, "0-3", fakes.fake_mission)
    assert (again.n_skipped, again.n_run) == (3, 5)
    _each_once(out, 8)


def test_the_cli_says_it_in_one_line_and_exits_74(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    from hopsim.cli import main

    summary = runner.BatchSummary(tmp_path, 10, 2, 3, {"reached_goal": 3})

    def full(*args, **kwargs):
        raise BatchDiskFullError(summary, "OSError: [Errno 28] No space left on device: 'x/record.json'")

    monkeypatch.setattr(runner, "run_batch", full)
    code = main(["batch", SCEN, "--planners", "normal", "--seeds", "0-4", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert code == 74 and len(err.splitlines()) == 1
    assert err.startswith("hopsim batch: the disk is full") and "5 of 10 in the grid" in err


def _can_mount(mnt: Path) -> bool:
    if os.geteuid() != 0:
        return False
    mnt.mkdir()
    ok = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=400k", "tmpfs", str(mnt)], capture_output=True).returncode
    return ok == 0


BATCH = textwrap.dedent("""
    import functools, sys
    from hopsim.batch.runner import BatchDiskFullError, run_batch
    from hopsim.testing import fakes
    fn = functools.partial(fakes.padded_mission, pad_bytes=8192)
    try:
        s = run_batch(["valley-plateau"], ["normal", "protrusion"], "0-19", out=sys.argv[1], mission_fn=fn,
                      valid_planners=["normal", "protrusion"], workers=2, progress=False)
    except BatchDiskFullError as stop:
        print(stop.line()); sys.exit(74)
    print(s.line())
""")


def test_a_real_full_file_system(tmp_path: Path) -> None:
    mnt = tmp_path / "small"
    if not _can_mount(mnt):
        pytest.skip("cannot mount a size-limited tmpfs here (needs root with CAP_SYS_ADMIN); "
                    "the injected-ENOSPC tests above cover the same paths")
    try:
        out = mnt / "run"
        cmd = [sys.executable, "-c", BATCH, str(out)]
        first = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=ROOT)
        assert first.returncode == 74, first.stdout + first.stderr[-2000:]
        assert "the disk is full" in first.stdout and "Traceback" not in first.stderr
        n_done = len(mission_records(out))
        assert 0 < n_done < 40  # some finished before the disk filled
        for path in mission_records(out).values():
            json.loads(path.read_text())  # complete, whatever write found the disk full
        subprocess.run(["mount", "-o", "remount,size=8m", str(mnt)], check=True)  # space freed
        with Store(out) as store:  # what reached the disk is in the store, re-indexed if need be
            assert store.count() == n_done
        again = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=ROOT)
        assert again.returncode == 0, again.stdout + again.stderr[-2000:]
        assert "40 in the grid" in again.stdout
        _each_once(out, 40)
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)
