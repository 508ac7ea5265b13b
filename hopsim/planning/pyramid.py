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

# Accumulated channels (the point count is always kept). Planning needs only the geometry ones;
# colour is for the figures and is built on demand by a second pass with COLOR_CHANNELS -- the
# counts, hence the validity and level maps, are identical in both passes.
GEOMETRY_CHANNELS = ("height", "n_v")
COLOR_CHANNELS = ("red", "green", "blue")
CHANNELS = GEOMETRY_CHANNELS + COLOR_CHANNELS


@dataclass
class PyramidImage:
    """The filled top level: per-pixel means, the level each pixel came from, and validity."""

    channels: dict[str, np.ndarray]  # name -> (n, n) float32 mean (0 where no level has data)
    count: np.ndarray  # (n, n) float32, points in the source cell of the level used
    level: np.ndarray  # (n, n) int16, side of the level each pixel was taken from, 0 = no data
    valid: np.ndarray  # (n, n) bool
    levels: tuple[int, ...]  # sides, top first
    n_points_used: int  # points inside the map

    @property
    def height(self) -> np.ndarray:
        """(n, n) float32, m, mean world z; NaN where no level has data."""
        return self.channels["height"]

    @property
    def n_v(self) -> np.ndarray:
        """(n, n) float32, mean |vertical normal component| (0 where empty)."""
        return self.channels["n_v"]

    @property
    def color(self) -> np.ndarray | None:
        """(n, n, 3) float32 RGB in [0, 1], if the colour channels were accumulated."""
        if not all(c in self.channels for c in COLOR_CHANNELS):
            return None
        return cv2.merge([self.channels[c] for c in COLOR_CHANNELS])


def _weights(cloud: PointCloud, name: str) -> np.ndarray:
    if name == "height":
        return cloud.points[:, 2]
    if name == "n_v":
        # |n_z|: the sign of an estimated normal is a convention of the estimator, not geometry, so
        # a flipped normal on flat ground must still count as flat.
        return np.abs(cloud.normals[:, 2])
    return cloud.colors[:, COLOR_CHANNELS.index(name)]


def _bin(cloud: PointCloud, geom: MapGeometry, n: int,
         channels: tuple[str, ...]) -> tuple[list[np.ndarray], np.ndarray, int]:
    """Per-channel sums and the count of the points in each pixel of an n x n grid (float64)."""
    if len(cloud) == 0:
        return [np.zeros((n, n)) for _ in channels], np.zeros((n, n)), 0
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
    sums = [crop(np.bincount(flat, weights=_weights(cloud, c), minlength=m)) for c in channels]
    return sums, cnt, int(cnt.sum())


def _block_sum(a: np.ndarray, k: int) -> np.ndarray:
    """Sum over k x k blocks (strided adds: much faster than a reshape-sum over two axes)."""
    if k == 2:  # OpenCV's SIMD 2x area averaging, times 4 (exact up to float rounding)
        out = cv2.resize(a, (a.shape[1] // 2, a.shape[0] // 2), interpolation=cv2.INTER_AREA)
        out *= 4.0
        return out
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


def _fill_values(sums: list[np.ndarray], cnt: np.ndarray, missing: np.ndarray, n: int,
                 side: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A coarser level's values at the top level's holes: (filled holes, their interpolated channel
    means and occupancy (last column), the coarse counts at every hole, which holes have support)."""
    nc = len(sums)
    occ = cnt > 0
    # Normalised bilinear interpolation: resize(mean·occ) / resize(occ), so an empty (black)
    # neighbour does not darken the fill as plain upsampling of a black-background image would.
    inv_l = 1.0 / np.maximum(cnt, 1.0)
    img = np.empty((side, side, nc + 1), np.float32)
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
    return sel, vals, cnt_miss, support


def build_pyramid(cloud: PointCloud, geom: MapGeometry, levels: tuple[int, ...],
                  channels: tuple[str, ...] = CHANNELS) -> PyramidImage:
    """Variable-resolution image of ``cloud`` on ``geom`` (whose n_px must be the largest level)."""
    channels = tuple(channels)
    nc = len(channels)
    sides = tuple(sorted({int(s) for s in levels}, reverse=True))
    n = sides[0]
    if geom.n_px != n:
        raise ValueError(f"geometry side {geom.n_px} != top pyramid level {n}")
    top_sums, top_cnt, n_used = _bin(cloud, geom, n, channels)

    valid = top_cnt > 0
    inv = 1.0 / np.maximum(top_cnt, 1.0)  # empty pixels have zero sums, hence zero means
    means = np.empty((nc, n, n), np.float32)  # channel-first: contiguous writes
    for c, sm in enumerate(top_sums):
        np.multiply(sm, inv, out=means[c], casting="same_kind")
    count = top_cnt.astype(np.float32)
    level = valid.astype(np.int16)
    level *= n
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
            sums, cnt, _ = _bin(cloud, geom, side, channels)
        prev, prev_side = (sums, cnt), side
        sel, vals, cnt_miss, support = _fill_values(sums, cnt, missing, n, side)
        if sel.size == 0:
            continue
        w = 1.0 / vals[:, -1]
        for c in range(nc):
            means[c].ravel()[sel] = vals[:, c] * w
        count.ravel()[sel] = cnt_miss[support]
        level.ravel()[sel] = side
        missing = missing[~support]

    valid = np.ones(n * n, bool)
    valid[missing] = False
    valid = valid.reshape(n, n)
    out = {c: means[i] for i, c in enumerate(channels)}
    if "height" in out:
        out["height"][~valid] = np.nan
    return PyramidImage(out, count, level, valid, sides, n_used)
