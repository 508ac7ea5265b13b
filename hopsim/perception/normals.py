"""Voxel thinning and footprint-scale PCA normals, shared by the oracle and the dense pipeline."""

from __future__ import annotations

import numpy as np


def _linear_keys(points: np.ndarray, cell: float) -> np.ndarray:
    """One int64 per grid cell (1-D unique is ~10x faster than unique over rows)."""
    keys = np.floor(points / cell).astype(np.int64)
    keys -= keys.min(0)
    dims = keys.max(0) + 1
    return np.ravel_multi_index(keys.T, dims)


def voxel_downsample(points: np.ndarray, colors: np.ndarray, voxel_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Average points (and colours) per voxel; deterministic and ordered by voxel key."""
    if len(points) == 0:
        return points, colors
    _, inverse, counts = np.unique(_linear_keys(points, voxel_m), return_inverse=True, return_counts=True)
    out_p = np.zeros((len(counts), 3))
    out_c = np.zeros((len(counts), 3))
    for k in range(3):
        out_p[:, k] = np.bincount(inverse, points[:, k], len(counts)) / counts
        out_c[:, k] = np.bincount(inverse, colors[:, k], len(counts)) / counts
    return out_p, out_c


def estimate_normals(points: np.ndarray, radius_m: float, up: np.ndarray | None = None) -> np.ndarray:
    """PCA normals over a ``radius_m`` neighbourhood, oriented toward ``up`` (default +z).

    The neighbourhood is approximated on a coarse grid of cell radius/2: the covariance of each
    point is the sum of the moments of the 5x5x5 cells around it, which is exact to the cell size
    and avoids a KD-tree query per point (too slow at 10^5-10^6 points on two cores).
    """
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, float)
    n = len(points)
    if n == 0:
        return np.zeros((0, 3))
    cell = radius_m / 2.0
    keys = np.floor(points / cell).astype(np.int64)
    uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    m = len(uniq)
    # Per-cell moments: count, sum, sum of outer products.
    cnt = np.bincount(inverse, minlength=m).astype(float)
    s1 = np.stack([np.bincount(inverse, points[:, k], m) for k in range(3)], 1)
    s2 = np.zeros((m, 3, 3))
    for a in range(3):
        for b in range(a, 3):
            s2[:, a, b] = s2[:, b, a] = np.bincount(inverse, points[:, a] * points[:, b], m)
    # Sum the moments over each cell's 5x5x5 neighbourhood via a hashed lookup.
    lo = uniq.min(0) - 2
    dims = uniq.max(0) - lo + 3
    lin = np.ravel_multi_index((uniq - lo).T, dims)
    order = np.argsort(lin)
    lin_sorted = lin[order]
    acc_c = np.zeros(m)
    acc_s1 = np.zeros((m, 3))
    acc_s2 = np.zeros((m, 3, 3))
    rng = range(-2, 3)
    for dx in rng:
        for dy in rng:
            for dz in rng:
                if dx * dx + dy * dy + dz * dz > 6:  # keep a rough ball of radius ~ 2.5 cells
                    continue
                nb = np.ravel_multi_index((uniq - lo + np.array([dx, dy, dz])).T, dims)
                pos = np.searchsorted(lin_sorted, nb)
                pos = np.minimum(pos, m - 1)
                hit = lin_sorted[pos] == nb
                src = order[pos[hit]]
                acc_c[hit] += cnt[src]
                acc_s1[hit] += s1[src]
                acc_s2[hit] += s2[src]
    mean = acc_s1 / acc_c[:, None]
    cov = acc_s2 / acc_c[:, None, None] - mean[:, :, None] * mean[:, None, :]
    _, vecs = np.linalg.eigh(cov)
    cell_normals = vecs[:, :, 0]
    cell_normals *= np.where(cell_normals @ up < 0, -1.0, 1.0)[:, None]
    # Too few neighbours for a plane: fall back to "unknown" = up-facing is wrong; mark as horizontal.
    few = acc_c < 3
    cell_normals[few] = np.array([1.0, 0.0, 0.0])
    return cell_normals[inverse]
