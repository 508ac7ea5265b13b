"""Voxel thinning and grid-PCA normals against ground truth and a plain reference implementation."""

from __future__ import annotations

import numpy as np
import pytest

from hopsim.perception.normals import _BALL_OFFSETS, estimate_normals, voxel_downsample


def _reference_normals(points: np.ndarray, radius_m: float) -> np.ndarray:
    """The definition, written plainly: PCA over the points of the cells within the ball of offsets."""
    cell = radius_m / 2.0
    keys = [tuple(k) for k in np.floor(points / cell).astype(int)]
    members: dict[tuple, list[int]] = {}
    for i, k in enumerate(keys):
        members.setdefault(k, []).append(i)
    out = np.zeros_like(points)
    for i, k in enumerate(keys):
        idx = [j for o in _BALL_OFFSETS for j in members.get((k[0] + o[0], k[1] + o[1], k[2] + o[2]), [])]
        if len(idx) < 3:
            out[i] = [1.0, 0.0, 0.0]
            continue
        q = points[idx]
        n = np.linalg.eigh(np.cov(q.T, bias=True))[1][:, 0]
        out[i] = n if n[2] >= 0 else -n
    return out


def test_normals_match_the_plain_definition() -> None:
    rng = np.random.default_rng(3)
    xy = rng.uniform(0.0, 1.2, (1500, 2))
    z = 0.3 * np.sin(3 * xy[:, 0]) + 0.02 * rng.normal(size=len(xy))
    pts = np.column_stack([xy, z])
    got = estimate_normals(pts, 0.15)
    want = _reference_normals(pts, 0.15)
    # Same neighbourhoods; only the summation (moments vs np.cov) differs.
    assert np.abs(np.abs((got * want).sum(1)) - 1.0).max() < 1e-9


@pytest.mark.parametrize("slope_deg", [0.0, 15.0, 35.0])
def test_normals_of_a_plane(slope_deg: float) -> None:
    rng = np.random.default_rng(0)
    xy = rng.uniform(-2, 2, (20000, 2))
    t = np.tan(np.radians(slope_deg))
    pts = np.column_stack([xy, t * xy[:, 0] + 5.0])
    n = estimate_normals(pts, 0.15)
    truth = np.array([-t, 0.0, 1.0]) / np.hypot(t, 1.0)
    interior = np.all(np.abs(xy) < 1.8, axis=1)
    assert np.degrees(np.arccos(np.clip(n[interior] @ truth, -1, 1))).max() < 0.01
    assert (n[:, 2] >= 0).all()  # oriented up


def test_isolated_point_is_marked_unsafe() -> None:
    pts = np.array([[0.0, 0.0, 0.0], [5.0, 5.0, 0.0], [5.01, 5.0, 0.0], [5.0, 5.01, 0.0]])
    n = estimate_normals(pts, 0.15)
    assert np.array_equal(n[0], [1.0, 0.0, 0.0])


def test_voxel_downsample_averages_per_voxel_in_key_order() -> None:
    pts = np.array([[0.11, 0.0, 0.0], [0.01, 0.02, 0.0], [0.03, 0.04, 0.0], [-0.02, 0.0, 0.0]])
    cols = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [1.0, 1.0, 1.0]])
    p, c = voxel_downsample(pts, cols, 0.05)
    # voxels by (x, y, z) key: x-cell -1, then 0, then 2
    np.testing.assert_allclose(p, [[-0.02, 0, 0], [0.02, 0.03, 0], [0.11, 0, 0]])
    np.testing.assert_allclose(c, [[1, 1, 1], [0, 0.5, 0.5], [1, 0, 0]])
    p2, c2 = voxel_downsample(pts, None, 0.05)
    np.testing.assert_array_equal(p2, p)
    assert not c2.any() and c2.shape == p.shape


def test_voxel_keys_refuse_a_point_out_of_range() -> None:
    with pytest.raises(ValueError, match="too far"):
        voxel_downsample(np.array([[1e6, 0.0, 0.0]]), None, 0.05)
