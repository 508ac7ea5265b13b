"""Position correction: align the new hop's dense cloud to the previous hop's (paper, Sec. II-C).

The launch position of a hop is assumed to be the previous landing point; bouncing makes that wrong.
Both clouds see the area around the landing point, but only partly overlap, and plain ICP on partial
overlap tends to lock onto a local minimum. So: align a section of both clouds around the overlap
first, then repeatedly drop the points of the new cloud with no counterpart in the old one (the
non-overlapping part), widen the section and shrink the correspondence distance, and realign.
The unknown is a translation only (gravity and heading come from the parabola fit), so the solver is a
translation-only point-to-plane ICP (3 unknowns, a 3x3 normal-equation solve per iteration, nearest
neighbours from a KD-tree). Open3D's 6-DoF point-to-plane ICP was tried as the engine first: on the
partial overlap of two hops it traded a small rotation against the translation and left 6-8 cm of
error where translation-only ICP leaves < 1 cm (same clouds). A bad alignment is flagged, not applied.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hopsim.perception.cloud import PointCloud
from hopsim.perception.config import VisionConfig


@dataclass
class IcpResult:
    """The translation to add to the new hop's positions (and cloud); ``applied`` False = rejected."""

    applied: bool
    reason: str
    translation: np.ndarray  # (3,) m; zero when not applied
    fitness: float  # fraction of the new section's points with a counterpart
    rmse_m: float  # inlier RMSE
    iterations: int
    num_points: int  # new-cloud points used in the last round


def correct_position(
    prev_cloud: PointCloud,
    new_cloud: PointCloud,
    center_xy: np.ndarray | None = None,
    cfg: VisionConfig | None = None,
    *,
    rounds: int = 4,
    iterations: int = 10,
) -> IcpResult:
    """Estimate the translation that moves ``new_cloud`` onto ``prev_cloud`` (both world frame, m).

    ``center_xy`` is where both hops see the ground (ahead of the new hop's launch point, which is the
    previous hop's landing estimate); without it, the centre of the overlap of the bounding boxes.
    """
    from scipy.spatial import cKDTree

    cfg = cfg or VisionConfig()
    zero = np.zeros(3)
    if len(prev_cloud) < 50 or len(new_cloud) < 50:
        return IcpResult(False, "too few points to align", zero, 0.0, float("nan"), 0, 0)
    if center_xy is None:
        lo = np.maximum(prev_cloud.points[:, :2].min(0), new_cloud.points[:, :2].min(0))
        hi = np.minimum(prev_cloud.points[:, :2].max(0), new_cloud.points[:, :2].max(0))
        if np.any(hi <= lo):
            return IcpResult(False, "the clouds do not overlap", zero, 0.0, float("nan"), 0, 0)
        center_xy = 0.5 * (lo + hi)
    center_xy = np.asarray(center_xy, float)[:2]

    t = np.zeros(3)
    dist = cfg.icp_max_dist_m
    half = cfg.icp_section_m
    keep_new = np.ones(len(new_cloud), bool)
    n_iter = 0
    fitness, rmse, n_used = 0.0, float("nan"), 0
    for r in range(rounds):
        # The section: a square around the overlap centre, growing each round.
        sect_prev = np.all(np.abs(prev_cloud.points[:, :2] - center_xy) <= half, axis=1)
        sect_new = keep_new & np.all(np.abs(new_cloud.points[:, :2] + t[:2] - center_xy) <= half, axis=1)
        if sect_prev.sum() < 50 or sect_new.sum() < 50:
            return IcpResult(False, f"section {2 * half:.1f} m has too few points", zero, 0.0, rmse, n_iter, 0)
        Q, N = prev_cloud.points[sect_prev], prev_cloud.normals[sect_prev]
        P = new_cloud.points[sect_new]
        tree = cKDTree(Q)
        for _ in range(iterations):
            d, idx = tree.query(P + t, distance_upper_bound=dist)
            ok = np.isfinite(d)
            if ok.sum() < 30:
                return IcpResult(False, "no correspondences within the section", zero, 0.0, rmse, n_iter, 0)
            n = N[idx[ok]]
            res = np.einsum("ij,ij->i", n, Q[idx[ok]] - P[ok] - t)  # point-to-plane residuals
            A = n.T @ n
            if np.linalg.cond(A) > 1e6:
                return IcpResult(False, "flat overlap: the offset is unobservable", zero, 0.0, rmse, n_iter, 0)
            step = np.linalg.solve(A, n.T @ res)
            t = t + step
            n_iter += 1
            if np.linalg.norm(step) < 1e-5:
                break
        d, idx = tree.query(P + t, distance_upper_bound=dist)
        ok = np.isfinite(d)
        fitness = float(ok.mean())
        rmse = float(np.sqrt(np.mean(np.einsum("ij,ij->i", N[idx[ok]], Q[idx[ok]] - P[ok] - t) ** 2)))
        n_used = int(ok.sum())
        # Eliminate the non-overlapping part: new points with no old point within the current distance.
        keep_new[np.nonzero(sect_new)[0][~ok]] = False
        if r < rounds - 1:
            dist = max(dist * 0.5, cfg.icp_min_dist_m)
            half *= cfg.icp_section_growth
    reason = ""
    if fitness < cfg.icp_min_fitness:
        reason = f"fitness {fitness:.2f} < {cfg.icp_min_fitness}"
    elif rmse > cfg.icp_max_rmse_m:
        reason = f"rmse {rmse:.3f} m > {cfg.icp_max_rmse_m}"
    elif np.linalg.norm(t) > cfg.icp_max_correction_m:
        reason = f"correction {np.linalg.norm(t):.2f} m > {cfg.icp_max_correction_m}"
    if reason:
        return IcpResult(False, reason, zero, fitness, rmse, n_iter, n_used)
    return IcpResult(True, "", t, fitness, rmse, n_iter, n_used)
