"""The normal and protrusion planners end to end on synthetic clouds with known answers."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hopsim.cli_plan import run_plan
from hopsim.config import ScenarioConfig
from hopsim.errors import UserError
from hopsim.evaluation.scoring import score_plan
from hopsim.perception.cloud import PointCloud
from hopsim.planning.base import PLANNERS, PlanContext, PlanResult, plan_context
from hopsim.planning.config import PlannerConfig
from hopsim.planning.factory import make_planner
from hopsim.planning.figures import FIGURES, write_comparison_figure
from hopsim.testing.clouds import flat_ground, plateau, rock, terrain_cloud

CTX = PlanContext(np.radians(45.0), 1.62, np.radians(2.0), np.radians(2.0), 0.05, 0.1)
POS = np.zeros(3)
GOAL = np.array([20.0, 0.0])
ROCK = (5.5, 0.8, 0.6)  # x, y, radius: in the way of the straight hop


@pytest.fixture(scope="module")
def rock_cloud() -> PointCloud:
    return terrain_cloud(rock(*ROCK), 150_000, seed=11)


@pytest.fixture(scope="module")
def plateau_cloud() -> PointCloud:
    return terrain_cloud(plateau(4.0, 9.0, 3.0, 1.0), 150_000, seed=12)


def _plan(name: str, cloud: PointCloud, **kw: object) -> PlanResult:
    return make_planner(PlannerConfig(name=name, **kw), CTX).plan(cloud, POS, GOAL)


def _rock_truth(result: PlanResult) -> np.ndarray:
    geom = result.geometry
    x, y = geom.pixel_centers_world()
    return np.hypot(x - ROCK[0], y - ROCK[1]) > ROCK[2]


@pytest.mark.parametrize("name", ["normal", "protrusion"])
def test_target_keeps_its_ellipse_clear_of_the_rock(name: str, rock_cloud: PointCloud) -> None:
    res = _plan(name, rock_cloud)
    assert res.status == "ok" and res.target is not None
    clearance = np.hypot(res.target[0] - ROCK[0], res.target[1] - ROCK[1]) - ROCK[2]
    assert clearance > max(res.ellipse_major_m, res.ellipse_minor_m)
    d = np.hypot(*res.target[:2])
    assert 2.0 <= d <= 7.0 and abs(res.target[2]) < 0.05
    assert abs(res.heading_rad - np.arctan2(res.target[1], res.target[0])) < 1e-9
    assert abs(res.deviation_deg) < 90
    # the rock's pixels are not flat; the ellipse keeps even more away from it
    truth = _rock_truth(res)
    score = score_plan(res, truth)
    assert score["target_truly_safe"] and score["safe_mask"]["miss_rate"] == 0.0
    # The normal criterion misses the boulder's flat cap (n_v >= cos 20° within r·sin 20° of its top:
    # ~12 % of its area); the safe mask still excludes the whole rock through the ellipse test.
    # protrusion misses only the rim lower than its 0.1 m threshold (~3 % of the area, + pixelisation).
    assert score["miss_rate"] < (0.15 if name == "normal" else 0.06)


def test_launch_speed_follows_the_range_equation(rock_cloud: PointCloud) -> None:
    from hopsim.physics.ballistics import hop_distance

    res = _plan("normal", rock_cloud)
    h = POS[2] - res.target[2]
    d = hop_distance(res.launch_speed_mps, CTX.launch_angle_rad, CTX.gravity_mps2, h)
    assert d == pytest.approx(np.hypot(*res.target[:2]), rel=1e-9)


def test_plateau_normal_lands_on_it_protrusion_rejects_it(plateau_cloud: PointCloud) -> None:
    normal = _plan("normal", plateau_cloud)
    prot = _plan("protrusion", plateau_cloud)
    assert normal.status == prot.status == "ok"
    assert normal.target[2] == pytest.approx(1.0, abs=0.05) and normal.target[0] > 4.3
    assert abs(normal.deviation_deg) < 20
    assert prot.target[2] == pytest.approx(0.0, abs=0.05)
    on_plateau = (prot.target[0] > 3.9) & (abs(prot.target[1]) < 3.1)
    assert not on_plateau
    # the plane fits the valley floor, so the plateau top is an obstacle for protrusion only
    geom = prot.geometry
    u, v = geom.world_to_pixel(6.0, 0.0)
    assert normal.maps["flat"][int(v), int(u)] and not prot.maps["flat"][int(v), int(u)]
    assert prot.diagnostics["plane_tilt_deg"] < 1.0
    assert prot.maps["flat"].sum() < normal.maps["flat"].sum() * 1.1


def test_protrusion_is_deterministic(plateau_cloud: PointCloud) -> None:
    a, b = _plan("protrusion", plateau_cloud), _plan("protrusion", plateau_cloud)
    np.testing.assert_array_equal(a.target, b.target)
    np.testing.assert_array_equal(a.maps["safe"], b.maps["safe"])


@pytest.mark.parametrize("name", ["normal", "protrusion"])
@pytest.mark.parametrize("n_points", [0, 1, 5])
def test_empty_and_tiny_clouds_give_no_safe_target(name: str, n_points: int) -> None:
    cloud = PointCloud.empty() if n_points == 0 else terrain_cloud(flat_ground, n_points, seed=1)
    res = _plan(name, cloud, pyramid_levels=(100, 200))
    assert res.status == "no_safe_target" and res.target is None and res.reason


def test_nothing_within_90_degrees_gives_no_safe_target() -> None:
    half = terrain_cloud(flat_ground, 60_000, seed=2)
    behind = half.points[:, 0] < -0.5  # data only behind the rover
    cloud = PointCloud(half.points[behind], half.normals[behind], half.colors[behind])
    res = _plan("normal", cloud, pyramid_levels=(100, 200))
    assert res.status == "no_safe_target" and "90" in res.reason
    assert res.maps["safe"].any()


def test_registry_lists_valid_names() -> None:
    assert {"blind", "normal", "protrusion"} <= set(PLANNERS.names())
    with pytest.raises(UserError, match="valid: blind, normal, protrusion"):
        make_planner(PlannerConfig(name="bogus"), CTX)


def test_plan_context_from_scenario() -> None:
    cfg = ScenarioConfig()
    ctx = plan_context(cfg)
    assert ctx.launch_angle_rad == pytest.approx(np.radians(cfg.rover.launch_angle_deg))
    assert ctx.gravity_mps2 == cfg.gravity_mps2
    # Δθ on each angle, plus the accelerometer's tilt error (elevation and azimuth) and the aim loop's
    # residual launch azimuth, uniform within ±physics.aim_tolerance_deg (azimuth only)
    launch, imu = np.radians(cfg.noise.launch_angle_deg), np.radians(cfg.noise.imu_tilt_deg)
    turn = np.radians(cfg.physics.aim_tolerance_deg) / np.sqrt(3)
    assert ctx.sigma_elevation_rad == pytest.approx(np.hypot(launch, imu))
    assert ctx.sigma_azimuth_rad == pytest.approx(np.sqrt(launch**2 + imu**2 + turn**2))
    assert ctx.sigma_elevation_rad >= launch and ctx.sigma_azimuth_rad >= ctx.sigma_elevation_rad
    assert (ctx.sigma_speed_mps, ctx.sigma_position_m) == (cfg.noise.launch_speed_mps, cfg.noise.position_m)
    assert ctx.footprint_radius_m == 0.0 and ctx.max_speed_mps == np.inf
    ctx = plan_context(cfg, footprint_radius_m=0.125, max_speed_mps=3.0)
    assert (ctx.footprint_radius_m, ctx.max_speed_mps) == (0.125, 3.0)
    bare = ScenarioConfig.model_validate({"planner": {"ellipse": {"add_footprint": False}}})
    assert plan_context(bare, footprint_radius_m=0.125).footprint_radius_m == 0.0


def test_run_plan_writes_plan_json_and_figures(tmp_path: Path) -> None:
    cloud = terrain_cloud(rock(4.0, -1.0, 0.5), 60_000, seed=3)
    ply = tmp_path / "cloud.ply"
    cloud.save_ply(ply)
    cfg = ScenarioConfig.model_validate({"planner": {"name": "normal", "pyramid_levels": [100, 200, 400]}})
    rec = run_plan(ply, np.zeros(3), np.array([10.0, 0.0]), cfg, tmp_path / "out")
    data = json.loads((tmp_path / "out" / "plan.json").read_text())
    assert data == json.loads(json.dumps(rec))
    assert data["status"] == "ok"
    for key in ("target", "distance_m", "deviation_deg", "heading_deg", "launch_angle_deg", "launch_speed"):
        assert key in data
    assert set(data["ellipse"]) == {"major_m", "minor_m"} and len(data["target"]) == 3
    assert data["launch_angle_deg"] == pytest.approx(45.0)
    assert 2.0 <= data["distance_m"] <= 7.0
    for name in FIGURES:
        assert (tmp_path / "out" / name).stat().st_size > 1000


def test_run_plan_blind_planner_has_no_figures(tmp_path: Path) -> None:
    ply = tmp_path / "c.ply"
    terrain_cloud(flat_ground, 1000, seed=0).save_ply(ply)
    cfg = ScenarioConfig.model_validate({"planner": {"name": "blind"}})
    rec = run_plan(ply, np.zeros(3), np.array([10.0, 0.0]), cfg, tmp_path / "o")
    assert rec["status"] == "ok" and rec["figures"] == [] and rec["distance_m"] == pytest.approx(7.0)


def test_comparison_figure(plateau_cloud: PointCloud, tmp_path: Path) -> None:
    path = tmp_path / "fig15.png"
    results = write_comparison_figure(plateau_cloud, POS, GOAL, [PlannerConfig(name="protrusion"),
                                                                 PlannerConfig(name="normal")], path, CTX)
    assert path.stat().st_size > 1000 and [r.planner for r in results] == ["protrusion", "normal"]


def test_score_plan_rates() -> None:
    cloud = terrain_cloud(flat_ground, 40_000, seed=4)
    res = _plan("normal", cloud, pyramid_levels=(100, 200))
    n = res.geometry.n_px
    truth = np.ones((n, n), bool)
    s = score_plan(res, truth)
    assert s["miss_rate"] == 0.0 and s["target_truly_safe"]
    # a truth that marks the target pixel unsafe makes the target unsafe and counts misses
    r, c = res.target_pixel
    truth[r, c] = False
    s = score_plan(res, truth)
    assert not s["target_truly_safe"] and s["misses"] == 1 and s["miss_rate"] == 1.0
    with pytest.raises(ValueError):
        score_plan(res, np.ones((n + 1, n + 1), bool))


def test_diagnostics_are_json_and_the_score_terms_sum_to_the_selection(rock_cloud: PointCloud) -> None:
    res = _plan("normal", rock_cloud)
    json.dumps(res.diagnostics)  # the mission record can store the diagnostics as they are
    terms = res.details["score_terms"]
    assert set(terms) == {"safety", "angular", "distance"}
    sel = res.maps["selection"]
    pos = sel > 0
    np.testing.assert_allclose(sum(terms.values())[pos], np.log(sel[pos]), rtol=1e-4, atol=1e-5)
    r, c = res.target_pixel
    assert sel[r, c] == sel.max() and res.maps["safe"][r, c]
    x, y = res.geometry.pixel_to_world(c + 0.5, r + 0.5)
    np.testing.assert_allclose([x, y], res.target[:2])


@pytest.mark.parametrize("name", ["normal", "protrusion"])
def test_the_masks_tell_unknown_ground_from_unsafe(rock_cloud: PointCloud, name: str) -> None:
    """Against the cloud's truth: a strip no flight saw is UNKNOWN, the rock UNSAFE, and SAFE is the safe
    mask; a flat pixel whose ellipse reaches into the strip is unknown, never safe (the paper's rule)."""
    from hopsim.planning.masks import SAFE, UNKNOWN, UNSAFE
    from hopsim.planning.pipeline import safe_class

    seen = (rock_cloud.points[:, 1] < 2.0) | (rock_cloud.points[:, 1] > 3.0)  # the strip 2 < y < 3 m unseen
    cloud = PointCloud(rock_cloud.points[seen], rock_cloud.normals[seen], rock_cloud.colors[seen])
    res = _plan(name, cloud)
    m, sc = res.maps, safe_class(res)
    x, y = res.geometry.pixel_centers_world()
    assert set(np.unique(sc).tolist()) == {UNKNOWN, UNSAFE, SAFE}
    assert np.array_equal(sc == SAFE, m["safe"])
    strip = (y > 2.3) & (y < 2.7) & (np.hypot(x, y) < 7.0)  # clear of the coarse levels' 0.17 m fill
    assert np.all(m["flat_class"][strip] == UNKNOWN) and np.all(sc[strip] == UNKNOWN)
    flank = np.abs(np.hypot(x - ROCK[0], y - ROCK[1]) - 0.7 * ROCK[2]) < 0.05  # steep for either criterion
    assert np.all(sc[flank] == UNSAFE)
    edge = (y > 1.85) & (y < 1.95) & (np.hypot(x, y) > 2.5) & (np.hypot(x, y) < 4.0)  # 1.5 m clear of the rock
    assert np.all(sc[edge] == UNKNOWN)  # flat, seen, but its ellipse reaches the strip


def test_protrusion_plane_ahead_is_fitted_where_the_hop_can_land() -> None:
    """A fused map holds the ground behind the rover too, filmed close and dense: with ``ransac_region=disk``
    that ground's plane (level) makes the 5° rise ahead an obstacle everywhere past ~1.1 m, and the hop goes
    sideways along the strip below it; ``ahead`` fits the rise itself, and the hop goes up it."""
    from hopsim.planning.config import ProtrusionConfig

    rise = np.tan(np.radians(5.0))
    behind = terrain_cloud(flat_ground, 150_000, seed=21)
    ahead = terrain_cloud(lambda x, y: rise * x, 60_000, seed=22)
    keep_b, keep_a = behind.points[:, 0] < 0, ahead.points[:, 0] >= 0
    cloud = PointCloud(np.vstack([behind.points[keep_b], ahead.points[keep_a]]),
                       np.vstack([behind.normals[keep_b], ahead.normals[keep_a]]),
                       np.vstack([behind.colors[keep_b], ahead.colors[keep_a]]))
    disk = _plan("protrusion", cloud, protrusion=ProtrusionConfig(ransac_region="disk"))
    half = _plan("protrusion", cloud, protrusion=ProtrusionConfig(ransac_region="ahead"))
    assert disk.status == "ok" and disk.target is not None and disk.target[0] < 1.2  # below the rise
    assert disk.deviation_deg is not None and abs(disk.deviation_deg) > 60
    assert half.status == "ok" and half.target is not None and half.target[0] > 4.0
    assert half.deviation_deg is not None and abs(half.deviation_deg) < 30
    assert half.diagnostics["plane_tilt_deg"] == pytest.approx(5.0, abs=0.5)
