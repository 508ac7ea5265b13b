"""The whole loop on a reduced config: it runs, writes its record, and the same seed gives the same record."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hopsim.config import load_scenario
from hopsim.mission.loop import run_mission
from hopsim.mission.outcomes import MISSION_STATUSES
from hopsim.records.schema import SCHEMA_VERSION, FlownHopRecord, UnflownHopRecord, load_record, save_record


def strip_timings(record: dict) -> dict:
    """The record without wall-clock fields (and its machine facts), for determinism comparisons."""
    out = {k: v for k, v in record.items() if k not in ("wall_time_s", "timing_s", "machine")}
    out["hops"] = [{k: v for k, v in h.items() if k != "timing_s"} for h in record.get("hops", [])]
    return out

REDUCED = [
    "camera.width=160", "camera.height=120", "camera.frame_interval_s=0.3", "max_hops=3",
    "planner.pyramid_levels=[50,100,200]",
]
HOP_KEYS = {
    "index", "start_true", "start_estimate", "target", "heading_deg", "launch_angle_deg", "speed_commanded",
    "speed_actual", "touchdown_true", "rest_true", "rest_estimate", "outcome", "timing_s",
}
TOP_KEYS = {
    "status", "scenario", "planner", "perception", "seed", "goal", "final_distance_to_goal", "wall_time_s", "hops",
}


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, dict, Path]:
    cfg = load_scenario("valley-plateau", [*REDUCED, "seed=3"])
    out_a = tmp_path_factory.mktemp("a")
    out_b = tmp_path_factory.mktemp("b")
    a = run_mission(cfg, out_a, save_artifacts=True)
    b = run_mission(cfg, out_b, save_artifacts=False, score_plans=True)  # scores asked for: records must match
    return a, b, out_a


def test_record_schema(two_runs: tuple[dict, dict, Path]) -> None:
    _, _, out = two_runs
    on_disk = json.loads((out / "record.json").read_text())
    assert set(on_disk) >= TOP_KEYS
    assert on_disk["status"] in MISSION_STATUSES
    assert on_disk["hops"], "at least the bootstrap hop runs"
    for hop in on_disk["hops"]:
        assert set(hop) >= HOP_KEYS
    planned = [h for h in on_disk["hops"] if h["planner_used"] != "blind"]
    assert planned and all("safe_mask" in h["plan_score"] for h in planned)  # artefacts on: plans are scored
    assert (out / "config.yaml").is_file() and (out / "trajectory.png").is_file()
    hop0 = out / "hop_00"
    assert (hop0 / "frames" / "frames.json").is_file() and list((hop0 / "frames").glob("*.png"))
    assert (hop0 / "cloud.ply").is_file()


def test_same_seed_same_record(two_runs: tuple[dict, dict, Path]) -> None:
    a, b, _ = two_runs
    ja = json.dumps(strip_timings(json.loads(json.dumps(a, default=_np))))
    jb = json.dumps(strip_timings(json.loads(json.dumps(b, default=_np))))
    assert ja == jb


def test_record_round_trips_through_the_schema(two_runs: tuple[dict, dict, Path]) -> None:
    a, _, out = two_runs
    path = out / "record.json"
    on_disk = json.loads(path.read_text())
    rec = load_record(path)
    assert rec.schema_version == on_disk["schema_version"] == SCHEMA_VERSION
    assert rec.to_json() == on_disk == a  # what run_mission returns is what it wrote
    again = path.with_name("again.json")
    save_record(rec, again)
    assert load_record(again) == rec and json.loads(again.read_text()) == on_disk
    hop = rec.hops[0]
    assert hop.noise is not None and hop.ellipse is not None and hop.trajectory and len(hop.trajectory[0]) == 8
    stages = {"terrain", "world", "calibration", "bounce_model", "judge", "rover_and_camera"}
    assert set(rec.timing_s) == stages and all(t is not None and t >= 0 for t in rec.timing_s.values())
    for h, typed in zip(on_disk["hops"], rec.hops, strict=True):  # every key of its kind, always
        assert isinstance(typed, FlownHopRecord | UnflownHopRecord) and set(h) == set(type(typed).model_fields)


def test_bootstrap_hop_is_blind_at_its_distance(two_runs: tuple[dict, dict, Path]) -> None:
    a, _, _ = two_runs
    expected = load_scenario("valley-plateau").bootstrap_distance_m
    h0 = a["hops"][0]
    start, target = np.asarray(h0["start_estimate"]), np.asarray(h0["target"])
    assert h0["planner_used"] == "blind"
    assert np.linalg.norm(target[:2] - start[:2]) == pytest.approx(expected, abs=1e-6)


def test_bootstrap_benchmark_flies_the_missions_first_hop(two_runs: tuple[dict, dict, Path]) -> None:
    """benchmarks/bench_bootstrap.py's claim: at the scenario's own distance it flies the mission's hop 0
    (same start, noise draws, attitude, plan and physics), so its outcome is the mission's."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_bootstrap.py"
    spec = importlib.util.spec_from_file_location("bench_bootstrap", path)
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    a, _, _ = two_runs
    d = load_scenario("valley-plateau").bootstrap_distance_m
    got = bench.bootstrap_outcomes("valley-plateau", 3, [d], overrides=tuple(REDUCED))
    h0 = a["hops"][0]
    assert got["outcomes"][f"{d:g}"] == h0["outcome"]
    np.testing.assert_allclose(got["rest_true"][f"{d:g}"], h0["rest_true"], atol=1e-9)


def _np(o: object) -> object:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(type(o))


def test_no_safe_target_is_an_outcome_with_its_record(tmp_path: Path) -> None:
    # Δs = 2 m: every error ellipse is wider than the planner accepts, so the first planned hop has
    # no target (Δs only perturbs the estimate; the bootstrap hop itself flies as usual)
    cfg = load_scenario("flat-rocky", [*REDUCED, "noise.position_m=2.0", "seed=1"])
    record = run_mission(cfg, tmp_path, save_artifacts=False)
    assert record["status"] == "no_safe_target"
    assert record["hops"][-1]["outcome"] == "no_safe_target"
    assert json.loads((tmp_path / "record.json").read_text())["status"] == "no_safe_target"
    last = load_record(tmp_path / "record.json").to_json()["hops"][-1]  # the short layout of a hop never flown
    assert set(last) == {"index", "planner_used", "outcome", "start_estimate", "reason", "plan_score", "plan",
                         "timing_s"}
    assert last["plan_score"] is None  # without artefacts nothing is scored unless asked
    assert not (tmp_path / "trajectory.png").exists()  # nor is the trajectory figure drawn


def test_vision_mission_runs_the_real_loop(tmp_path: Path) -> None:
    """The vision path through the mission loop (perceive -> plan on the reconstruction), reduced: a
    perception or planning failure is an outcome, never a crash (a bug in the loop's vision branch
    once crashed every vision mission while all stage tests passed)."""
    cfg = load_scenario("flat-rocky", [*REDUCED, "perception.mode=vision", "max_hops=2",
                                       "perception.vision.dense.width=160"])
    record = run_mission(cfg, tmp_path, save_artifacts=False)
    assert record["status"] in {"reached_goal", "max_hops", "perception_failed", "no_safe_target", "collision",
                                "tipped", "unsafe_landing"}
    assert record["n_hops"] >= 1
    first = record["hops"][0]
    assert first["perception"].get("status") in {"ok", "failed"}
    if record["status"] != "perception_failed":
        assert record["n_hops"] == 2 and record["hops"][1]["planner_used"] == "normal"
