"""Ground-truth queries on a Terrain: heights, footprint normals, rock occupancy, safety maps.

``ground_height`` reproduces MuJoCo's hfield surface exactly: each grid cell (col c, row r) is split
along the diagonal from (c, r) to (c+1, r+1) into two planar triangles (measured with mj_ray).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial import ConvexHull

from hopsim.numerics import dot
from hopsim.terrain.types import Rock, Terrain

_NO_ROCK = -np.inf


def hfield_height(heights: np.ndarray, size_m: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Height of MuJoCo's triangulated hfield surface at (x, y) (clamped at the grid's edge)."""
    n = heights.shape[0]
    cell = size_m / (n - 1)
    u = np.clip((np.asarray(x, dtype=np.float64) + size_m / 2) / cell, 0.0, n - 1.0)
    v = np.clip((np.asarray(y, dtype=np.float64) + size_m / 2) / cell, 0.0, n - 1.0)
    c = np.minimum(u.astype(np.intp), n - 2)
    r = np.minimum(v.astype(np.intp), n - 2)
    fu = u - c
    fv = v - r
    flat = heights.ravel()
    i00 = r * n + c
    z00 = flat[i00]
    z10 = flat[i00 + 1]  # (c+1, r)
    z01 = flat[i00 + n]  # (c, r+1)
    z11 = flat[i00 + n + 1]
    lower = fu >= fv
    return np.where(
        lower,
        z00 + fu * (z10 - z00) + fv * (z11 - z10),
        z00 + fv * (z01 - z00) + fu * (z11 - z01),
    )


def ground_height(terrain: Terrain, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bare-ground elevation (no rocks), m, identical to the MuJoCo hfield surface."""
    return hfield_height(terrain.heights, terrain.size_m, x, y)


def _rock_planes(rock: Rock) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit face normals (M, 3) and offsets (M,) of a convex rock: inside iff n·p <= d."""
    v = rock.vertices[rock.faces]
    nrm = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-15)
    return nrm, np.einsum("ij,ij->i", nrm, v[:, 0])


class _RockIndex:
    """Per-terrain rock bounding boxes, upward face planes and xy outlines, built once per terrain."""

    def __init__(self, rocks: tuple[Rock, ...]):
        self.lo = np.array([r.vertices.min(axis=0) for r in rocks]).reshape(-1, 3)
        self.hi = np.array([r.vertices.max(axis=0) for r in rocks]).reshape(-1, 3)
        self.up: list[np.ndarray] = []  # (K, 3): z = a·x + b·y + c for each upward face
        self.outline: list[np.ndarray] = []  # (E, 3): inside the xy shadow iff a·x + b·y + c <= 0
        for r in rocks:
            nrm, d = _rock_planes(r)
            up = nrm[:, 2] > 1e-9
            nz = nrm[up, 2]
            self.up.append(np.stack([-nrm[up, 0] / nz, -nrm[up, 1] / nz, d[up] / nz], axis=1))
            self.outline.append(ConvexHull(r.vertices[:, :2]).equations)


_INDEX_CACHE: list[tuple[Terrain, _RockIndex]] = []  # small LRU; holds the terrain so ids stay valid


def _rock_index(terrain: Terrain) -> _RockIndex:
    for i, (t, idx) in enumerate(_INDEX_CACHE):
        if t is terrain:
            _INDEX_CACHE.insert(0, _INDEX_CACHE.pop(i))
            return idx
    idx = _RockIndex(terrain.rocks)
    _INDEX_CACHE.insert(0, (terrain, idx))
    del _INDEX_CACHE[2:]
    return idx


def _top_of_rock(up: np.ndarray, outline: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """z of the rock's upper surface above each (x, y); -inf outside its xy shadow.

    For a convex body the upper surface is the lower envelope of its upward-facing planes.
    """
    inside = np.all(x[:, None] * outline[None, :, 0] + y[:, None] * outline[None, :, 1] + outline[:, 2] <= 1e-12,
                    axis=1)
    top = np.min(x[:, None] * up[None, :, 0] + y[:, None] * up[None, :, 1] + up[:, 2], axis=1)
    return np.where(inside, top, _NO_ROCK)


def rock_top_height(terrain: Terrain, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Highest rock surface above each (x, y), m; -inf where no rock is there."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    shape = np.broadcast_shapes(x.shape, y.shape)
    xf = np.broadcast_to(x, shape).ravel()
    yf = np.broadcast_to(y, shape).ravel()
    out = np.full(xf.shape, _NO_ROCK)
    if not terrain.rocks or xf.size == 0:
        return out.reshape(shape)
    index = _rock_index(terrain)
    near = np.flatnonzero(
        (index.hi[:, 0] >= xf.min()) & (index.lo[:, 0] <= xf.max())
        & (index.hi[:, 1] >= yf.min()) & (index.lo[:, 1] <= yf.max())
    )
    if near.size == 0:
        return out.reshape(shape)
    order = np.argsort(xf, kind="stable")
    xs_sorted = xf[order]
    starts = np.searchsorted(xs_sorted, index.lo[near, 0], side="left")
    stops = np.searchsorted(xs_sorted, index.hi[near, 0], side="right")
    for k, a, b in zip(near, starts, stops, strict=True):
        if a == b:
            continue
        idx = order[a:b]
        idx = idx[(yf[idx] >= index.lo[k, 1]) & (yf[idx] <= index.hi[k, 1])]
        if idx.size:
            out[idx] = np.maximum(out[idx], _top_of_rock(index.up[k], index.outline[k], xf[idx], yf[idx]))
    return out.reshape(shape)


def surface_height(terrain: Terrain, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Elevation of the first surface seen from above: ground or the top of a rock, m."""
    return np.maximum(ground_height(terrain, x, y), rock_top_height(terrain, x, y))


def rock_occupancy(
    terrain: Terrain, x: np.ndarray, y: np.ndarray, min_protrusion_m: float = 1e-3
) -> np.ndarray:
    """True where a rock sticks out of the ground by more than ``min_protrusion_m`` at (x, y)."""
    return rock_top_height(terrain, x, y) > ground_height(terrain, x, y) + min_protrusion_m


def _disc_pattern(radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric sample offsets on a disc (centre + rings), so the plane fit decouples in x and y."""
    pts = [(0.0, 0.0)]
    for frac, count in ((0.5, 6), (1.0, 12)):
        ang = 2 * np.pi * np.arange(count) / count
        pts += list(zip(frac * radius * np.cos(ang), frac * radius * np.sin(ang), strict=True))
    off = np.asarray(pts)
    return off[:, 0], off[:, 1]


def ground_normal(terrain: Terrain, x: np.ndarray, y: np.ndarray, footprint_m: float) -> np.ndarray:
    """Unit upward normal (..., 3) of the least-squares plane over the footprint disc (diameter) at (x, y)."""
    return _disc_plane_normal(lambda xx, yy: ground_height(terrain, xx, yy), x, y, footprint_m)


def surface_normal(terrain: Terrain, x: np.ndarray, y: np.ndarray, footprint_m: float) -> np.ndarray:
    """As :func:`ground_normal`, over the surface the camera sees (ground or rock top): the truth a
    reconstructed cloud's normals are judged against (a rock is steep in both)."""
    return _disc_plane_normal(lambda xx, yy: surface_height(terrain, xx, yy), x, y, footprint_m)


def _disc_plane_normal(height, x: np.ndarray, y: np.ndarray, footprint_m: float) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    dx, dy = _disc_pattern(footprint_m / 2)
    z = height(x[..., None] + dx, y[..., None] + dy)
    a = dot(z, dx) / np.sum(dx * dx)  # dz/dx
    b = dot(z, dy) / np.sum(dy * dy)
    n = np.stack([-a, -b, np.ones_like(a)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


@dataclass(frozen=True)
class SafetyMap:
    """Ground-truth landing safety on a square, world-aligned grid.

    Pixel (i, j) is centred at (xs[j], ys[i]); rows run toward +y (like Terrain.heights).
    """

    safe: np.ndarray  # (n, n) bool: slope <= max_slope_deg, no rock in the footprint, inside the terrain
    xs: np.ndarray  # (n,) m, pixel-centre x
    ys: np.ndarray  # (n,) m, pixel-centre y
    slope_deg: np.ndarray  # (n, n) deg, footprint-scale slope of the bare ground
    rock: np.ndarray  # (n, n) bool: a protruding rock lies within the footprint
    height: np.ndarray  # (n, n) m, bare-ground elevation at the pixel centres
    max_slope_deg: float
    footprint_m: float


def _disc_kernel(radius_px: float) -> tuple[np.ndarray, np.ndarray]:
    k = int(np.floor(radius_px))
    j, i = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1))
    disc = (i * i + j * j) <= radius_px * radius_px + 1e-9
    return disc, j.astype(np.float64) * disc


def safety_map(
    terrain: Terrain,
    center_xy: tuple[float, float] | np.ndarray,
    half_size_m: float,
    n_px: int,
    max_slope_deg: float,
    footprint_m: float,
    max_aux_px: int = 2400,
) -> SafetyMap:
    """Ground-truth safe-landing mask around ``center_xy`` (``footprint_m`` is the pad's diameter).

    Heights are sampled on an auxiliary grid fine enough to resolve the footprint (refined by an odd
    factor when pixels are coarser than a quarter footprint, capped at ``max_aux_px`` per side); the
    footprint plane fit is then a convolution and the rock test a dilation, so the cost is a few
    vectorised passes over the grid, never a loop over pixels.
    """
    cx, cy = float(center_xy[0]), float(center_xy[1])
    px = 2.0 * half_size_m / n_px
    radius = footprint_m / 2
    f = max(1, int(np.ceil(px / (radius / 2))))
    f = min(f, max(1, max_aux_px // n_px))
    f += 1 - f % 2  # odd, so every map pixel centre is an auxiliary pixel centre
    s = px / f
    r_px = max(radius / s, 1.0)
    margin = int(np.ceil(r_px)) + 1
    k = np.arange(-margin, n_px * f + margin)
    coords_x = cx - half_size_m + (k + 0.5) * s
    coords_y = cy - half_size_m + (k + 0.5) * s
    X, Y = np.meshgrid(coords_x, coords_y)
    z = ground_height(terrain, X, Y)

    disc, wx = _disc_kernel(r_px)
    wx = wx * s / np.sum((wx * s) ** 2)  # LS slope: Σ dx·z / Σ dx²  (pattern symmetric)
    gx = cv2.filter2D(z, cv2.CV_64F, wx, borderType=cv2.BORDER_REPLICATE)
    gy = cv2.filter2D(z, cv2.CV_64F, np.ascontiguousarray(wx.T), borderType=cv2.BORDER_REPLICATE)
    occ = (rock_top_height(terrain, X, Y) > z + 1e-3).astype(np.uint8)  # = rock_occupancy, reusing z
    near_rock = cv2.dilate(occ, disc.astype(np.uint8)) > 0

    sel = margin + np.arange(n_px) * f + (f - 1) // 2
    grid = np.ix_(sel, sel)
    slope = np.degrees(np.arctan(np.hypot(gx[grid], gy[grid])))
    rock = near_rock[grid]
    xs, ys = coords_x[sel], coords_y[sel]
    lim = terrain.size_m / 2 - radius
    inside = (np.abs(xs)[None, :] <= lim) & (np.abs(ys)[:, None] <= lim)
    safe = (slope <= max_slope_deg) & ~rock & inside
    return SafetyMap(
        safe=safe, xs=xs, ys=ys, slope_deg=slope, rock=rock, height=z[grid],
        max_slope_deg=float(max_slope_deg), footprint_m=float(footprint_m),
    )
