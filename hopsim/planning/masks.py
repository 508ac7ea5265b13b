"""Stage 2: the flat-area masks -- the one stage in which the two planners differ (Sec. III).

* normal:     a pixel is flat where its mean vertical normal component n_v >= cos α.
* protrusion: a RANSAC ground plane is fitted to the cloud points within R of the rover; a pixel
  whose mean height lies farther than a threshold from that plane is an obstacle.

Both criteria are evaluated on the same variable-resolution image, so a batch comparing the
planners isolates the criterion. Pixels without data are no landing site for both: unknown, not
unsafe, in the three-valued masks (:func:`three_valued`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hopsim.numerics import dot, smallest_principal_axis
from hopsim.perception.cloud import PointCloud
from hopsim.planning.config import PlannerConfig
from hopsim.planning.geometry import MapGeometry
from hopsim.planning.pyramid import PyramidImage

# Three-valued masks (int8): what the map says of a pixel. Unknown is no landing site (the paper's rule);
# the figures draw it in its own colour.
SAFE, UNSAFE, UNKNOWN = 1, 0, -1


def three_valued(safe: np.ndarray, unknown: np.ndarray) -> np.ndarray:
    """(n, n) int8: SAFE where ``safe``, else UNKNOWN where ``unknown``, else UNSAFE."""
    return np.where(safe, np.int8(SAFE), np.where(unknown, np.int8(UNKNOWN), np.int8(UNSAFE))).astype(np.int8)


@dataclass
class FlatMask:
    """Binary flat-area mask on the top level, plus criterion-specific numbers for the record."""

    flat: np.ndarray  # (n, n) bool, True = flat (a possible landing surface)
    info: dict[str, float] = field(default_factory=dict)
    plane: np.ndarray | None = None  # (4,) unit normal (z > 0) and offset: n·p + c = 0 (protrusion)


def normal_flat_mask(pyr: PyramidImage, cfg: PlannerConfig) -> FlatMask:
    """Flat where n_v >= cos(α) (the proposed method)."""
    flat = pyr.valid & (pyr.n_v >= np.float32(np.cos(np.radians(cfg.max_slope_deg))))
    return FlatMask(flat, {"flat_fraction": float(flat.mean())})


@dataclass(frozen=True)
class PlaneFit:
    """A RANSAC plane: unit normal (z >= 0), offset c with n·p + c = 0, inlier count on the sample."""

    normal: np.ndarray
    offset: float
    inliers: int
    sample_size: int


def fit_ground_plane(points: np.ndarray, *, inlier_m: float, iterations: int, sample_points: int,
                     seed: int) -> PlaneFit | None:
    """Seeded RANSAC plane fit followed by a least-squares refit on the inliers; None if < 3 points.

    Our own numpy RANSAC instead of Open3D's ``segment_plane``: Open3D's runs its hypotheses in
    parallel, so reproducibility rests on its threading as well as on ``o3d.utility.random.seed``;
    this one is a pure function of (points, seed). Hypotheses are scored on a fixed random
    subsample, which keeps the cost independent of the cloud size. No BLAS calls: on a shared
    2-core host a threaded BLAS product was seen to stall for 100+ ms.
    """
    if points.shape[0] < 3:
        return None
    rng = np.random.default_rng(seed)
    if points.shape[0] > sample_points:
        sample = points[np.sort(rng.choice(points.shape[0], sample_points, replace=False))]
    else:
        sample = points
    m = sample.shape[0]
    tri = rng.integers(0, m, size=(iterations, 3))
    p0, p1, p2 = sample[tri[:, 0]], sample[tri[:, 1]], sample[tri[:, 2]]
    nrm = np.cross(p1 - p0, p2 - p0)
    lens = np.linalg.norm(nrm, axis=1)
    ok = lens > 1e-9
    if not ok.any():
        return None
    nrm, p0 = nrm[ok] / lens[ok, None], p0[ok]
    offs = -np.einsum("ij,ij->i", nrm, p0)
    best_count, best = -1, 0
    # Scoring in float32 on coordinates centred on the sample (precise to ~1e-6 m over tens of m).
    c0 = sample.mean(axis=0)
    sc = (sample - c0).astype(np.float32)
    sx, sy, sz = (sc[:, i:i + 1] for i in range(3))
    offs_c = (offs + np.einsum("ij,j->i", nrm, c0)).astype(np.float32)  # n·(p - c0) + c' = n·p + c
    nrm32 = nrm.astype(np.float32)
    for start in range(0, nrm.shape[0], 64):  # chunks bound the (points x hypotheses) matrix
        nb, ob = nrm32[start:start + 64], offs_c[start:start + 64]
        dist = np.abs(sx * nb[:, 0] + sy * nb[:, 1] + sz * nb[:, 2] + ob)
        counts = (dist <= inlier_m).sum(axis=0)
        j = int(np.argmax(counts))
        if counts[j] > best_count:  # strict: the earliest best hypothesis wins (deterministic)
            best_count, best = int(counts[j]), start + j
    nb = nrm[best]
    inl = sample[np.abs(sample[:, 0] * nb[0] + sample[:, 1] * nb[1] + sample[:, 2] * nb[2] + offs[best]) <= inlier_m]
    normal, offset = nrm[best], float(offs[best])
    if inl.shape[0] >= 3:
        centroid = inl.mean(axis=0)
        normal = smallest_principal_axis(inl)
        offset = -float(dot(normal, centroid))
    if normal[2] < 0:
        normal, offset = -normal, -offset
    return PlaneFit(normal, offset, best_count, m)


def _points_near(points: np.ndarray, pos: np.ndarray, radius: float, n_sample: int, seed: int) -> np.ndarray:
    """Up to ~n_sample cloud points within ``radius`` of ``pos``, drawn at random (seeded).

    Drawing indices first and testing the distance only on those avoids a pass over a 1 M-point
    cloud; the sample keeps the spatial distribution (and density bias) of the cloud itself.
    """
    if points.shape[0] <= 4 * n_sample:
        cand = points
    else:
        rng = np.random.default_rng([seed, 1])
        cand = points[np.sort(rng.integers(0, points.shape[0], 4 * n_sample))]
    cand = cand[np.sum((cand - pos) ** 2, axis=1) <= radius**2]
    return cand


def protrusion_flat_mask(cloud: PointCloud, pyr: PyramidImage, geom: MapGeometry, position: np.ndarray,
                         cfg: PlannerConfig) -> FlatMask:
    """Flat where the pixel's mean height is within the threshold of the RANSAC ground plane."""
    pos = np.asarray(position, float)
    if len(cloud) == 0:
        return FlatMask(np.zeros_like(pyr.valid), {"flat_fraction": 0.0, "plane_found": 0.0})
    pc = cfg.protrusion
    near = _points_near(cloud.points, pos, pc.ransac_radius_m, pc.ransac_sample_points, pc.ransac_seed)
    if pc.ransac_region == "ahead":  # the half-disk toward the goal (geom.forward: the goal direction)
        f = np.asarray(geom.forward, float)  # elementwise, not @: the mission calls no BLAS (hopsim.numerics)
        near = near[(near[:, 0] - pos[0]) * f[0] + (near[:, 1] - pos[1]) * f[1] >= 0.0]
    fit = fit_ground_plane(near, inlier_m=pc.ransac_inlier_m, iterations=pc.ransac_iterations,
                           sample_points=pc.ransac_sample_points, seed=pc.ransac_seed)
    if fit is None:
        return FlatMask(np.zeros_like(pyr.valid), {"flat_fraction": 0.0, "plane_found": 0.0})
    x, y = geom.pixel_centers_world()
    z = np.nan_to_num(pyr.height.astype(np.float64), nan=0.0)
    dist = np.abs(fit.normal[0] * x + fit.normal[1] * y + fit.normal[2] * z + fit.offset)
    flat = pyr.valid & (dist <= cfg.protrusion.threshold_m)
    tilt = float(np.degrees(np.arccos(np.clip(fit.normal[2], -1, 1))))
    info = {"flat_fraction": float(flat.mean()), "plane_found": 1.0, "plane_tilt_deg": tilt,
            "plane_inlier_fraction": fit.inliers / max(fit.sample_size, 1)}
    return FlatMask(flat, info, np.append(fit.normal, fit.offset))
