"""Plane sweep on a rendered scene against MuJoCo's depth buffer; TSDF fusion against the terrain."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hopsim.perception.config import DenseConfig, PerceptionConfig, VisionConfig
from hopsim.perception.dense import reconstruct_dense, scaled_intrinsics, sweep_depth
from hopsim.testing.vision_scenes import FlightSpec, make_terrain, render_flight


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
        DenseConfig(planes=48),
    )
    truth = cv2.resize(frames.frames[i].depth, size, interpolation=cv2.INTER_NEAREST)
    both = (depth > 0) & (truth > 0) & (truth < 6)
    assert both.sum() > 0.3 * (truth > 0).sum()
    rel = np.abs(depth[both] - truth[both]) / truth[both]
    assert np.median(rel) < 0.02
    assert np.percentile(rel, 90) < 0.08


def test_fused_cloud_lies_on_the_terrain(flight) -> None:
    terrain, frames = flight
    cfg = PerceptionConfig(vision=VisionConfig(dense={"width": 160, "tsdf_voxel_m": 0.05}))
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


def test_far_points_get_the_wider_normal_radius() -> None:
    """Range-adaptive normals: near points keep the footprint radius, far points get exactly the normals a
    wider radius gives (their neighbourhoods are complete), and with depth noise that grows with range
    (stereo: ~range^2) the far normals are closer to the truth."""
    from hopsim.perception.dense import cloud_with_normals

    rng = np.random.default_rng(1)
    xy = rng.uniform(-6, 6, (60000, 2))
    cam = np.array([[0.0, 0.0, 1.5]])
    r = np.linalg.norm(np.column_stack([xy, np.zeros(len(xy))]) - cam, axis=1)
    pts = np.column_stack([xy, 0.0015 * r**2 * rng.standard_normal(len(xy))])  # a flat plane, noisy at range
    cols = np.zeros_like(pts)
    near_only = cloud_with_normals(pts, cols, 0.05, 0.15, 60)
    wide_only = cloud_with_normals(pts, cols, 0.05, 0.25, 100)
    mixed = cloud_with_normals(pts, cols, 0.05, 0.15, 60, camera_centres=cam, far_range_m=3.0,
                               far_radius_m=0.25, far_max_nn=100)
    np.testing.assert_array_equal(mixed.points, near_only.points)
    far = np.linalg.norm(mixed.points - cam, axis=1) > 3.0
    assert 0.2 < far.mean() < 0.95
    np.testing.assert_allclose(mixed.normals[~far], near_only.normals[~far], atol=1e-12)
    np.testing.assert_allclose(mixed.normals[far], wide_only.normals[far], atol=1e-9)
    tilt = np.degrees(np.arccos(np.clip(mixed.normals[:, 2], -1, 1)))
    tilt_near_only = np.degrees(np.arccos(np.clip(near_only.normals[:, 2], -1, 1)))
    assert np.median(tilt[far]) < 0.8 * np.median(tilt_near_only[far])
    # Without camera centres (or an infinite far range) nothing changes.
    same = cloud_with_normals(pts, cols, 0.05, 0.15, 60, far_range_m=3.0, far_radius_m=0.25)
    np.testing.assert_array_equal(same.normals, near_only.normals)


# --- plane families on an exactly known scene -----------------------------------------------------

_K = np.array([[80.0, 0, 80], [0, 80.0, 60], [0, 0, 1]])
_W, _H = 160, 120


def _cam_over_plane(x: float, height_m: float = 1.5, pitch_deg: float = 30.0) -> np.ndarray:
    """cam_from_world of a camera at (x, 0, height) looking along +x, pitched down (OpenCV axes)."""
    p = np.radians(pitch_deg)
    fwd = np.array([np.cos(p), 0, -np.sin(p)])
    right = np.array([0, -1.0, 0])
    R_wc = np.stack([right, np.cross(fwd, right), fwd], 1)
    T = np.eye(4)
    T[:3, :3] = R_wc.T
    T[:3, 3] = -R_wc.T @ np.array([x, 0, height_m])
    return T


def _render_plane(cam_from_world: np.ndarray, tex: np.ndarray, texel_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Image and z-depth of the textured plane z = 0, ray-cast exactly (pixel centres at i + 0.5)."""
    u, v = np.meshgrid(np.arange(_W) + 0.5, np.arange(_H) + 0.5)
    rays = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(_K).T
    R_wc = cam_from_world[:3, :3].T
    C = -R_wc @ cam_from_world[:3, 3]
    d = rays @ R_wc.T
    t = -C[2] / d[..., 2]
    P = C + d * t[..., None]
    half = tex.shape[0] / 2
    mx = (P[..., 0] / texel_m + half - 0.5).astype(np.float32)  # texel centres at i + 0.5
    my = (P[..., 1] / texel_m + half - 0.5).astype(np.float32)
    return cv2.remap(tex, mx, my, cv2.INTER_LINEAR), np.where(t > 0, t, 0).astype(np.float32)


@pytest.mark.parametrize("sweep", ["fronto", "ground", "both"])
def test_sweep_is_unbiased_on_a_plane(sweep: str) -> None:
    """A rendered flat plane: the depth is right to a fraction of a percent with every plane family.

    OpenCV's warp indexes pixel centres at i and K at i + 0.5; before the homography was conjugated by
    the half-pixel shift the depths came out 0.5 % (fronto) and 1.2 % (ground) short here.
    """
    from hopsim.perception.dense import plane_families

    rng = np.random.default_rng(0)
    tex = cv2.GaussianBlur(rng.standard_normal((2048, 2048)).astype(np.float32), (0, 0), 2.0)
    tex = (tex - tex.min()) / (tex.max() - tex.min())
    cams = [_cam_over_plane(0.1 * k) for k in range(5)]
    views = [_render_plane(T, tex, 0.01) for T in cams]
    truth = views[2][1]
    v, u = np.nonzero(truth > 0)
    seen = (np.stack([u + 0.5, v + 0.5, np.ones(len(u))], 1) @ np.linalg.inv(_K).T) * truth[v, u, None]
    vc = DenseConfig(planes=64, sweep=sweep, min_texture_std=0.0)
    families = plane_families(vc, cams[2], seen[::50], (0.5, 15.0))
    assert len(families) == (2 if sweep == "both" else 1)
    src = (0, 1, 3, 4)
    depth, _ = sweep_depth(views[2][0], [views[j][0] for j in src], _K, cams[2], [cams[j] for j in src],
                           (0.5, 15.0), vc, families)
    ok = (depth > 0) & (truth > 0) & (truth < 6)
    assert ok.sum() > 0.5 * (truth > 0).sum()
    rel = (depth[ok] - truth[ok]) / truth[ok]
    # measured: fronto +0.11 % / 0.91 %, ground +0.002 % / 0.36 %
    assert abs(np.median(rel)) < 0.003
    assert np.median(np.abs(rel)) < (0.006 if sweep == "ground" else 0.012)


def test_ground_family_falls_back_when_the_camera_is_below_the_scene() -> None:
    from hopsim.perception.dense import plane_families

    cam = _cam_over_plane(0.0)
    above = np.tile([0.0, -3.0, 5.0], (50, 1))  # camera frame: y down, so -y is above the camera
    fams = plane_families(DenseConfig(sweep="ground"), cam, above, (0.5, 15.0))
    assert len(fams) == 1 and np.allclose(fams[0].normal_cam, [0, 0, 1])
    below = np.tile([0.0, 1.0, 3.0], (50, 1))
    (ground,) = plane_families(DenseConfig(sweep="ground"), cam, below, (0.5, 15.0))
    np.testing.assert_allclose(ground.normal_cam, cam[:3, :3] @ [0, 0, -1])


def test_consistency_neighbours_skip_frames_without_a_depth_map() -> None:
    """With a depth map every 2nd frame, a map's neighbours are the 2 computed frames each side."""
    from hopsim.perception.dense import consistency_filter

    cams = [_cam_over_plane(0.1 * k) for k in range(9)]
    depths = [_render_plane(T, np.zeros((64, 64), np.float32), 1.0)[1] if k % 2 == 0 else
              np.zeros((_H, _W), np.float32) for k, T in enumerate(cams)]
    computed = [0, 2, 4, 6, 8]
    kept = consistency_filter(depths, _K, cams, 0.01, min_agree=3, computed=computed)
    assert (kept[4] > 0).mean() > 0.5 * (depths[4] > 0).mean()  # agrees with maps 0, 2, 6 and 8
    fixed = consistency_filter(depths, _K, cams, 0.01, min_agree=3)  # neighbours 2, 3, 5, 6: two are empty
    assert not (fixed[4] > 0).any()
    assert not (kept[3] > 0).any()  # a frame without a map stays without one
