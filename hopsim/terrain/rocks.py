"""Rock field: exponential size-frequency law, noisy-sphere convex hulls, random pose, partial burial."""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np
import trimesh
from scipy.spatial import ConvexHull

from hopsim.numerics import dot, matmul, norm, norms
from hopsim.terrain.config import RockConfig
from hopsim.terrain.types import Rock

HeightFn = Callable[[np.ndarray, np.ndarray], np.ndarray]

_N_BUMPS = 6  # smooth radial bumps per rock; fixed so every rock draws the same number of values


def sample_radii(rng: np.random.Generator, n: int, cfg: RockConfig) -> np.ndarray:
    """Radii from the exponential law (mean ``mean_radius_m``) restricted to [min, max] (inverse CDF)."""
    lo, hi, mu = cfg.min_radius_m, max(cfg.max_radius_m, cfg.min_radius_m), cfg.mean_radius_m
    span = 1.0 - np.exp(-(hi - lo) / mu)
    return lo - mu * np.log1p(-rng.random(n) * span)


def expected_mean_radius(cfg: RockConfig) -> float:
    """Mean of the truncated exponential that :func:`sample_radii` draws from."""
    lo, hi, mu = cfg.min_radius_m, max(cfg.max_radius_m, cfg.min_radius_m), cfg.mean_radius_m
    w = hi - lo
    if w <= 0:
        return lo
    e = np.exp(-w / mu)
    return float(lo + mu - w * e / (1.0 - e))


@lru_cache(maxsize=1)
def _unit_sphere() -> np.ndarray:
    """The vertices of trimesh's 2-fold subdivided icosphere, pushed out to radius 1 by fixed-order sums.

    ``trimesh.creation.icosphere`` normalises with ``np.dot`` (BLAS), so its vertices differed in the
    last bit between OpenBLAS kernels; the topology (integers) and the midpoints (means) are exact."""
    ico = trimesh.creation.icosahedron()
    vertices, faces = np.asarray(ico.vertices, np.float64), np.asarray(ico.faces)
    for _ in range(2):
        vertices, faces = trimesh.remesh.subdivide(vertices, faces)
        scalar = norms(vertices)
        vertices = vertices + vertices / scalar[:, None] * (1.0 - scalar)[:, None]
    return vertices


def _convex_hull(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, outward-wound triangles) of the convex hull of points (N, 3).

    Qhull (scipy) gives the facets and their outward planes; each triangle is wound so that its normal
    points along its plane's (trimesh's ``convex_hull`` did the same through BLAS products)."""
    hull = ConvexHull(points)
    tri = hull.simplices.copy()
    p = points[tri]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    flip = dot(normal, hull.equations[:, :3]) < 0.0
    tri[flip] = tri[flip][:, ::-1]
    used, faces = np.unique(tri, return_inverse=True)
    return np.array(points[used], dtype=np.float64), faces.reshape(-1, 3).astype(np.int64)


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _rock_shape(rng: np.random.Generator, radius: float, cfg: RockConfig) -> np.ndarray:
    """Local vertices (centred near 0) of a noisy, flattened, randomly rotated sphere."""
    dirs = _unit_sphere()
    centres = rng.standard_normal((_N_BUMPS, 3))
    centres /= norms(centres)[:, None]
    weights = rng.uniform(-1.0, 1.0, _N_BUMPS)
    widths = rng.uniform(0.3, 0.8, _N_BUMPS)
    bumps = matmul(np.exp((matmul(dirs, centres.T) - 1.0) / widths**2), weights)
    bumps /= max(float(np.max(np.abs(bumps))), 1e-9)
    jitter = rng.uniform(-0.25, 0.25, len(dirs))  # facet-scale angularity
    r = radius * (1.0 + cfg.roughness * (bumps + jitter) / 1.25)
    axes = np.array([1.0, *(1.0 - cfg.flattening * rng.random(2))])
    pts = dirs * r[:, None] * axes
    return matmul(pts, _quat_matrix(rng.standard_normal(4)).T)


def _rock_rgb(rng: np.random.Generator) -> tuple[float, float, float]:
    grey = rng.uniform(0.22, 0.75)
    warm = rng.uniform(-0.3, 1.0)  # neutral greys to browns, never blue
    rgb = grey * (1.0 + 0.10 * warm * np.array([1.0, 0.1, -1.0])) + rng.normal(0, 0.02, 3)
    r, g, b = np.clip(rgb, 0.03, 0.97)
    return float(r), float(g), float(b)


def make_rocks(cfg: RockConfig, size_m: float, rng: np.random.Generator, ground: HeightFn) -> tuple[Rock, ...]:
    """Scatter rocks uniformly over the terrain (Poisson count) and bury each in the ground.

    Each rock is lowered until its vertex deepest relative to the local ground sits
    ``burial_fraction · radius`` below it (capped so the top still protrudes).
    """
    half = size_m / 2 - cfg.max_radius_m  # keep rocks off the hfield's edge
    count = int(rng.poisson(cfg.density * (2 * half) ** 2)) if half > 0 else 0
    xy = rng.uniform(-half, half, (count, 2))
    radii = sample_radii(rng, count, cfg)
    rocks: list[Rock] = []
    for i in range(count):
        local = _rock_shape(rng, float(radii[i]), cfg)
        rgb = _rock_rgb(rng)
        horizontal = float(np.max(np.hypot(local[:, 0], local[:, 1])))
        if np.hypot(*xy[i]) < cfg.start_clear_radius_m + horizontal:
            continue
        verts, hull_faces = _convex_hull(local)
        verts[:, :2] += xy[i]
        g = ground(verts[:, 0], verts[:, 1])
        rel = verts[:, 2] - g
        extent = float(np.ptp(local[:, 2]))
        depth = min(cfg.burial_fraction * radii[i], 0.7 * extent)
        verts[:, 2] += -depth - float(np.min(rel))
        tri = trimesh.Trimesh(verts, hull_faces, process=False)
        rocks.append(
            Rock(
                center=np.asarray(tri.centroid, dtype=np.float64),
                radius=float(radii[i]),
                vertices=verts,
                faces=hull_faces.astype(np.int32),
                rgb=rgb,
            )
        )
    return tuple(rocks)
