"""The plan is scored in its own map frame: the truth is sampled at (map coordinate - frame offset).

The planner's map is built from a cloud anchored on the rover's position estimate, so it is the
true terrain translated by the localisation error. Scoring it against the truth at the map's own
coordinates would count that error as misses and false alarms of the planner's masks.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from hopsim.evaluation.scoring import score_plan, truth_on_plan_grid
from hopsim.perception.cloud import PointCloud
from hopsim.planning.base import PlanContext, PlanResult
from hopsim.planning.config import PlannerConfig
from hopsim.planning.factory import make_planner
from hopsim.terrain.groundtruth import hfield_height, surface_height
from hopsim.terrain.types import Rock, Terrain
from hopsim.testing.clouds import terrain_cloud

CTX = PlanContext(np.radians(45.0), 1.62, np.radians(2.0), np.radians(2.0), 0.05, 0.1)
OFFSET = np.array([0.3, -0.2, 0.05])  # map = true + OFFSET (0.36 m horizontally, ~6 planner pixels)
GOAL = np.array([20.0, 5.0])
MAX_SLOPE_DEG, FOOTPRINT_M = 20.0, 0.3
RATES = ("miss_rate", "false_alarm_rate")


def _rocky_terrain(seed: int = 3, size: float = 32.0, n: int = 641) -> Terrain:
    """Rolling ground with steep mounds (slope up to ~37°) and icosphere rocks in the 2-7 m annulus."""
    rng = np.random.default_rng(seed)
    xs = np.linspace(-size / 2, size / 2, n)
    X, Y = np.meshgrid(xs, xs)
    h = 0.1 * np.sin(0.5 * X) * np.cos(0.4 * Y)
    for _ in range(10):
        r, a = rng.uniform(2.5, 6.5), rng.uniform(-np.pi, np.pi)
        h += 0.5 * np.exp(-((X - r * np.cos(a)) ** 2 + (Y - r * np.sin(a)) ** 2) / (2 * 0.4**2))
    ico = np.asarray(trimesh.creation.icosphere(subdivisions=2).vertices)
    rocks = []
    for _ in range(25):
        r, a, radius = rng.uniform(2.0, 7.0), rng.uniform(-np.pi, np.pi), rng.uniform(0.15, 0.4)
        c = np.array([r * np.cos(a), r * np.sin(a)])
        hull = trimesh.convex.convex_hull(ico * radius)
        v = np.asarray(hull.vertices, float).copy()
        v[:, :2] += c
        v[:, 2] += float(hfield_height(h, size, c[0], c[1]))  # half buried
        rocks.append(Rock(np.r_[c, v[:, 2].mean()], radius, v, np.asarray(hull.faces, np.int32), (0.5, 0.5, 0.5)))
    return Terrain(h, size, np.zeros((4, 4, 3), np.uint8), tuple(rocks))


@pytest.fixture(scope="module")
def scene() -> SimpleNamespace:
    terrain = _rocky_terrain()
    cloud = terrain_cloud(lambda x, y: surface_height(terrain, x, y), 150_000, seed=5)  # oracle-like: exact
    pos = np.array([0.0, 0.0, float(surface_height(terrain, 0.0, 0.0))])
    planner = make_planner(PlannerConfig(name="normal"), CTX)
    true_plan = planner.plan(cloud, pos, GOAL)
    # The same flight seen from a rover whose estimate is OFFSET off: cloud, position and goal all in
    # the map frame (the goal's bearing is kept, so the plan is the true one, translated).
    map_plan = planner.plan(cloud.translated(OFFSET), pos + OFFSET, GOAL + OFFSET[:2])
    return SimpleNamespace(terrain=terrain, true_plan=true_plan, map_plan=map_plan)


def _score(terrain: Terrain, plan: PlanResult, offset: np.ndarray | None) -> dict:
    truth, known = truth_on_plan_grid(terrain, plan, MAX_SLOPE_DEG, FOOTPRINT_M, frame_offset=offset)
    return score_plan(plan, truth, known)


def test_the_shifted_plan_is_the_true_plan_translated(scene: SimpleNamespace) -> None:
    """Premise: the planner is translation-equivariant, so only the scoring can tell the two apart."""
    a, b = scene.true_plan, scene.map_plan
    assert a.status == b.status == "ok"
    np.testing.assert_allclose(b.geometry.center_xy - a.geometry.center_xy, OFFSET[:2], atol=1e-12)
    for name in ("flat", "safe"):
        assert (a.maps[name] != b.maps[name]).sum() <= 0.001 * a.maps[name].size


def test_registered_score_equals_the_score_in_the_true_frame(scene: SimpleNamespace) -> None:
    """With the offset, the map-frame plan scores like the true-frame plan; without it, it does not.

    Tolerance: registered, the truth grid is the true-frame one translated by OFFSET and back, so the
    two scorings sample the same truth pixels up to floating-point rounding (~1e-15 m): a pixel can
    only change where a nearest-neighbour tie or a cloud point sits on a pixel edge to within that
    rounding. 0.1 % of the pixels counted is a generous bound for such quantisation flips (the run
    gives exact equality); the unregistered shift of 0.36 m (~6 px) moves the rates by far more.
    """
    ref = _score(scene.terrain, scene.true_plan, None)
    reg = _score(scene.terrain, scene.map_plan, OFFSET)
    unreg = _score(scene.terrain, scene.map_plan, None)
    assert ref["truly_unsafe_px"] > 10_000 and ref["truly_safe_px"] > 100_000  # a real hazard field
    tol = {"miss_rate": 0.001, "false_alarm_rate": 0.001}
    for k in RATES:
        assert reg[k] == pytest.approx(ref[k], abs=tol[k]), k
        assert reg["safe_mask"][k] == pytest.approx(ref["safe_mask"][k], abs=tol[k]), f"safe_mask.{k}"
    assert abs(reg["truly_unsafe_px"] - ref["truly_unsafe_px"]) <= 0.001 * ref["truly_unsafe_px"]
    assert reg["target_truly_safe"] == ref["target_truly_safe"]
    # Unregistered, the localisation error shows up as planner errors: both rates move by >> tol.
    assert unreg["miss_rate"] - ref["miss_rate"] > 50 * tol["miss_rate"]
    assert unreg["false_alarm_rate"] - ref["false_alarm_rate"] > 10 * tol["false_alarm_rate"]


def test_only_the_horizontal_offset_matters_and_bad_offsets_are_refused(scene: SimpleNamespace) -> None:
    t3, k3 = truth_on_plan_grid(scene.terrain, scene.map_plan, MAX_SLOPE_DEG, FOOTPRINT_M, frame_offset=OFFSET)
    t2, k2 = truth_on_plan_grid(scene.terrain, scene.map_plan, MAX_SLOPE_DEG, FOOTPRINT_M,
                                frame_offset=OFFSET[:2])
    np.testing.assert_array_equal(t3, t2)
    np.testing.assert_array_equal(k3, k2)
    for bad in (np.array([0.3]), np.array([np.nan, 0.0])):
        with pytest.raises(ValueError):
            truth_on_plan_grid(scene.terrain, scene.map_plan, MAX_SLOPE_DEG, FOOTPRINT_M, frame_offset=bad)


def test_mission_scoring_passes_the_offset(scene: SimpleNamespace) -> None:
    from hopsim.config import ScenarioConfig
    from hopsim.mission.evaluate import score_hop_plan

    cfg = ScenarioConfig()
    assert cfg.planner.max_slope_deg == MAX_SLOPE_DEG
    radius = FOOTPRINT_M / 2  # score_hop_plan takes the shell radius; the truth footprint is its diameter
    ref = score_hop_plan(scene.true_plan, scene.terrain, cfg, radius)
    reg = score_hop_plan(scene.map_plan, scene.terrain, cfg, radius, OFFSET)
    unreg = score_hop_plan(scene.map_plan, scene.terrain, cfg, radius)
    assert ref == score_plan(scene.true_plan, *truth_on_plan_grid(scene.terrain, scene.true_plan, MAX_SLOPE_DEG,
                                                                  FOOTPRINT_M))
    for k in RATES:
        assert reg[k] == pytest.approx(ref[k], abs=0.001)
    assert unreg["miss_rate"] > ref["miss_rate"] + 0.05


def test_the_oracle_cloud_is_truth_plus_the_recorded_offset(tmp_path) -> None:
    """perceive_hop's frame offset is what puts the oracle cloud back on the true surface."""
    from hopsim.config import ScenarioConfig
    from hopsim.mission.noise import HopNoise
    from hopsim.mission.perceive import perceive_hop
    from hopsim.render.frames import Frame, FrameSet, PinholeIntrinsics

    cfg = ScenarioConfig()
    assert cfg.perception.mode == "oracle"
    # One frame looking straight down from 1.5 m over flat ground z = 0, camera above (1, 2).
    K = PinholeIntrinsics(64, 48, 40.0, 40.0, 32.0, 24.0)
    world_from_cam = np.eye(4)
    world_from_cam[:3, :3] = np.diag([1.0, -1.0, -1.0])  # OpenCV: z forward = world down
    world_from_cam[:3, 3] = [1.0, 2.0, 1.5]
    frames = FrameSet(K, [Frame(0, 0.0, np.full((48, 64, 3), 128, np.uint8), world_from_cam,
                                np.full((48, 64), 1.5, np.float32))])
    start_true, rest_true = np.array([0.0, 0.0, 0.3]), np.array([1.0, 2.0, 0.3])
    hop = SimpleNamespace(start_true=start_true, rest_true=rest_true)
    state = SimpleNamespace(estimate=np.array([0.4, -0.7, 0.35]), cloud=None)
    noise = HopNoise(0.0, 0.0, 0.0, np.array([0.05, 0.0, 0.0]))
    perceived = perceive_hop(cfg, frames, hop, state, noise, 0.0, None, tmp_path)
    assert perceived.result.status == "ok" and len(perceived.result.cloud) > 100
    np.testing.assert_allclose(perceived.frame_offset, state.estimate - start_true)
    np.testing.assert_allclose(perceived.metrics["cloud_frame_offset"], state.estimate - start_true)
    back = perceived.result.cloud.points - perceived.frame_offset  # true coordinates
    np.testing.assert_allclose(back[:, 2], 0.0, atol=1e-5)
    np.testing.assert_allclose(back[:, :2].mean(axis=0), [1.0, 2.0], atol=0.05)
    assert isinstance(perceived.result.cloud, PointCloud)
