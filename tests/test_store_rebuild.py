"""The store is an index of the records on disk: lost or corrupt, it is rebuilt; resume re-runs nothing."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from hopsim.batch.runner import run_batch
from hopsim.batch.store import DB_NAME, Store
from hopsim.cli import main
from hopsim.testing import fakes

PLANNERS = ["normal", "protrusion"]
SCEN = "valley-plateau"


def _run(out: Path, seeds: str = "0-2", fn=fakes.fake_mission):
    return run_batch([SCEN], PLANNERS, seeds, out=out, mission_fn=fn, valid_planners=PLANNERS, workers=1,
                     progress=False)


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict], dict]:
    run = tmp_path_factory.mktemp("run") / "r"
    _run(run)
    with Store(run) as store:
        return run, store.missions(), store.meta()


def _damage(db: Path, how: str) -> None:
    for suffix in ("-wal", "-shm"):  # a checkpointed copy: the damage must be in the main file
        Path(f"{db}{suffix}").unlink(missing_ok=True)
    if how == "missing":
        db.unlink()
    elif how == "empty":
        db.write_bytes(b"")
    elif how == "truncated":
        data = db.read_bytes()
        db.write_bytes(data[: len(data) // 3])
    elif how == "garbage-header":
        data = bytearray(db.read_bytes())
        data[:100] = os.urandom(100)
        db.write_bytes(bytes(data))


def _copy_run(src: Path, dst: Path) -> Path:
    import shutil

    with Store(src) as s:  # fold the WAL into the main file before copying
        s.conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    shutil.copytree(src, dst)
    return dst


@pytest.mark.parametrize("how", ["missing", "empty", "truncated", "garbage-header"])
def test_damaged_store_is_rebuilt_with_all_records(finished, tmp_path: Path, how: str,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    src, rows, meta = finished
    run = _copy_run(src, tmp_path / "r")
    _damage(run / DB_NAME, how)
    capsys.readouterr()
    with Store(run, create=False) as store:
        # wall time: the executor measured it around the process; a rebuild has only the record's own
        strip = lambda rs: [{k: v for k, v in r.items() if k not in ("id", "finished_at", "wall_time_s")}  # noqa: E731
                            for r in rs]
        assert strip(store.missions()) == strip(rows)
        assert store.meta()["overrides"] == meta["overrides"] and store.meta()["seeds"] == meta["seeds"]
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "re-indexed 6 mission record(s)" in err[0]
    if how in ("truncated", "garbage-header"):
        assert (run / f"{DB_NAME}.corrupt").is_file() and "corrupt" in err[0]


@pytest.mark.parametrize("cmd", ["compare", "report", "export"])
def test_commands_on_a_corrupt_store_rebuild_it(finished, tmp_path: Path, cmd: str,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    run = _copy_run(finished[0], tmp_path / "r")
    _damage(run / DB_NAME, "garbage-header")
    assert main([cmd, str(run)]) == 0
    assert "re-indexed 6" in capsys.readouterr().err


def test_resume_after_losing_the_store_reruns_nothing(finished, tmp_path: Path) -> None:
    run = _copy_run(finished[0], tmp_path / "r")
    rec = run / "missions" / SCEN / "normal" / "seed_0" / "record.json"
    before = rec.read_bytes(), rec.stat().st_mtime_ns
    _damage(run / DB_NAME, "empty")
    s = _run(run, "0-3")  # seed 3 is new
    assert (s.n_skipped, s.n_run) == (6, 2)
    assert (rec.read_bytes(), rec.stat().st_mtime_ns) == before  # never overwritten


def test_a_finished_record_beats_a_crash_row(finished, tmp_path: Path) -> None:
    """A mission whose record exists on disk is finished, whatever the index says."""
    run = _copy_run(finished[0], tmp_path / "r")
    with Store(run) as store:
        store.conn.execute("UPDATE missions SET status='crashed' WHERE seed=1 AND planner='normal'")
        store.conn.commit()
    with Store(run) as store:
        row = next(r for r in store.missions() if r["seed"] == 1 and r["planner"] == "normal")
        assert row["status"] != "crashed"


def test_corrupt_record_is_a_one_line_error(finished, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = _copy_run(finished[0], tmp_path / "r")
    (run / "missions" / SCEN / "protrusion" / "seed_2" / "record.json").write_text('{"status": "reach')
    _damage(run / DB_NAME, "missing")
    assert main(["report", str(run)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hopsim: error: ") and "seed_2/record.json: unreadable" in err[0]
    assert json.loads((run / "batch.json").read_text())["perception"] == "oracle"
