"""The SQLite store (WAL, one transaction per mission) and the CSV/Parquet export round trip."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from hopsim.batch.export import export_run, read_export
from hopsim.batch.runner import run_batch
from hopsim.batch.spec import MissionKey
from hopsim.batch.store import Store, open_run
from hopsim.batch.worker import MissionOutcome
from hopsim.config import load_scenario
from hopsim.errors import UserError
from hopsim.testing import fakes

PLANNERS = ["normal", "protrusion"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run") / "r"
    run_batch(["valley-plateau"], PLANNERS, "0-4", out=out, workers=2, mission_fn=fakes.crashing_mission,
              valid_planners=PLANNERS, progress=False)
    return out


def test_wal_and_tables(run_dir: Path) -> None:
    con = sqlite3.connect(run_dir / "results.sqlite")
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    assert {"missions", "hops", "meta"} <= tables


def test_put_replaces_and_keeps_hops_consistent(tmp_path: Path) -> None:
    cfg = load_scenario("valley-plateau", ["seed=3", "planner.name=normal"])
    key = MissionKey("valley-plateau", "normal", 3)
    rec = fakes.fake_record(cfg)
    with Store(tmp_path) as store:
        store.put(MissionOutcome(key, rec), "oracle", "m")
        store.put(MissionOutcome(key, {**rec, "hops": rec["hops"][:1], "n_hops": 1}), "oracle", "m")
        assert store.count() == 1 and len(store.hops()) == 1
        assert store.record(key)["n_hops"] == 1
        assert store.done_keys() == {key}


def test_record_round_trips_exactly(run_dir: Path) -> None:
    with open_run(run_dir) as store:
        rec = store.record(MissionKey("valley-plateau", "normal", 0))
    cfg = load_scenario("valley-plateau", ["seed=0", "planner.name=normal"])
    expect = fakes.fake_record(cfg)
    volatile = ("wall_time_s", "machine")  # the worker's machine facts name its own thread settings
    assert {k: v for k, v in rec.items() if k not in volatile} == \
        {k: v for k, v in expect.items() if k not in volatile}
    assert rec["machine"]["env"].get("OPENBLAS_NUM_THREADS") == "1"  # one BLAS thread per worker


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_export_round_trip(run_dir: Path, fmt: str, tmp_path: Path) -> None:
    paths = export_run(run_dir, fmt, tmp_path / fmt)
    assert [p.name for p in paths] == [f"missions.{fmt}", f"hops.{fmt}"]
    with open_run(run_dir) as store:
        missions, hops = store.missions(), store.hops()
    assert len(missions) == 10 and any(m["status"] == "crashed" for m in missions)
    assert read_export(paths[0]) == missions
    assert read_export(paths[1]) == hops


def test_export_errors(run_dir: Path, tmp_path: Path) -> None:
    with pytest.raises(UserError, match="--format"):
        export_run(run_dir, "xlsx")
    with pytest.raises(UserError, match="no such run directory"):
        export_run(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(UserError, match="not a batch run directory"):
        export_run(tmp_path / "empty")


@pytest.mark.parametrize("command", ["compare", "report", "export"])
@pytest.mark.parametrize("content", [b"this is not sqlite", b""])
def test_a_store_alone_is_not_a_batch(tmp_path: Path, command: str, content: bytes, capsys) -> None:
    """A directory holding only a (corrupt or empty) results.sqlite is an error for every reader, and the
    file is left where it is (a reader does not quarantine or rebuild what is not a run)."""
    from hopsim.cli import main

    d = tmp_path / "notabatch"
    d.mkdir()
    (d / "results.sqlite").write_bytes(content)
    argv = [command, str(d)] + (["--out", str(tmp_path / "x")] if command != "compare" else [])
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a batch run directory" in err[0] and str(d) in err[0]
    assert sorted(p.name for p in d.iterdir()) == ["results.sqlite"]
    assert (d / "results.sqlite").read_bytes() == content
