"""Position correction: ICP recovers a known offset between partially overlapping clouds."""

from __future__ import annotations

import numpy as np

from hopsim.perception.cloud import PointCloud
from hopsim.perception.config import VisionConfig
from hopsim.perception.icp import correct_position
from hopsim.perception.synthetic import make_terrain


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
    res = correct_position(prev, new, np.array([2.5, 0.0]), VisionConfig())
    assert res.applied, res.reason
    np.testing.assert_allclose(res.translation, -offset, atol=0.02)
    assert res.rmse_m < 0.03


def test_bad_alignment_is_flagged_not_applied() -> None:
    terrain = make_terrain(seed=2)
    prev = _cloud(terrain, -4.0, 4.0, 0.01, 0)
    far = _cloud(make_terrain(seed=7), -4.0, 4.0, 0.2, 1)  # another place, very noisy
    res = correct_position(prev, far, np.array([0.0, 0.0]), VisionConfig(icp_max_rmse_m=0.03))
    assert not res.applied
    assert np.all(res.translation == 0)
    empty = correct_position(prev, PointCloud.empty(), None, VisionConfig())
    assert not empty.applied and "too few" in empty.reason
