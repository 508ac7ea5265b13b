"""Position correction: ICP recovers a known offset between partially overlapping clouds."""

from __future__ import annotations

import numpy as np

from hopsim.perception.cloud import PointCloud
from hopsim.perception.config import IcpConfig
from hopsim.perception.icp import coarse_xy, correct_position, overlap_center
from hopsim.testing.vision_scenes import make_terrain


def _cloud(terrain, x0: float, x1: float, noise: float, seed: int) -> PointCloud:
    rng = np.random.default_rng(seed)
    xy = np.stack([rng.uniform(x0, x1, 20000), rng.uniform(-4, 4, 20000)], 1)
    z = terrain.height(xy[:, 0], xy[:, 1]) + noise * rng.standard_normal(len(xy))
    n = terrain.normal(xy[:, 0], xy[:, 1], 0.5)
    return PointCloud(np.column_stack([xy, z]), n, np.full((len(xy), 3), 0.5))


def test_recovers_offset_with_partial_overlap() -> None:
    terrain = make_terrain(seed=2)
    prev = _cloud(terrain, -4.0, 4.0, 0.01, 0)  # previous hop: behind and around the landing point
    offset = np.array([0.25, -0.2, 0.05])  # the new launch estimate is off by this
    new = _cloud(terrain, 1.0, 9.0, 0.01, 1).translated(offset)  # overlap: x in [1, 4] only
    res = correct_position(prev, new, np.array([2.5, 0.0]), IcpConfig())
    assert res.applied, res.reason
    np.testing.assert_allclose(res.translation, -offset, atol=0.02)
    assert res.rmse_m < 0.03


def test_bad_alignment_is_flagged_not_applied() -> None:
    terrain = make_terrain(seed=2)
    prev = _cloud(terrain, -4.0, 4.0, 0.01, 0)
    far = _cloud(make_terrain(seed=7), -4.0, 4.0, 0.2, 1)  # another place, very noisy
    res = correct_position(prev, far, np.array([0.0, 0.0]), IcpConfig(max_rmse_m=0.03))
    assert not res.applied
    assert np.all(res.translation == 0)
    empty = correct_position(prev, PointCloud.empty(), None, IcpConfig())
    assert not empty.applied and "too few" in empty.reason


def _textured_flat(x0: float, x1: float, y0: float, y1: float, seed: int) -> PointCloud:
    """Flat ground with a fixed speckle texture in the colours (the same texture for every cloud)."""
    from scipy.ndimage import gaussian_filter, map_coordinates

    tex = gaussian_filter(np.random.default_rng(42).standard_normal((800, 800)), 2.0)  # 2.5 cm cells, 20 m
    rng = np.random.default_rng(seed)
    xy = np.stack([rng.uniform(x0, x1, 30000), rng.uniform(y0, y1, 30000)], 1)
    grey = 0.5 + map_coordinates(tex, [(xy[:, 1] + 10) / 0.025, (xy[:, 0] + 10) / 0.025], order=1) / (3 * tex.std())
    n = np.tile([0.0, 0.0, 1.0], (len(xy), 1))
    return PointCloud(np.column_stack([xy, np.zeros(len(xy))]), n, np.repeat(grey[:, None], 3, 1))


def test_colour_alignment_recovers_offset_on_flat_ground() -> None:
    # Flat ground: point-to-plane ICP sees no horizontal offset; the texture does.
    prev = _textured_flat(-4.0, 4.0, -4.0, 4.0, 0)
    offset = np.array([0.37, -0.21, 0.04])
    new = _textured_flat(1.0, 9.0, -4.0, 4.0, 1).translated(offset)
    xy, peak = coarse_xy(prev, new, np.array([2.5, 0.0]), 3.0, 1.0)
    np.testing.assert_allclose(xy, -offset[:2], atol=0.02)
    assert peak > 0.5
    res = correct_position(prev, new, np.array([2.5, 0.0]), IcpConfig())
    assert res.applied, res.reason
    np.testing.assert_allclose(res.translation, -offset, atol=0.02)
    geometric = correct_position(prev, new, np.array([2.5, 0.0]), IcpConfig(coarse_xy=False))
    assert not geometric.applied or np.linalg.norm(geometric.translation[:2] + offset[:2]) > 0.2


def test_overlap_center_follows_the_shared_ground() -> None:
    # The new hop turned 90 deg: the fixed lead point lies outside the previous cloud.
    prev = _textured_flat(-4.0, 4.0, -2.0, 2.0, 0)
    new = _textured_flat(-2.0, 2.0, 0.0, 8.0, 1)
    c = overlap_center(prev, new, np.array([0.0, 0.0, 0.3]), np.pi / 2, IcpConfig())
    assert abs(c[0]) < 0.3 and 0.5 < c[1] < 1.5  # the middle of x in [-2, 2], y in [0, 2]


def test_yaw_search_recovers_a_failed_turn() -> None:
    # The new cloud's yaw is off by 60 deg about its launch point (a failed turn): the colour match at
    # the commanded yaw fails, the search finds the turn, then ICP the offset.
    from hopsim.perception.icp import rotated_about

    pivot = np.array([1.0, 0.5, 0.0])
    prev = _textured_flat(-4.0, 4.0, -4.0, 4.0, 0)
    truth = _textured_flat(-3.0, 5.0, -3.0, 4.0, 1)
    offset = np.array([0.2, -0.15, 0.03])
    new = rotated_about(truth, np.deg2rad(60.0), pivot).translated(offset)
    res = correct_position(prev, new, pivot[:2], IcpConfig(), pivot=pivot + offset)
    assert res.applied, res.reason
    assert abs(np.degrees(res.yaw_rad) + 60.0) < 1.5
    fixed = rotated_about(new, res.yaw_rad, pivot + offset).translated(res.translation)
    probe = np.array([[3.0, 2.0, 0.0]])  # a point 2.5 m from the pivot lands within a few cm of the truth
    moved = rotated_about(rotated_about(PointCloud(probe, probe, probe), np.deg2rad(60.0), pivot).translated(offset),
                          res.yaw_rad, pivot + offset).translated(res.translation)
    assert np.linalg.norm(moved.points[0, :2] - probe[0, :2]) < 0.06
    assert len(fixed) == len(new)
