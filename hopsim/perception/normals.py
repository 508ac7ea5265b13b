"""Voxel thinning and footprint-scale PCA normals, shared by the oracle and the dense pipeline."""

from __future__ import annotations

import numpy as np


def _linear_keys(points: np.ndarray, cell: float) -> np.ndarray:
    """One int64 per grid cell (1-D unique is ~10x faster than unique over rows).

    In place on one float copy: at 10^6 points each fresh temporary costs its page faults.
    """
    k = points / cell
    np.floor(k, out=k)
    k -= k.min(0)
    dims = (k.max(0) + 1).astype(np.int64)
    ki = k.astype(np.int64)
    return (ki[:, 0] * dims[1] + ki[:, 1]) * dims[2] + ki[:, 2]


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


# The neighbourhood: a rough ball of radius ~2.5 cells (offsets with |d|^2 <= 6), in a fixed order
# (the order the moments are summed in, so results are bit-reproducible).
_BALL_OFFSETS = tuple((dx, dy, dz) for dx in range(-2, 3) for dy in range(-2, 3) for dz in range(-2, 3)
                      if dx * dx + dy * dy + dz * dz <= 6)
_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))  # upper triangle of the second moment


def estimate_normals(points: np.ndarray, radius_m: float, up: np.ndarray | None = None) -> np.ndarray:
    """PCA normals over a ``radius_m`` neighbourhood, oriented toward ``up`` (default +z).

    The neighbourhood is approximated on a coarse grid of cell radius/2: the covariance of each
    point is the sum of the moments of the cells in a ball of ~5 cells around it, which is exact to
    the cell size and avoids a KD-tree query per point (too slow at 10^5-10^6 points on two cores).
    The moments are packed in one row per cell (count, sums, products) and a neighbour is found by a
    constant offset of the cell's linear index (the grid is padded by 2 cells), so each of the 81
    offsets costs one search and one gather.
    """
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, float)
    if len(points) == 0:
        return np.zeros((0, 3))
    keys = np.floor(points / (radius_m / 2.0)).astype(np.int64)
    lo = keys.min(0) - 2
    dims = keys.max(0) - lo + 3
    cells, inverse = np.unique(np.ravel_multi_index((keys - lo).T, dims), return_inverse=True)
    m = len(cells)
    moments = np.zeros((m + 1, 10))  # row m stays zero: the "no such cell" row
    moments[:m, 0] = np.bincount(inverse, minlength=m)
    for k in range(3):
        moments[:m, 1 + k] = np.bincount(inverse, points[:, k], m)
    for j, (a, b) in enumerate(_PAIRS):
        moments[:m, 4 + j] = np.bincount(inverse, points[:, a] * points[:, b], m)
    strides = np.array([dims[1] * dims[2], dims[2], 1])
    acc = np.zeros((m, 10))
    for offset in _BALL_OFFSETS:
        query = cells + int(np.dot(offset, strides))
        pos = np.minimum(np.searchsorted(cells, query), m - 1)
        acc += moments[np.where(cells[pos] == query, pos, m)]
    count = acc[:, 0]
    mean = acc[:, 1:4] / count[:, None]
    cov = np.empty((m, 3, 3))
    for j, (a, b) in enumerate(_PAIRS):
        cov[:, a, b] = cov[:, b, a] = acc[:, 4 + j] / count - mean[:, a] * mean[:, b]
    _, vecs = np.linalg.eigh(cov)
    cell_normals = vecs[:, :, 0]
    cell_normals *= np.where(cell_normals @ up < 0, -1.0, 1.0)[:, None]
    # Too few neighbours for a plane: up-facing would claim "flat"; mark the cell horizontal-normal (unsafe).
    cell_normals[count < 3] = np.array([1.0, 0.0, 0.0])
    return cell_normals[inverse]
