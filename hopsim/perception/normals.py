"""Voxel thinning and footprint-scale PCA normals, shared by the oracle and the dense pipeline."""

from __future__ import annotations

import numpy as np

from hopsim.numerics import dot, sym3_eigh

# Fixed-radix voxel keys: 21 bits per axis around the origin (|coordinate| < 2^20 cells: 52 km at 5 cm),
# so no pass over the whole cloud for its bounds; the keys order voxels lexicographically by (x, y, z)
# exactly as a bounds-based mixed radix would.
_KEY_HALF = 1 << 20
_KEY_CHUNK = 1 << 16  # rows per chunk: the temporaries stay in cache (10^6 fresh floats cost page faults)


def _linear_keys(points: np.ndarray, cell: float) -> np.ndarray:
    """One int64 per grid cell of side ``cell`` (1-D unique is ~10x faster than unique over rows)."""
    out = np.empty(len(points), np.int64)
    for start in range(0, len(points), _KEY_CHUNK):
        k = np.floor(points[start:start + _KEY_CHUNK] / cell).astype(np.int64)
        k += _KEY_HALF
        if k.size and (k.min() < 0 or k.max() >= 2 * _KEY_HALF):
            raise ValueError(f"a point lies over {_KEY_HALF * cell:.0f} m from the origin: too far for voxel keys")
        np.left_shift(k[:, 0], 42, out=out[start:start + _KEY_CHUNK])
        out[start:start + _KEY_CHUNK] |= (k[:, 1] << 21) | k[:, 2]
    return out


def voxel_downsample(points: np.ndarray, colors: np.ndarray | None, voxel_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Average points (and colours) per voxel; deterministic and ordered by voxel key.

    ``colors=None`` (a depth-only camera): the voxels come back black, without averaging zeros.
    """
    if len(points) == 0:
        return points, np.zeros((0, 3)) if colors is None else colors
    _, inverse, counts = np.unique(_linear_keys(points, voxel_m), return_inverse=True, return_counts=True)
    out_p = np.zeros((len(counts), 3))
    out_c = np.zeros((len(counts), 3))
    for k in range(3):
        out_p[:, k] = np.bincount(inverse, points[:, k], len(counts)) / counts
        if colors is not None:
            out_c[:, k] = np.bincount(inverse, colors[:, k], len(counts)) / counts
    return out_p, out_c


# The neighbourhood: a rough ball of radius ~2.5 cells (offsets with |d|^2 <= 6), in a fixed order
# (the order the moments are summed in, so results are bit-reproducible).
_BALL_OFFSETS = tuple((dx, dy, dz) for dx in range(-2, 3) for dy in range(-2, 3) for dz in range(-2, 3)
                      if dx * dx + dy * dy + dz * dz <= 6)
# The same offsets grouped by column (dx, dy), each with its run of dz in the same order.
_BALL_COLUMNS = tuple(((dx, dy), tuple(o[2] for o in _BALL_OFFSETS if o[:2] == (dx, dy)))
                      for dx, dy in dict.fromkeys(o[:2] for o in _BALL_OFFSETS))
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
    moments = np.zeros((m, 10))
    moments[:, 0] = np.bincount(inverse, minlength=m)
    for k in range(3):
        moments[:, 1 + k] = np.bincount(inverse, points[:, k], m)
    for j, (a, b) in enumerate(_PAIRS):
        moments[:, 4 + j] = np.bincount(inverse, points[:, a] * points[:, b], m)
    strides = np.array([dims[1] * dims[2], dims[2], 1])
    acc = np.zeros((m, 10))
    padded = np.append(cells, np.iinfo(np.int64).max)  # a sentinel past the end: positions stay in range
    for (dx, dy), dzs in _BALL_COLUMNS:
        # One search per column offset: the keys q+dz of one column are consecutive integers and the
        # cells unique, so the sorted position of q+dz+1 is that of q+dz plus one where q+dz is a cell.
        query = cells + int(dx * strides[0] + dy * strides[1] + dzs[0])
        pos = np.searchsorted(cells, query)
        for j in range(len(dzs)):
            found = padded[pos] == query
            # Only the cells that have this neighbour (a surface fills ~1/3 of a ball); adding the
            # others' zero rows changed nothing, so the sums stay bit-identical.
            hit = np.flatnonzero(found)
            acc[hit] += moments[pos[hit]]
            if j + 1 < len(dzs):
                pos += found
                query += 1
    count = acc[:, 0]
    mean = acc[:, 1:4] / count[:, None]
    cov = np.empty((m, 3, 3))
    for j, (a, b) in enumerate(_PAIRS):
        cov[:, a, b] = cov[:, b, a] = acc[:, 4 + j] / count - mean[:, a] * mean[:, b]
    _, vecs = sym3_eigh(cov)
    cell_normals = vecs[:, :, 0]
    cell_normals *= np.where(dot(cell_normals, up) < 0, -1.0, 1.0)[:, None]
    # Too few neighbours for a plane: up-facing would claim "flat"; mark the cell horizontal-normal (unsafe).
    cell_normals[count < 3] = np.array([1.0, 0.0, 0.0])
    return cell_normals[inverse]
