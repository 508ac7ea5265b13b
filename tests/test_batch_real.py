"""A real (reduced) batch through the mission loop: pairing invariance across planners, resume, compare.
"""

from __future__ import annotations

from pathlib import Path

import pytest

REDUCED = ["camera.width=160", "camera.height=120", "camera.frame_interval_s=0.3", "max_hops=2",
           "planner.pyramid_levels=[50,100,200]"]
PLANNERS = ["normal", "protrusion"]


@pytest.fixture(scope="module")
def real_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from hopsim.batch.runner import run_batch

    out = tmp_path_factory.mktemp("real") / "r"
    s = run_batch(["valley-plateau"], PLANNERS, "0-1", out=out, workers=2, overrides=REDUCED,
                  save_artifacts=False, progress=False, timeout_s=600)
    assert s.n_run == 4
    return out


def test_real_missions_stored(real_run: Path) -> None:
    from hopsim.batch.store import open_run

    with open_run(real_run) as store:
        rows = store.missions()
    assert len(rows) == 4
    assert not [r for r in rows if r["status"] in ("crashed", "timeout")], [r["error"] for r in rows]


def test_same_terrain_and_noise_for_every_planner(real_run: Path) -> None:
    from hopsim.batch.spec import MissionKey
    from hopsim.batch.store import open_run

    with open_run(real_run) as store:
        for seed in (0, 1):
            a, b = (store.record(MissionKey("valley-plateau", p, seed)) for p in PLANNERS)
            assert a["terrain_key"] == b["terrain_key"]
            n = min(len(a["hops"]), len(b["hops"]))
            assert n >= 1
            for k in range(n):  # the noise of hop k is the same draw whatever the planner did before
                assert a["hops"][k]["noise"] == b["hops"][k]["noise"]
        other = store.record(MissionKey("valley-plateau", "normal", 1))
        assert other["hops"][0]["noise"] != store.record(MissionKey("valley-plateau", "normal", 0))["hops"][0]["noise"]


def test_resume_runs_nothing_and_compare_works(real_run: Path) -> None:
    from hopsim.batch.compare import compare_run
    from hopsim.batch.runner import run_batch

    s = run_batch(["valley-plateau"], PLANNERS, "0-1", out=real_run, overrides=REDUCED, save_artifacts=False,
                  progress=False)
    assert (s.n_run, s.n_skipped) == (0, 4)
    c = compare_run(real_run, quiet=True)
    assert c.pairs[0].pairing_mismatches == 0 and c.pairs[0].result.n_pairs == 2
