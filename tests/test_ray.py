"""The Ray executor on a local 2-CPU instance gives the same records as the local executor."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from probes import require_module

from hopsim.batch.runner import run_batch
from hopsim.batch.store import Store
from hopsim.errors import UserError
from hopsim.testing import fakes

PLANNERS = ["normal", "protrusion"]
REDUCED = ["camera.width=160", "camera.height=120", "camera.frame_interval_s=0.3", "max_hops=2",
           "planner.pyramid_levels=[50,100,200]"]


def _strip(rec: dict) -> dict:
    # the machine facts name each process's BLAS threads and environment, which differ between executors
    return {**{k: v for k, v in rec.items() if k not in ("wall_time_s", "error", "machine")},
            "hops": [{k: v for k, v in h.items() if k != "timing_s"} for h in rec.get("hops", [])]}


def _error_head(rec: dict) -> str | None:
    # tracebacks name the executing frames, which differ between executors; the exception line must not
    return rec["error"].strip().splitlines()[-1] if rec.get("error") else None


@pytest.fixture(scope="module")
def ray_instance():
    require_module("ray", "pip install 'hopsim[ray]'")
    import ray
    root = str(Path(__file__).resolve().parent.parent)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": root}})
    yield ray
    ray.shutdown()


def test_ray_matches_local(ray_instance, tmp_path: Path) -> None:
    kw = {"valid_planners": PLANNERS, "progress": False, "mission_fn": fakes.crashing_mission, "workers": 2}
    run_batch(["valley-plateau"], PLANNERS, "0-2", out=tmp_path / "local", **kw)
    run_batch(["valley-plateau"], PLANNERS, "0-2", out=tmp_path / "ray", executor="ray", **kw)
    with Store(tmp_path / "local") as a, Store(tmp_path / "ray") as b:
        ra, rb = list(a.records()), list(b.records())
        assert len(ra) == len(rb) == 6
        assert [_strip(r) for r in ra] == [_strip(r) for r in rb]
        assert [_error_head(r) for r in ra] == [_error_head(r) for r in rb]
        assert sum(r["status"] == "crashed" for r in rb) == 2
        # artefacts land in the same layout
        assert (tmp_path / "ray" / "missions" / "valley-plateau" / "normal" / "seed_0" / "record.json").is_file()


def test_ray_timeout(ray_instance, tmp_path: Path) -> None:
    # on Ray the limit also covers the start of a fresh worker process (seconds on a loaded machine)
    s = run_batch(["valley-plateau"], ["normal"], "0-1", out=tmp_path / "t", executor="ray", timeout_s=12,
                  valid_planners=PLANNERS, progress=False, mission_fn=fakes.hanging_mission, workers=2)
    assert s.statuses.get("timeout") == 1


def test_missing_ray_gives_install_hint(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(UserError, match=r"pip install 'hopsim\[ray\]'") as exc:
        run_batch(["valley-plateau"], ["normal"], "0", out=tmp_path / "x", executor="ray",
                  valid_planners=PLANNERS, progress=False, mission_fn=fakes.fake_mission)
    assert "\n" not in str(exc.value)
    assert not (tmp_path / "x").exists()


@pytest.mark.skipif(not os.environ.get("HOPSIM_TEST_RAY_REAL"), reason="set HOPSIM_TEST_RAY_REAL=1 (slow)")
def test_ray_matches_local_real_mission(ray_instance, tmp_path: Path) -> None:
    kw = {"progress": False, "overrides": REDUCED, "save_artifacts": False, "workers": 1}
    run_batch(["valley-plateau"], ["normal"], "0", out=tmp_path / "local", **kw)
    run_batch(["valley-plateau"], ["normal"], "0", out=tmp_path / "ray", executor="ray", **kw)
    with Store(tmp_path / "local") as a, Store(tmp_path / "ray") as b:
        ra, rb = list(a.records()), list(b.records())
    assert ra[0]["status"] not in ("crashed", "timeout"), ra[0].get("error")
    assert [_strip(r) for r in ra] == [_strip(r) for r in rb]
