"""Per-hop vision metrics against ground truth (evaluation only: the pipeline never reads the truth).

Ground truth comes in as plain arrays and callables -- true poses from the FrameSet, and
``ground_height(x, y)`` / ``ground_normal(x, y)`` (vectorised; e.g. hopsim.terrain.groundtruth
partially applied to a terrain) -- so this module depends on no terrain implementation.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from hopsim.numerics import dot, gram, matmul, norm, rotation_between
from hopsim.perception.types import PerceptionResult
from hopsim.perception.vision import load_estimated_poses
from hopsim.render.frames import FrameSet
from hopsim.status import OK

HeightFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
NormalFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _umeyama(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Similarity dst ~ s R src + t (least squares)."""
    ms, md = src.mean(0), dst.mean(0)
    a, b = src - ms, dst - md
    R, trace_sd = rotation_between(gram(b, a) / len(src))  # Umeyama's U D Vᵀ and trace(S D), by Horn's method
    s = float(trace_sd / ((a**2).sum() / len(src)))
    return s, R, md - s * matmul(R, ms)


def _normals_from_height(height: HeightFn, footprint_m: float) -> NormalFn:
    def normal(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        d = footprint_m / 2
        gx = (height(x + d, y) - height(x - d, y)) / (2 * d)
        gy = (height(x, y + d) - height(x, y - d)) / (2 * d)
        n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    return normal


def vision_metrics(
    result: PerceptionResult,
    frames: FrameSet,
    work_dir: Path,
    ground_height: HeightFn,
    *,
    ground_normal: NormalFn | None = None,
    alpha_deg: float = 20.0,
    d_max_m: float = 5.0,
    normal_footprint_m: float = 0.5,
    true_landing: np.ndarray | None = None,
    true_launch: np.ndarray | None = None,
    cell_m: float = 0.25,
) -> dict[str, Any]:
    """Registered/total, reprojection error, scale %, gravity deg, camera RMSE, dense accuracy, slopes, odometry.

    Near-field figures (``*_near``) use the points within ``d_max_m`` (horizontally) of the true
    camera ground track; completeness is the fraction of ``cell_m`` cells there holding a point.
    With ``true_launch`` the reconstruction is judged anchored on the true launch point (its own
    quality, without the odometry error of the launch estimate, which the landing errors report).
    """
    m: dict[str, Any] = {
        "status": result.status,
        "num_images": len(frames.frames),
        "num_registered": result.metrics.get("num_registered", 0),
        "mean_reproj_error_px": result.metrics.get("mean_reproj_error_px", float("nan")),
    }
    if result.status != OK:
        return m
    est = load_estimated_poses(work_dir)
    launch_before = np.zeros(3) if result.launch_before_icp is None else result.launch_before_icp
    # Shift that undoes what is not the reconstruction's doing: the ICP correction, or, with the true
    # launch known, the whole launch-estimate error.
    corr = (np.zeros(3) if result.launch_corrected is None else result.launch_corrected) - launch_before
    if true_launch is not None:
        corr = corr + launch_before - np.asarray(true_launch, float)
    fr = [f for f in frames.frames if f.name in est]
    C_true = np.array([f.world_from_cam[:3, 3] for f in fr])
    m.update(_trajectory_errors(est, fr, corr, C_true))
    m.update(_map_levelling_error(est, fr))
    P = result.cloud.points - corr
    m.update(_dense_errors(P, result.cloud.normals, C_true, ground_height,
                           ground_normal or _normals_from_height(ground_height, normal_footprint_m),
                           alpha_deg, d_max_m, cell_m))
    if true_landing is not None:
        m.update(_odometry_errors(result, launch_before, np.asarray(true_landing, float), true_launch))
    m["timing_s"] = dict(result.timing_s)
    return m


def _trajectory_errors(est: dict[str, np.ndarray], fr: list, corr: np.ndarray, C_true: np.ndarray) -> dict[str, Any]:
    """Scale, gravity, heading and rotation errors of the camera track (before ICP: the fit's own accuracy)."""
    C_est = np.array([est[f.name][:3, 3] - corr for f in fr])
    s, R, _ = _umeyama(C_est, C_true)
    rot_err = [
        np.degrees(np.arccos(np.clip((np.sum(est[f.name][:3, :3] * f.world_from_cam[:3, :3]) - 1) / 2, -1, 1)))
        for f in fr
    ]
    return {"scale_error_pct": 100.0 * abs(1.0 / s - 1.0),
            "gravity_error_deg": float(np.degrees(np.arccos(np.clip(R[2, 2], -1, 1)))),
            "heading_error_deg": float(np.degrees(abs(np.arctan2(R[1, 0], R[0, 0])))),
            "camera_rmse_m": float(np.sqrt(((C_est - C_true) ** 2).sum(1).mean())),
            "camera_rot_error_deg": float(np.mean(rot_err))}


def _dense_errors(P: np.ndarray, nrm: np.ndarray, C_true: np.ndarray, ground_height: HeightFn,
                  normal_fn: NormalFn, alpha_deg: float, d_max_m: float, cell_m: float) -> dict[str, Any]:
    """Distance to the true surface, slope errors and agreement (all points and near the track), completeness."""
    from scipy.spatial import cKDTree

    m: dict[str, Any] = {}
    h = ground_height(P[:, 0], P[:, 1])
    n_true = normal_fn(P[:, 0], P[:, 1])
    # Distance to the surface, to first order: vertical offset times the normal's z (exact for planes).
    dist = np.abs((P[:, 2] - h) * n_true[:, 2])
    slope_true = np.degrees(np.arccos(np.clip(n_true[:, 2], -1, 1)))
    slope_est = np.degrees(np.arccos(np.clip(nrm[:, 2], -1, 1)))
    agree = (slope_true > alpha_deg) == (slope_est > alpha_deg)
    track = C_true[:, :2]
    seg = np.linspace(track[0], track[-1], 50)
    near = cKDTree(seg).query(P[:, :2])[0] <= d_max_m
    for suffix, sel in (("", np.ones(len(P), bool)), ("_near", near)):
        if not sel.any():
            continue
        m[f"dense_median_m{suffix}"] = float(np.median(dist[sel]))
        m[f"dense_p90_m{suffix}"] = float(np.percentile(dist[sel], 90))
        m[f"slope_error_deg{suffix}"] = float(np.median(np.abs(slope_true[sel] - slope_est[sel])))
        m[f"slope_agreement{suffix}"] = float(agree[sel].mean())
        m[f"steep_fraction_true{suffix}"] = float((slope_true[sel] > alpha_deg).mean())
    lo, hi = seg.min(0) - d_max_m, seg.max(0) + d_max_m
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0], cell_m) + cell_m / 2, np.arange(lo[1], hi[1], cell_m) + cell_m / 2)
    cells = np.stack([gx.ravel(), gy.ravel()], 1)
    cells = cells[cKDTree(seg).query(cells)[0] <= d_max_m]
    hit = cKDTree(P[:, :2]).query(cells, distance_upper_bound=cell_m / 2)[0] < np.inf
    m["completeness_near"] = float(hit.mean()) if len(cells) else float("nan")
    m["num_points"] = len(P)
    return m


def _odometry_errors(result: PerceptionResult, launch_before: np.ndarray, tl: np.ndarray,
                     true_launch: np.ndarray | None) -> dict[str, Any]:
    """Launch and landing position errors against the truth, before and after ICP."""
    m: dict[str, Any] = {}
    before = np.asarray(result.landing_estimate if result.landing_before_icp is None else result.landing_before_icp)
    if true_launch is not None:
        m["launch_error_m"] = norm(launch_before - np.asarray(true_launch, float))
        m["launch_error_after_icp_m"] = float(
            norm(np.asarray(result.launch_corrected) - np.asarray(true_launch, float))
        )
    m["landing_error_m"] = norm(before - tl)
    m["landing_error_xy_m"] = norm((before - tl)[:2])
    if result.landing_estimate is not None:
        m["landing_error_after_icp_m"] = norm(result.landing_estimate - tl)
    return m


def _map_levelling_error(est: dict[str, np.ndarray], fr: list) -> dict:
    """The map's own levelling error (evaluation): the median angle between the estimated and the true
    "up" in each camera, the attitudes the cloud is built with.

    ``gravity_error_deg`` above is the tilt of the best similarity between the estimated and true
    camera centres; that rotation is poorly conditioned on a short, flat arc with 0.1-0.3 m of smooth
    distortion (22 deg "tilt" for a map whose camera attitudes were 0.4 deg off and whose cloud lay
    4 cm from the surface). The similarity's scale stays well conditioned (``scale_error_pct``).
    """
    # the up direction seen in a camera, R.T @ z, is the third row of its world_from_cam rotation
    tilt = [np.degrees(np.arccos(np.clip(float(dot(est[f.name][2, :3], f.world_from_cam[2, :3])),
                                         -1.0, 1.0))) for f in fr]
    return {"levelling_error_deg": float(np.median(tilt))}


def annulus_coverage(points_xy: np.ndarray, center_xy: np.ndarray, d_min_m: float, d_max_m: float,
                     reach_m: float = 0.25, cell_m: float = 0.1) -> float:
    """Fraction of the annulus d_min..d_max around ``center_xy`` within ``reach_m`` of a point.

    The area the next hop can target that the map has actually observed (the pyramid's coarse fill
    reaches further, but an unobserved pixel is unsafe). Sampled on a ``cell_m`` grid.
    """
    from scipy.spatial import cKDTree

    c = np.asarray(center_xy, float)[:2]
    ax = np.arange(-d_max_m, d_max_m + cell_m / 2, cell_m)
    gx, gy = np.meshgrid(ax, ax)
    r = np.hypot(gx, gy).ravel()
    cells = np.stack([gx.ravel(), gy.ravel()], 1)[(r >= d_min_m) & (r <= d_max_m)] + c
    if len(points_xy) == 0 or len(cells) == 0:
        return 0.0
    hit = cKDTree(np.asarray(points_xy, float)[:, :2]).query(cells, distance_upper_bound=reach_m)[0] < np.inf
    return float(hit.mean())


def oracle_points(frames: FrameSet, max_range_m: float, stride: int = 2) -> np.ndarray:
    """The true world points the camera saw in this flight (rendered depth, true poses), (N, 3)."""
    from hopsim.perception.oracle import backproject

    K = frames.depth_matrix
    pts = [backproject(f.depth, f.image, K, f.world_from_cam, stride, max_range_m)[0]
           for f in frames.frames if f.depth is not None]
    return np.concatenate(pts) if pts else np.zeros((0, 3))
