"""Plane sweep on a rendered scene against MuJoCo's depth buffer; TSDF fusion against the terrain."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hopsim.perception.config import PerceptionConfig, VisionConfig
from hopsim.perception.dense import reconstruct_dense, scaled_intrinsics, sweep_depth
from hopsim.perception.synthetic import FlightSpec, make_terrain, render_flight


@pytest.fixture(scope="module")
def flight():
    terrain = make_terrain(seed=1)
    frames, _, _ = render_flight(terrain, FlightSpec(width=320, height=240, max_frames=9), seed=1)  # GL: conftest
    return terrain, frames


def test_sweep_matches_depth_buffer(flight) -> None:
    _, frames = flight
    intr = scaled_intrinsics(frames.intrinsics, 160)
    size = (intr.width, intr.height)
    grey = [
        cv2.cvtColor(cv2.resize(f.image, size, interpolation=cv2.INTER_AREA), cv2.COLOR_RGB2GRAY) for f in frames.frames
    ]
    grey = [g.astype(np.float32) / 255 for g in grey]
    cfw = [np.linalg.inv(f.world_from_cam) for f in frames.frames]
    i = 4
    nb = [2, 3, 5, 6]
    depth, _ = sweep_depth(
        grey[i],
        [grey[j] for j in nb],
        intr.matrix,
        cfw[i],
        [cfw[j] for j in nb],
        (0.4, 20.0),
        VisionConfig(dense_planes=48),
    )
    truth = cv2.resize(frames.frames[i].depth, size, interpolation=cv2.INTER_NEAREST)
    both = (depth > 0) & (truth > 0) & (truth < 6)
    assert both.sum() > 0.3 * (truth > 0).sum()
    rel = np.abs(depth[both] - truth[both]) / truth[both]
    assert np.median(rel) < 0.02
    assert np.percentile(rel, 90) < 0.08


def test_fused_cloud_lies_on_the_terrain(flight) -> None:
    terrain, frames = flight
    cfg = PerceptionConfig(vision=VisionConfig(dense_width=160, tsdf_voxel_m=0.05))
    truth_pts = []
    K_inv = np.linalg.inv(frames.intrinsics.matrix)
    for f in frames.frames:  # a stand-in for the sparse points: a few depth-buffer samples
        v, u = np.nonzero(f.depth > 0)
        sel = slice(None, None, 997)
        X = (K_inv @ np.stack([u[sel] + 0.5, v[sel] + 0.5, np.ones(len(u[sel]))])) * f.depth[v[sel], u[sel]]
        truth_pts.append((f.world_from_cam[:3, :3] @ X + f.world_from_cam[:3, 3:4]).T)
    res = reconstruct_dense(
        [f.image for f in frames.frames],
        [f.name for f in frames.frames],
        frames.intrinsics,
        [f.world_from_cam for f in frames.frames],
        np.vstack(truth_pts),
        cfg,
    )
    assert res.ok, res.reason
    P = res.cloud.points
    assert len(P) > 1000
    dz = np.abs(P[:, 2] - terrain.height(P[:, 0], P[:, 1]))
    assert np.median(dz) < 0.04
    assert np.all(res.cloud.normals[:, 2] >= 0)  # oriented up


@pytest.mark.parametrize("estimator", ["grid", "kdtree"])
def test_cloud_does_not_depend_on_the_input_order(estimator: str) -> None:
    """Open3D's CPU TSDF hands out its points in a thread-dependent order; the cloud the planner gets
    must not depend on it (the same vision seed once ended three different ways)."""
    from hopsim.perception.dense import cloud_with_normals

    rng = np.random.default_rng(0)
    xy = rng.uniform(-2, 2, (20000, 2))
    pts = np.column_stack([xy, 0.1 * np.sin(2 * xy[:, 0]) + 0.01 * rng.standard_normal(len(xy))])
    cols = rng.uniform(0, 1, pts.shape)
    a = cloud_with_normals(pts, cols, 0.05, 0.15, 60, estimator)
    perm = rng.permutation(len(pts))
    b = cloud_with_normals(pts[perm], cols[perm], 0.05, 0.15, 60, estimator)
    assert len(a) == len(b) > 1000
    np.testing.assert_allclose(a.points, b.points, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.normals, b.normals, rtol=0, atol=1e-9)
    # Against the truth: z = 0.1 sin(2x) has the normal (-0.2 cos 2x, 0, 1) with 1 cm noise.
    x = a.points[:, 0]
    truth = np.column_stack([-0.2 * np.cos(2 * x), np.zeros_like(x), np.ones_like(x)])
    truth /= np.linalg.norm(truth, axis=1, keepdims=True)
    inside = np.all(np.abs(a.points[:, :2]) < 1.8, axis=1)
    err = np.degrees(np.arccos(np.clip((a.normals * truth).sum(1), -1, 1)))[inside]
    assert np.median(err) < 1.5 and np.percentile(err, 95) < 4.0  # measured: grid 0.86 / 1.9, kdtree 1.4 / 3.1
