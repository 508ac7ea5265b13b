"""Ground-truth ("oracle") perception: rendered depth back-projected with the true camera poses.

The cloud's geometry relative to the launch point is exact, but it is anchored on the rover's
position *estimate*, so localisation error propagates as it would with vision.
This stage is ground truth by design: it is handed the true poses (it never reads the terrain or
``hopsim.terrain.groundtruth``) and is the upper bound of what the camera allows, what vision would
deliver if structure from motion, scale and dense matching were perfect.
"""

from __future__ import annotations

import time

import numpy as np

from hopsim.numerics import transform_points
from hopsim.perception.cloud import PointCloud
from hopsim.perception.config import PerceptionConfig
from hopsim.perception.normals import estimate_normals, voxel_downsample
from hopsim.perception.types import PerceptionResult
from hopsim.render.frames import FrameSet
from hopsim.status import FAILED, OK


def backproject(depth: np.ndarray, image: np.ndarray | None, K: np.ndarray, world_from_cam: np.ndarray,
                stride: int, max_range: float) -> tuple[np.ndarray, np.ndarray | None]:
    """Pixels (every ``stride``-th) with valid depth -> world points and their colours in [0, 1].

    ``K`` is the depth image's; the image may be larger (same field of view): a point takes the
    colour of the image pixel under its depth pixel's centre. ``image=None``: no colours.
    """
    h, w = depth.shape
    vs, us = np.mgrid[stride // 2 : h : stride, stride // 2 : w : stride]
    z = depth[vs, us]
    ok = (z > 1e-3) & (z < max_range)
    vs, us = vs[ok], us[ok]
    u, v, z = us.astype(float), vs.astype(float), z[ok].astype(float)
    cam = np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], axis=1)
    pts = transform_points(cam, world_from_cam[:3, :3], world_from_cam[:3, 3])
    if image is None:
        return pts, None
    ih, iw = image.shape[:2]
    if (ih, iw) != (h, w):
        vs = np.minimum(((vs + 0.5) * (ih / h)).astype(int), ih - 1)
        us = np.minimum(((us + 0.5) * (iw / w)).astype(int), iw - 1)
    return pts, image[vs, us].astype(float) / 255.0


def perceive_oracle(frames: FrameSet, start_true: np.ndarray, launch_estimate: np.ndarray,
                    rest_true: np.ndarray, cfg: PerceptionConfig, stride: int = 2,
                    yaw_offset_rad: float = 0.0) -> PerceptionResult:
    """Fuse every frame's depth into a voxel-thinned cloud with PCA normals, anchored on the estimate.

    ``start_true``/``rest_true`` (CoG) give the exact displacement of the flight; the landing
    estimate is the launch estimate plus that displacement, turned by the rover's yaw error (the
    mission adds Δs on top).
    """
    t0 = time.perf_counter()
    with_depth = [f for f in frames.frames if f.depth is not None]
    if not with_depth:
        return PerceptionResult(FAILED, PointCloud.empty(), None, "no depth frames")
    K = frames.depth_matrix
    pts, cols = zip(*(backproject(f.depth, f.image if frames.has_rgb else None, K, f.world_from_cam, stride,
                                  cfg.max_range_m) for f in with_depth), strict=True)
    points = np.concatenate(pts)
    colors = np.concatenate(cols) if frames.has_rgb else None
    t1 = time.perf_counter()
    points, colors = voxel_downsample(points, colors, cfg.voxel_m)
    normals = estimate_normals(points, cfg.normal_radius_m)
    t2 = time.perf_counter()
    # The rover's frame: its position estimate at launch and its yaw estimate (gyro), so the map and
    # the rover's own heading agree; ``yaw_offset_rad`` = yaw estimate - true yaw at launch.
    c, s = np.cos(yaw_offset_rad), np.sin(yaw_offset_rad)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    start, est = np.asarray(start_true, float), np.asarray(launch_estimate, float)
    cloud = PointCloud(transform_points(points - start, Rz, est), transform_points(normals, Rz), colors)
    landing = transform_points(np.asarray(rest_true, float) - start, Rz, est)
    return PerceptionResult(
        OK, cloud, landing,
        metrics={"n_points": len(cloud), "n_frames": len(with_depth)},
        timing_s={"backproject": t1 - t0, "normals": t2 - t1},
    )
