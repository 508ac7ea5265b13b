"""The vision rest estimate's height from the flight's own cloud (perception.vision.rest_height_from_map)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hopsim.config import load_scenario
from hopsim.mission.perceive import REST_GROUND_MIN_POINTS, RestStance, rest_height_from_cloud
from hopsim.perception.cloud import PointCloud, cloud_ground

STANCE = RestStance(standing_cog_height_m=0.04, footprint_radius_m=0.125)


def _plane_cloud(z0: float, slope: float = 0.0, noise_m: float = 0.0, seed: int = 0) -> PointCloud:
    """A 4 m x 4 m patch of ground z = z0 + slope * x at 5 cm spacing (the perception voxel), with noise."""
    g = np.arange(-2.0, 2.0, 0.05)
    x, y = np.meshgrid(g, g)
    z = z0 + slope * x + np.random.default_rng(seed).normal(0.0, noise_m, x.shape)
    pts = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    up = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    return PointCloud(pts, up, np.full_like(pts, 0.5))


def test_cloud_ground_is_the_local_median() -> None:
    cloud = _plane_cloud(0.3, noise_m=0.01)  # 1 cm noise, ~20 points: 1 cm is 3 sigma of their median
    assert cloud_ground(cloud, 0.125)(0.2, -0.3) == pytest.approx(0.3, abs=0.01)
    # on a 10 % slope the footprint's median is the height at its centre
    sloped = _plane_cloud(0.0, slope=0.1)
    assert cloud_ground(sloped, 0.125)(1.0, 0.0) == pytest.approx(0.1, abs=1e-9)


def test_cloud_ground_unseen_ground_is_nan() -> None:
    cloud = _plane_cloud(0.3)
    assert math.isnan(cloud_ground(cloud, 0.125)(5.0, 5.0))  # outside the patch
    # a corner: 4 points under the footprint, fewer than the rest height needs
    assert math.isnan(cloud_ground(cloud, 0.125, min_points=REST_GROUND_MIN_POINTS)(1.99, 1.99))
    assert math.isnan(cloud_ground(PointCloud.empty(), 0.125)(0.0, 0.0))


@pytest.mark.parametrize("error_m", [-0.14, -0.05, 0.0, 0.12, 0.23])
def test_rest_height_is_put_on_the_cloud(error_m: float) -> None:
    """Whatever the extrapolated height's error (the measured 5-95 % range), the estimate ends on the cloud's
    ground plus the standing height, within the cloud's own noise; x and y are untouched."""
    ground = 0.55
    cloud = _plane_cloud(ground, noise_m=0.01, seed=3)
    true_cog = np.array([0.4, 0.1, ground + STANCE.standing_cog_height_m])
    extrapolated = true_cog + np.array([0.0, 0.0, error_m])
    est, moved = rest_height_from_cloud(extrapolated, cloud, STANCE)
    assert est[:2].tolist() == extrapolated[:2].tolist()
    assert est[2] == pytest.approx(true_cog[2], abs=0.01)
    assert moved == pytest.approx(-error_m, abs=0.01)


def test_rest_height_without_ground_keeps_the_estimate() -> None:
    est0 = np.array([9.0, 9.0, 1.23])
    est, moved = rest_height_from_cloud(est0, _plane_cloud(0.0), STANCE)
    assert moved is None and est.tolist() == est0.tolist()


def test_presets_keep_the_extrapolated_height() -> None:
    """On by default; the legacy and paper presets keep the behaviour before it; an explicit --set wins."""
    assert load_scenario("valley-plateau").perception.vision.rest_height_from_map is True
    for preset in ("legacy", "paper"):
        cfg = load_scenario("valley-plateau", [f'mission.preset="{preset}"'])
        assert cfg.perception.vision.rest_height_from_map is False
    cfg = load_scenario("valley-plateau", ['mission.preset="legacy"', "perception.vision.rest_height_from_map=true"])
    assert cfg.perception.vision.rest_height_from_map is True
