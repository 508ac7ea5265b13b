"""Rock field: exponential size-frequency law, noisy-sphere convex hulls, random pose, partial burial."""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np
import trimesh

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
    return np.asarray(trimesh.creation.icosphere(subdivisions=2).vertices, dtype=np.float64)


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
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
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    weights = rng.uniform(-1.0, 1.0, _N_BUMPS)
    widths = rng.uniform(0.3, 0.8, _N_BUMPS)
    bumps = np.exp((dirs @ centres.T - 1.0) / widths**2) @ weights
    bumps /= max(float(np.max(np.abs(bumps))), 1e-9)
    jitter = rng.uniform(-0.25, 0.25, len(dirs))  # facet-scale angularity
    r = radius * (1.0 + cfg.roughness * (bumps + jitter) / 1.25)
    axes = np.array([1.0, *(1.0 - cfg.flattening * rng.random(2))])
    pts = dirs * r[:, None] * axes
    return pts @ _quat_matrix(rng.standard_normal(4)).T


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
        hull = trimesh.convex.convex_hull(local)
        verts = np.asarray(hull.vertices, dtype=np.float64)
        verts[:, :2] += xy[i]
        g = ground(verts[:, 0], verts[:, 1])
        rel = verts[:, 2] - g
        extent = float(np.ptp(local[:, 2]))
        depth = min(cfg.burial_fraction * radii[i], 0.7 * extent)
        verts[:, 2] += -depth - float(np.min(rel))
        tri = trimesh.Trimesh(verts, np.asarray(hull.faces), process=False)
        rocks.append(
            Rock(
                center=np.asarray(tri.centroid, dtype=np.float64),
                radius=float(radii[i]),
                vertices=verts,
                faces=np.asarray(hull.faces, dtype=np.int32),
                rgb=rgb,
            )
        )
    return tuple(rocks)
