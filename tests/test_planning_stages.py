"""Planner stages in isolation: geometry, pyramid, masks, ellipse/safe mask, selection maps."""

from __future__ import annotations

import numpy as np
import pytest

from hopsim.perception.cloud import PointCloud
from hopsim.physics.ballistics import launch_speed
from hopsim.planning.base import PlanContext
from hopsim.planning.config import PlannerConfig, SelectionWeights
from hopsim.planning.ellipse import (
    EllipseField,
    ellipse_field,
    kernel,
    landing_sigma_axes,
    landing_slope_factor,
    safe_mask,
    safe_mask_naive,
)
from hopsim.planning.geometry import MapGeometry, polar_grids
from hopsim.planning.masks import fit_ground_plane, normal_flat_mask
from hopsim.planning.pyramid import build_pyramid
from hopsim.planning.selection import angular_map, distance_map, select

CTX = PlanContext(np.radians(45.0), 1.62, np.radians(2.0), np.radians(2.0), 0.05, 0.1)


def test_geometry_round_trip_and_goal_up() -> None:
    geom = MapGeometry.facing(np.array([3.0, -2.0, 0.0]), np.array([3.0, 10.0]), 8.0, 160)  # goal +y
    u, v = geom.world_to_pixel(3.0, 0.0)  # 2 m toward the goal: straight up from the centre
    assert u == pytest.approx(80.0) and v == pytest.approx(80.0 - 2.0 / geom.px_m)
    u, v = geom.world_to_pixel(4.0, -2.0)  # +x is to the right when facing +y
    assert u > 80.0 and v == pytest.approx(80.0)
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-5, 5, 50), rng.uniform(-5, 5, 50)
    xb, yb = geom.pixel_to_world(*geom.world_to_pixel(x, y))
    np.testing.assert_allclose(xb, x, atol=1e-12)
    np.testing.assert_allclose(yb, y, atol=1e-12)


def _cloud(xy: list[tuple[float, float]], z: list[float], nz: list[float] | None = None) -> PointCloud:
    pts = np.array([[x, y, h] for (x, y), h in zip(xy, z, strict=True)], float)
    nrm = np.zeros_like(pts)
    nrm[:, 2] = 1.0 if nz is None else nz
    return PointCloud(pts, nrm, np.full_like(pts, 0.5))


def test_pyramid_means_and_fill_order() -> None:
    # 8 px over 8 m: 1 m pixels; goal +x so image up = +x, right = -y.
    geom = MapGeometry.facing(np.zeros(3), np.array([10.0, 0.0]), 4.0, 8)
    pts = [(0.5, -0.5), (0.6, -0.4), (3.5, 3.5), (-3.5, -3.5), (-3.6, -3.4), (-3.5, 3.5)]
    cloud = _cloud(pts, [1.0, 3.0, 5.0, 7.0, 9.0, 0.0])
    pyr = build_pyramid(cloud, geom, (2, 4, 8))
    u, v = geom.world_to_pixel(0.5, -0.5)
    r, c = int(v), int(u)
    assert pyr.level[r, c] == 8 and pyr.count[r, c] == 2 and pyr.height[r, c] == pytest.approx(2.0)
    # (3.5, 3.5) sits alone in a top pixel; its 4x4 level cell is 2x2 top pixels, filled at level 4
    u, v = geom.world_to_pixel(3.5, 3.5)
    r, c = int(v), int(u)
    assert pyr.level[r, c] == 8
    block = pyr.level[(r // 2) * 2:(r // 2) * 2 + 2, (c // 2) * 2:(c // 2) * 2 + 2]
    assert sorted(block.ravel().tolist()) == [4, 4, 4, 8]
    np.testing.assert_allclose(pyr.height[(r // 2) * 2:(r // 2) * 2 + 2, (c // 2) * 2:(c // 2) * 2 + 2], 5.0)
    # every pixel gets data from the 2x2 level at the latest, since all four quadrants have points
    assert pyr.valid.all() and set(np.unique(pyr.level)) == {2, 4, 8}
    assert pyr.n_points_used == 6


def test_pyramid_empty_cloud_and_points_outside() -> None:
    geom = MapGeometry.facing(np.zeros(3), np.array([10.0, 0.0]), 4.0, 8)
    pyr = build_pyramid(PointCloud.empty(), geom, (4, 8))
    assert not pyr.valid.any() and np.isnan(pyr.height).all()
    pyr = build_pyramid(_cloud([(40.0, 0.0), (-4.0, 0.0)], [0.0, 0.0]), geom, (4, 8))
    assert pyr.n_points_used == 0 and not pyr.valid.any()  # x = -4 is the open far edge


def test_pyramid_non_dividing_level_falls_back_to_direct_binning() -> None:
    geom = MapGeometry.facing(np.zeros(3), np.array([10.0, 0.0]), 4.0, 9)
    pyr = build_pyramid(_cloud([(3.9, 3.9)], [2.0]), geom, (4, 9))
    assert pyr.level[0, 0] == 9 and pyr.height[0, 0] == pytest.approx(2.0)
    # its 2 m cell covers the top pixels whose centres lie in it: 2 x 2 of the 8/9 m pixels
    assert pyr.valid.sum() == 4 and set(np.unique(pyr.level)) == {0, 4, 9}


def test_normal_mask_threshold_and_no_data() -> None:
    geom = MapGeometry.facing(np.zeros(3), np.array([10.0, 0.0]), 4.0, 8)
    cfg = PlannerConfig(max_slope_deg=20.0, pyramid_levels=(8,))
    c20 = np.cos(np.radians(20.0))
    cloud = _cloud([(0.5, 0.5), (1.5, 0.5), (2.5, 0.5)], [0, 0, 0], [c20 + 1e-4, c20 - 1e-4, -1.0])
    fm = normal_flat_mask(build_pyramid(cloud, geom, (8,)), cfg)
    flat_at = [bool(fm.flat[int(v), int(u)]) for u, v in (geom.world_to_pixel(x, 0.5) for x in (0.5, 1.5, 2.5))]
    assert flat_at == [True, False, True]  # a flipped normal (n_z = -1) on flat ground is still flat
    assert fm.flat.sum() == 2  # pixels without points are never flat


def test_ransac_plane_is_deterministic_and_ignores_outliers() -> None:
    rng = np.random.default_rng(3)
    xy = rng.uniform(-8, 8, (5000, 2))
    ground = np.c_[xy, 0.1 * xy[:, 0] + rng.normal(0, 0.01, 5000)]
    boulders = np.c_[rng.uniform(-8, 8, (1500, 2)), rng.uniform(0.5, 2.0, 1500)]
    pts = np.vstack([ground, boulders])
    fits = [fit_ground_plane(pts, inlier_m=0.05, iterations=200, sample_points=3000, seed=7) for _ in range(2)]
    assert fits[0] is not None and fits[1] is not None
    np.testing.assert_array_equal(fits[0].normal, fits[1].normal)
    n = fits[0].normal
    np.testing.assert_allclose(n / n[2], [-0.1, 0.0, 1.0], atol=5e-3)
    assert fit_ground_plane(pts[:2], inlier_m=0.05, iterations=10, sample_points=10, seed=0) is None


# ---------------------------------------------------------------- ellipse / safe mask


def _field(n: int, half: float, cfg: PlannerConfig, seed: int) -> tuple[EllipseField, np.ndarray]:
    rng = np.random.default_rng(seed)
    height = rng.normal(0.0, 0.6, (n, n)).astype(np.float32)  # varied h -> many (a, b) bins
    valid = rng.random((n, n)) > 0.02
    return ellipse_field(height, valid, polar_grids(n, half), 2 * half / n, 0.0, cfg, CTX), valid


def _confidence_for_scale(k: float) -> float:
    """planner.ellipse.confidence whose ellipse scale (k = sqrt(-2 ln(1-p))) is k."""
    return float(-np.expm1(-0.5 * k * k))


@pytest.mark.parametrize(("seed", "unsafe_frac", "sigma", "half"),
                         [(0, 0.002, 3.0, 8.4), (1, 0.01, 2.0, 8.4), (2, 0.05, 1.0, 8.4), (3, 0.0005, 5.0, 8.4),
                          (4, 0.001, 4.0, 7.0)])  # half = d_max: ellipses reach beyond the map's edge
def test_safe_mask_identical_to_naive_reference(seed: int, unsafe_frac: float, sigma: float, half: float) -> None:
    n = 150
    cfg = PlannerConfig(ellipse={"confidence": _confidence_for_scale(sigma), "orientations": 24})
    assert cfg.ellipse_scale == pytest.approx(sigma)
    ef, valid = _field(n, half, cfg, seed)
    rng = np.random.default_rng(100 + seed)
    flat = valid & (rng.random((n, n)) > unsafe_frac)
    fast = safe_mask(flat, ef)
    ref = safe_mask_naive(flat, ef)
    np.testing.assert_array_equal(fast.safe, ref)
    assert fast.safe.any() and (ef.candidate & ~fast.safe).any()
    assert fast.stats["band"] > 0  # the exact band check ran, not only the distance shortcut


def test_kernel_contains_every_ellipse_of_its_bin() -> None:
    """Conservative quantisation: the bin kernel covers the exact ellipse at any orientation in the bin."""
    rng = np.random.default_rng(5)
    step, n_orient = 0.5, 36
    for _ in range(200):
        a, b = rng.uniform(1.0, 12.0, 2)
        psi = rng.uniform(0, np.pi)
        k = int(np.rint(psi / (np.pi / n_orient))) % n_orient
        ker = kernel(int(np.ceil(a / step)), int(np.ceil(b / step)), k, step, n_orient)
        w = ker.mask.shape[0] // 2
        dy, dx = np.mgrid[-w - 2:w + 3, -w - 2:w + 3]
        along = dx * np.cos(psi) + dy * np.sin(psi)
        across = -dx * np.sin(psi) + dy * np.cos(psi)
        inside = (along / a) ** 2 + (across / b) ** 2 <= 1.0
        covered = np.zeros_like(inside)
        covered[2:-2, 2:-2] = ker.mask
        assert not (inside & ~covered).any()


def test_ellipse_axes_follow_eqs_2_and_3() -> None:
    n, half = 101, 8.4
    cfg = PlannerConfig()
    ef = ellipse_field(np.zeros((n, n), np.float32), np.ones((n, n), bool), polar_grids(n, half), 2 * half / n,
                       0.0, cfg, CTX)
    i = int(np.argmax(ef.d_m))
    d = ef.d_m[i]
    v = np.sqrt(1.62 * d)  # 45°, flat: v² = g d
    assert ef.speed_mps[i] == pytest.approx(v)
    # at 45° on flat ground ∂d/∂Θ = 0 and ∂d/∂v = 2d/v
    assert ef.major_m[i] == pytest.approx(np.hypot(2 * d / v * 0.05, 0.1))
    assert ef.minor_m[i] == pytest.approx(np.hypot(d * np.sin(np.radians(2.0)), 0.1))
    assert ef.d_m.min() >= cfg.d_min_m and ef.d_m.max() <= cfg.d_max_m


def _plane_image(n: int, half: float, slope_up: float) -> np.ndarray:
    """Heights of a plane rising toward the goal (image up) by ``slope_up`` m per m."""
    forward = -(np.arange(n) + 0.5 - n / 2.0) * (2 * half / n)  # row -> forward coordinate
    return np.broadcast_to(slope_up * forward[:, None], (n, n)).astype(np.float32)


@pytest.mark.parametrize("slope_up", [-0.3, 0.0, 0.25])
def test_landing_slope_factor_on_a_plane(slope_up: float) -> None:
    """The secant slope along range is slope·cos(bearing); the factor is tanγ/(tanγ + s)."""
    n, half = 201, 8.4
    polar = polar_grids(n, half)
    height = _plane_image(n, half, slope_up)
    d_all = polar.dist_m.ravel()
    idx = np.flatnonzero((d_all > 2.0) & (d_all < 7.0))
    d, bearing = d_all[idx], polar.bearing_rad.ravel()[idx]
    theta, g = np.radians(45.0), 1.62
    h = -slope_up * d * np.cos(bearing)  # z_launch (0) - z_target
    v = launch_speed(d, theta, g, h)
    factor, s = landing_slope_factor(height, idx, bearing, polar.px_m, np.full(idx.size, 0.3), d, v, theta, g)
    np.testing.assert_allclose(s, slope_up * np.cos(bearing), atol=1e-6)
    tan_descent = np.tan(theta) + 2 * h / d  # from v² = g d² / (2 cos²Θ (d tanΘ + h))
    np.testing.assert_allclose(factor, tan_descent / (tan_descent + s), rtol=1e-9)
    if slope_up == 0.0:
        np.testing.assert_allclose(factor, 1.0)


def test_ellipse_field_scales_the_major_axis_by_the_slope_factor() -> None:
    n, half = 101, 8.4
    polar = polar_grids(n, half)
    height = _plane_image(n, half, -0.2)  # ground falls away toward the goal
    cfg, paper = PlannerConfig(), PlannerConfig(ellipse={"landing_slope": False})
    ef = ellipse_field(height, np.ones((n, n), bool), polar, 2 * half / n, 0.0, cfg, CTX)
    ef0 = ellipse_field(height, np.ones((n, n), bool), polar, 2 * half / n, 0.0, paper, CTX)
    np.testing.assert_array_equal(ef.idx, ef0.idx)
    major0, _ = landing_sigma_axes(ef0.d_m, ef0.speed_mps, ef0.theta_rad, 1.62, ef0.h_m, CTX)
    np.testing.assert_allclose(ef0.major_m, major0)
    ahead = np.abs(polar.bearing_rad.ravel()[ef.idx]) < 0.3  # downhill along range: stretched
    behind = np.abs(polar.bearing_rad.ravel()[ef.idx]) > np.pi - 0.3  # uphill: shortened
    assert (ef.major_m[ahead] > 1.05 * ef0.major_m[ahead]).all()
    assert (ef.major_m[behind] < 0.97 * ef0.major_m[behind]).all()
    np.testing.assert_array_equal(ef.minor_m, ef0.minor_m)


# ---------------------------------------------------------------- selection


def test_angular_map_at_0_45_and_90_degrees() -> None:
    n, half = 101, 8.4  # odd side: the rover is at the centre of pixel (50, 50)
    polar = polar_grids(n, half)
    ang = angular_map(polar, 2.0, 7.0)
    px = 2 * half / n
    k = round(4.0 / px)
    assert ang[50 - k, 50] == pytest.approx(1.0)  # straight at the goal
    kk = round(4.0 / px / np.sqrt(2))
    assert ang[50 - kk, 50 + kk] == pytest.approx(np.cos(np.radians(45.0)))
    assert ang[50, 50 + k] == pytest.approx(0.0, abs=1e-12)  # 90° to the side
    assert ang[50 + kk, 50 + kk] == 0.0  # behind
    assert ang[50 - 5, 50] == 0.0  # closer than d_min


def test_distance_map_at_d_min_and_d_max() -> None:
    n, half = 101, 8.4
    polar = polar_grids(n, half)
    dm = distance_map(polar, 2.0, 7.0, 3.0)
    d = polar.dist_m
    ring = (d >= 2.0) & (d <= 7.0)
    i_min = np.unravel_index(np.argmin(np.where(ring, d, np.inf)), d.shape)
    i_max = np.unravel_index(np.argmax(np.where(ring, d, -np.inf)), d.shape)
    assert dm[i_min] == pytest.approx(0.0, abs=0.05)  # ≈ 1 - e^0
    assert dm[i_max] == pytest.approx(1 - np.exp(-3.0), abs=0.01)
    np.testing.assert_allclose(dm[ring], 1 - np.exp(-3.0 * (d[ring] - 2.0) / 5.0))
    assert (dm[~ring] == 0).all()


def _safe_ring(n: int, half: float) -> np.ndarray:
    d = polar_grids(n, half).dist_m
    safe = (d >= 2.0) & (d <= 7.0)
    safe[: n // 3, : n // 2] = False  # an unsafe region ahead-left
    return safe


def test_score_terms_sum_to_the_log_score() -> None:
    n, half = 120, 8.4
    cfg = PlannerConfig(weights=SelectionWeights(safety=2.0, angular=1.0, distance=0.5))
    sel = select(_safe_ring(n, half), polar_grids(n, half), cfg)
    pos = sel.score > 0
    total = sum(sel.log_terms.values())
    np.testing.assert_allclose(total[pos], np.log(sel.score[pos]), rtol=1e-4, atol=1e-5)
    w = {"safety": 2.0, "angular": 1.0, "distance": 0.5}
    expected = np.prod([sel.maps[k] ** (w[k] / 3.5) for k in w], axis=0)
    np.testing.assert_allclose(sel.score[pos], expected[pos], rtol=1e-4)
    assert sel.pixel is not None and sel.score[sel.pixel] == sel.score.max()


def test_weight_zero_removes_a_term() -> None:
    n, half = 120, 8.4
    safe, polar = _safe_ring(n, half), polar_grids(n, half)
    no_ang = select(safe, polar, PlannerConfig(weights=SelectionWeights(angular=0.0)))
    assert (no_ang.log_terms["angular"] == 0).all()
    expected = np.sqrt(no_ang.maps["safety"] * no_ang.maps["distance"])
    np.testing.assert_allclose(no_ang.score[safe], expected[safe], rtol=1e-4)
    # without the angular term, pixels behind the rover can win; with it they score 0
    full = select(safe, polar, PlannerConfig())
    behind = polar.cos_goal < 0
    assert (full.score[behind] == 0).all() and (no_ang.score[behind & safe] > 0).any()
    only_safety = select(safe, polar, PlannerConfig(weights=SelectionWeights(angular=0.0, distance=0.0)))
    assert only_safety.pixel is not None
    assert only_safety.maps["safety"][only_safety.pixel] == pytest.approx(1.0)


def test_pyramid_fill_at_holes_matches_cv2_resize() -> None:
    """The few-holes path (bilinear at the holes) reproduces cv2.resize's INTER_LINEAR/NEAREST_EXACT."""
    import cv2

    from hopsim.planning.pyramid import _bilinear_at

    rng = np.random.default_rng(0)
    img = rng.random((100, 100, 6)).astype(np.float32)
    idx = rng.integers(0, 800 * 800, 5000)
    r, c = np.divmod(idx, 800)
    up = cv2.resize(img, (800, 800), interpolation=cv2.INTER_LINEAR).reshape(-1, 6)[idx]
    np.testing.assert_allclose(_bilinear_at(img, r, c, 800), up, atol=1e-6)
    for m in (100, 300):
        cnt = rng.integers(0, 3, (m, m)).astype(np.float32)
        near = cv2.resize(cnt, (800, 800), interpolation=cv2.INTER_NEAREST_EXACT).ravel()[idx]
        cr, cc = (np.minimum(((i + 0.5) * m / 800).astype(int), m - 1) for i in (r, c))
        np.testing.assert_array_equal(near, cnt[cr, cc])


def test_truth_is_rotated_into_the_goal_up_frame() -> None:
    from hopsim.evaluation.scoring import truth_on_plan_grid
    from hopsim.planning.base import PlanResult
    from hopsim.terrain.types import Terrain

    xs = np.linspace(-20, 20, 401)
    heights = np.where(xs[None, :] > 4.0, (xs[None, :] - 4.0) * 1.5, 0.0) * np.ones((401, 1))  # 56° east of x=4
    terrain = Terrain(heights, 40.0, np.zeros((4, 4, 3), np.uint8))
    geom = MapGeometry.facing(np.zeros(3), np.array([0.0, 10.0]), 8.4, 200)  # goal +y: +x is image right
    res = PlanResult("no_safe_target", geometry=geom)
    safe, known = truth_on_plan_grid(terrain, res, 20.0, 0.3)
    assert known.all()
    x, _ = geom.pixel_centers_world()
    clear = np.abs(x - 4.0) > 0.3  # away from the footprint-wide edge of the slope
    np.testing.assert_array_equal(safe[clear], (x < 4.0)[clear])
    assert safe[:, :90].all() and not safe[:, 160:].any()


def test_safety_image_is_the_exact_edt() -> None:
    from scipy.ndimage import distance_transform_edt

    from hopsim.planning.selection import safety_image

    safe = _safe_ring(120, 8.4)
    ref = distance_transform_edt(np.pad(safe, 1))[1:-1, 1:-1]
    np.testing.assert_allclose(safety_image(safe), ref, atol=1e-4)
    assert not safety_image(np.zeros((5, 5), bool)).any()


def test_colour_pass_has_the_same_support_as_the_planning_pass() -> None:
    from hopsim.planning.pyramid import COLOR_CHANNELS, GEOMETRY_CHANNELS
    from hopsim.testing.clouds import flat_ground, terrain_cloud

    cloud = terrain_cloud(flat_ground, 20_000, seed=9)
    geom = MapGeometry.facing(np.zeros(3), np.array([5.0, 5.0]), 8.4, 200)
    geo = build_pyramid(cloud, geom, (50, 100, 200), GEOMETRY_CHANNELS)
    col = build_pyramid(cloud, geom, (50, 100, 200), COLOR_CHANNELS)
    full = build_pyramid(cloud, geom, (50, 100, 200))
    np.testing.assert_array_equal(geo.level, col.level)
    np.testing.assert_array_equal(geo.height, full.height)
    np.testing.assert_allclose(col.color, full.color, atol=1e-6)  # cv2 SIMD paths differ per channel count
    assert geo.color is None and col.color.shape == (200, 200, 3)


def test_naive_reference_with_rebuilt_ellipses_agrees() -> None:
    n, half = 70, 8.4
    cfg = PlannerConfig(ellipse={"confidence": _confidence_for_scale(3.0), "orientations": 12})
    ef, valid = _field(n, half, cfg, 7)
    flat = valid & (np.random.default_rng(8).random((n, n)) > 0.01)
    np.testing.assert_array_equal(safe_mask_naive(flat, ef, cached_kernels=False), safe_mask(flat, ef).safe)


def test_chamfer_bounds_used_by_the_safe_mask() -> None:
    import cv2
    from scipy.ndimage import distance_transform_edt

    from hopsim.planning.ellipse import CHAMFER_HI, CHAMFER_LO

    for seed, p in enumerate((0.0003, 0.003, 0.03, 0.3)):
        m = (np.random.default_rng(seed).random((300, 300)) > p).astype(np.uint8)
        dc = cv2.distanceTransform(m, cv2.DIST_L2, cv2.DIST_MASK_5).astype(np.float64)
        de = distance_transform_edt(m)
        ok = de > 0
        ratio = dc[ok] / de[ok]
        assert ratio.min() >= CHAMFER_LO and ratio.max() <= CHAMFER_HI


def test_safety_term_saturates_at_the_configured_clearance() -> None:
    from hopsim.planning.geometry import polar_grids
    from hopsim.planning.selection import _safety_term, safety_image

    n, half = 200, 10.0  # 0.1 m pixels
    polar = polar_grids(n, half)
    safe = np.zeros((n, n), bool)
    safe[20:180, 20:180] = True  # 8 m clear in the middle: clearance up to 8 m
    dt = safety_image(safe)
    sat = _safety_term(dt, polar, 0.5)
    assert sat.max() == 1.0 and sat[100, 100] == 1.0
    # 3 px from the border of the safe square: 0.3 m clearance -> 0.6 of the 0.5 m saturation
    assert sat[100, 22] == pytest.approx(dt[100, 22] * 0.1 / 0.5, rel=1e-4)
    assert 0.5 < sat[100, 22] < 0.7
    paper = _safety_term(dt, polar, 0.0)  # the paper's max-normalisation
    assert paper.max() == 1.0 and paper[100, 22] == pytest.approx(dt[100, 22] / dt.max(), rel=1e-6)


def test_kernel_memo_stays_within_its_byte_budget(monkeypatch: pytest.MonkeyPatch) -> None:
    from hopsim.planning import ellipse

    monkeypatch.setattr(ellipse, "KERNEL_MEMO_BYTES", 2 * 2**20)
    monkeypatch.setattr(ellipse, "_KERNELS_BY_KEY", {})
    monkeypatch.setattr(ellipse, "_kernel_memo_bytes", 0)
    keys = [(a << 24) | (b << 12) | o for a in range(100, 140, 4) for b in range(60, 100, 8) for o in range(0, 36, 6)]
    kernels = ellipse._kernels_for_keys(keys, 0.5, 36)
    assert sum(k.nbytes for k in kernels) > 4 * ellipse.KERNEL_MEMO_BYTES  # the budget had to act
    assert ellipse._kernel_memo_bytes <= ellipse.KERNEL_MEMO_BYTES
    assert sum(k.nbytes for k in ellipse._KERNELS_BY_KEY.values()) == ellipse._kernel_memo_bytes
    again = ellipse._kernels_for_keys(keys[-1:], 0.5, 36)[0]  # a memoised kernel is the kernel
    np.testing.assert_array_equal(again.mask, kernel(136, 92, 30, 0.5, 36).mask)
    np.testing.assert_array_equal(again.dy, kernel(136, 92, 30, 0.5, 36).dy)


# ---------------------------------------------------------------- flight path clearance


def _wall_image(n: int, half: float, at_m: float, height_m: float, width_m: float = 0.2) -> np.ndarray:
    """Level ground with a wall across the goal direction at forward distance ``at_m``."""
    forward = -(np.arange(n) + 0.5 - n / 2.0) * (2 * half / n)
    row = np.where(np.abs(forward - at_m) <= width_m / 2, height_m, 0.0)
    return np.broadcast_to(row[:, None], (n, n)).astype(np.float32)


def test_flight_path_over_a_wall() -> None:
    """A 1 m wall 3 m ahead: a 45° hop to 6 m passes 1.5 m over it (clear), one to 4 m only 0.75 m
    (blocked); hops sideways never cross it. Unobserved ground counts as clear."""
    from hopsim.planning.clearance import flight_clearance

    n, half = 400, 8.4
    polar = polar_grids(n, half)
    px = 2 * half / n
    height = _wall_image(n, half, 3.0, 1.0)
    valid = np.ones((n, n), bool)
    cfg = PlannerConfig()
    ef = ellipse_field(height, valid, polar, px, 0.0, cfg, CTX)
    fc = flight_clearance(height, valid, ef, px, 0.0, 1.62, cfg)

    def at(forward: float, right: float) -> bool:
        r, c = int(n / 2 - forward / px), int(n / 2 + right / px)
        assert ef.candidate[r, c]
        return bool(fc.clear[r, c])

    assert at(6.0, 0.0) and not at(4.0, 0.0) and not at(3.6, 0.5)
    assert at(2.4, 0.0)  # short of the wall
    assert at(0.0, 5.0) and at(0.0, -4.0) and at(-5.0, 0.0)  # sideways and backward
    assert fc.n_blocked > 0 and fc.n_checked == ef.idx.size
    no_data = valid & (height == 0)  # the wall unobserved: nothing blocks
    ef2 = ellipse_field(height, no_data, polar, px, 0.0, cfg, CTX)
    assert flight_clearance(height, no_data, ef2, px, 0.0, 1.62, cfg).n_blocked == 0
    low = _wall_image(n, half, 3.0, 0.3)  # a 0.3 m wall 3 m out: only landings just behind it are cut off
    ef3 = ellipse_field(low, valid, polar, px, 0.0, cfg, CTX)
    fc3 = flight_clearance(low, valid, ef3, px, 0.0, 1.62, cfg)
    cos_b = polar.cos_goal
    with np.errstate(divide="ignore", invalid="ignore"):  # distance along the path behind the wall
        behind = np.where(cos_b > 0.05, (polar.dist_m * cos_b - 3.0) / cos_b, -np.inf)
    blocked = ef3.candidate & ~fc3.clear
    # over a 0.3 m wall the parabola to d = x_w + δ is x_w·δ/d high: under 0.4 m only for δ < ~0.5 m,
    # plus the wall's and the corridor's width
    assert blocked.any() and (behind[blocked] > -0.3).all() and (behind[blocked] < 1.2).all()
    assert fc3.clear[ef3.candidate & (behind > 1.5)].all()
