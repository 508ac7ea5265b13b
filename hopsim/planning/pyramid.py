"""Stage 1: the variable-resolution image (paper Sec. III-A, Figs. 7 and 8).

The cloud is projected onto the horizontal plane at several resolutions; each pixel holds the mean
of every channel of the points falling in it. Coarser levels are linearly upsampled to the top
level, and every empty top-level pixel is filled from the next-coarser level that has data there.

Speed: the points are binned once, at the top level, with ``np.bincount`` (one pass per channel);
a coarser level whose side divides the top side is then an exact block-sum of the top-level sums
(floor(u / k) of an integer pixel index is the coarse index), so 1 M points are touched only once.
Upsampling is one 6-channel ``cv2.resize`` per level (SIMD; a numpy bilinear evaluated only at
the holes was 5x slower), read back only at the top-level pixels still missing.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from hopsim.perception.cloud import PointCloud
from hopsim.planning.geometry import MapGeometry

# Channel order of the accumulated sums (the count is kept separately).
CHANNELS = ("height", "n_v", "red", "green", "blue")


@dataclass
class PyramidImage:
    """The filled top level: per-pixel means, the level each pixel came from, and validity."""

    height: np.ndarray  # (n, n) float32, m, world z (NaN where no level has data)
    n_v: np.ndarray  # (n, n) float32, mean |vertical normal component| (0 where empty)
    color: np.ndarray  # (n, n, 3) float32 RGB in [0, 1]
    count: np.ndarray  # (n, n) float32, points in the source cell of the level used
    level: np.ndarray  # (n, n) int16, side of the level each pixel was taken from, 0 = no data
    valid: np.ndarray  # (n, n) bool
    levels: tuple[int, ...]  # sides, top first
    n_points_used: int  # points inside the map


def _bin(cloud: PointCloud, geom: MapGeometry, n: int) -> tuple[list[np.ndarray], np.ndarray, int]:
    """Per-channel sums and the count of the points in each pixel of an n x n grid (float64)."""
    if len(cloud) == 0:
        return [np.zeros((n, n)) for _ in CHANNELS], np.zeros((n, n)), 0
    pts = cloud.points
    f, r = geom.forward, geom.right
    px = 2.0 * geom.half_size_m / n
    # Plain column arithmetic, not a BLAS product: on a shared 2-core machine a threaded BLAS call
    # on (N, 3) @ (3, 2) was seen to stall for 100+ ms.
    x = pts[:, 0] - geom.center_xy[0]
    y = pts[:, 1] - geom.center_xy[1]
    # Shift by +1 and truncate: trunc(t + 1) == floor(t) + 1 for t >= -1. Clipping to [0, n + 1]
    # sends every point outside the map to a one-pixel border ring of an (n + 2)² grid that is
    # cropped away afterwards -- no boolean mask over the whole cloud, no floor call.
    iu = (x * (r[0] / px) + y * (r[1] / px) + (n / 2.0 + 1.0)).astype(np.int64)
    iv = (x * (-f[0] / px) + y * (-f[1] / px) + (n / 2.0 + 1.0)).astype(np.int64)
    np.clip(iu, 0, n + 1, out=iu)
    np.clip(iv, 0, n + 1, out=iv)
    iv *= n + 2
    iv += iu
    flat = iv
    m = (n + 2) * (n + 2)

    def crop(a: np.ndarray) -> np.ndarray:
        return a.reshape(n + 2, n + 2)[1:-1, 1:-1]

    cnt = crop(np.bincount(flat, minlength=m).astype(np.float64))
    # |n_z|: the sign of an estimated normal is a convention of the estimator, not geometry, so a
    # flipped normal on flat ground must still count as flat.
    weights = (pts[:, 2], np.abs(cloud.normals[:, 2]), cloud.colors[:, 0], cloud.colors[:, 1], cloud.colors[:, 2])
    sums = [crop(np.bincount(flat, weights=w, minlength=m)) for w in weights]
    return sums, cnt, int(cnt.sum())


def _block_sum(a: np.ndarray, k: int) -> np.ndarray:
    """Sum over k x k blocks (strided adds: much faster than a reshape-sum over two axes)."""
    out = None
    for i in range(k):
        for j in range(k):
            part = a[i::k, j::k]
            out = part.astype(np.float64, copy=True) if out is None else np.add(out, part, out=out)
    assert out is not None
    return out


def _bilinear_at(img: np.ndarray, rows: np.ndarray, cols: np.ndarray, n: int) -> np.ndarray:
    """(K, C) samples of a channel-last (m, m, C) image at top-level pixels (rows, cols), with the
    geometry of cv2.resize INTER_LINEAR: source (i + 0.5)·m/n - 0.5, edges replicated."""
    m = img.shape[0]
    fy = np.clip((rows + 0.5) * (m / n) - 0.5, 0.0, m - 1.0)
    fx = np.clip((cols + 0.5) * (m / n) - 0.5, 0.0, m - 1.0)
    y0, x0 = fy.astype(np.int64), fx.astype(np.int64)
    y1, x1 = np.minimum(y0 + 1, m - 1), np.minimum(x0 + 1, m - 1)
    wy, wx = (fy - y0).astype(np.float32)[:, None], (fx - x0).astype(np.float32)[:, None]
    flat = img.reshape(m * m, -1)
    top = flat[y0 * m + x0] * (1 - wx) + flat[y0 * m + x1] * wx
    bot = flat[y1 * m + x0] * (1 - wx) + flat[y1 * m + x1] * wx
    return top * (1 - wy) + bot * wy


def build_pyramid(cloud: PointCloud, geom: MapGeometry, levels: tuple[int, ...]) -> PyramidImage:
    """Variable-resolution image of ``cloud`` on ``geom`` (whose n_px must be the largest level)."""
    sides = tuple(sorted({int(s) for s in levels}, reverse=True))
    n = sides[0]
    if geom.n_px != n:
        raise ValueError(f"geometry side {geom.n_px} != top pyramid level {n}")
    top_sums, top_cnt, n_used = _bin(cloud, geom, n)

    valid = top_cnt > 0
    inv = np.divide(1.0, top_cnt, out=np.zeros_like(top_cnt), where=valid)
    means = np.empty((len(CHANNELS), n, n), np.float32)  # channel-first: contiguous writes
    for c, sm in enumerate(top_sums):
        np.multiply(sm, inv, out=means[c], casting="same_kind")
    count = top_cnt.astype(np.float32)
    level = np.where(valid, n, 0).astype(np.int16)
    missing = np.flatnonzero(~valid)

    prev, prev_side = (top_sums, top_cnt), n
    for side in sides[1:]:
        if missing.size == 0:
            break
        if prev_side % side == 0:  # exact block-sum of the finer level
            k = prev_side // side
            sums, cnt = [_block_sum(a, k) for a in prev[0]], _block_sum(prev[1], k)
        elif n % side == 0:
            k = n // side
            sums, cnt = [_block_sum(a, k) for a in top_sums], _block_sum(top_cnt, k)
        else:  # a side that divides nothing: bin the cloud again (slower fallback)
            sums, cnt, _ = _bin(cloud, geom, side)
        prev, prev_side = (sums, cnt), side
        occ = cnt > 0
        # Normalised bilinear interpolation: resize(mean·occ) / resize(occ), so an empty (black)
        # neighbour does not darken the fill as plain upsampling of a black-background image would.
        inv_l = np.divide(1.0, cnt, out=np.zeros_like(cnt), where=occ)
        img = np.empty((side, side, len(CHANNELS) + 1), np.float32)
        for c, sm in enumerate(sums):
            np.multiply(sm, inv_l, out=img[:, :, c], casting="same_kind")
        img[:, :, -1] = occ
        # Support: the coarse cell containing the top pixel's centre must hold points.
        if missing.size > n * n // 16:  # many holes: whole-image cv2.resize (SIMD), read at the holes
            cnt32 = cnt.astype(np.float32)
            cnt_miss = cv2.resize(cnt32, (n, n), interpolation=cv2.INTER_NEAREST_EXACT).ravel()[missing]
            support = cnt_miss > 0
            sel = missing[support]
            vals = cv2.resize(img, (n, n), interpolation=cv2.INTER_LINEAR).reshape(n * n, -1)[sel]
        else:  # few holes left: the same interpolation evaluated at the holes only
            rows, cols = np.divmod(missing, n)
            cr = np.minimum(((rows + 0.5) * side / n).astype(np.int64), side - 1)
            cc = np.minimum(((cols + 0.5) * side / n).astype(np.int64), side - 1)
            cnt_miss = cnt[cr, cc]
            support = cnt_miss > 0
            sel = missing[support]
            vals = _bilinear_at(img, rows[support], cols[support], n)
        if sel.size == 0:
            continue
        w = 1.0 / vals[:, -1]
        for c in range(len(CHANNELS)):
            means[c].ravel()[sel] = vals[:, c] * w
        count.ravel()[sel] = cnt_miss[support]
        level.ravel()[sel] = side
        missing = missing[~support]

    valid = np.ones(n * n, bool)
    valid[missing] = False
    valid = valid.reshape(n, n)
    height = means[0]
    height[~valid] = np.nan
    color = cv2.merge([means[2], means[3], means[4]])  # (n, n, 3), faster than a numpy transpose
    return PyramidImage(height, means[1], color, count, level, valid, sides, n_used)
