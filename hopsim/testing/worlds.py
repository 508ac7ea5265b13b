"""Hand-made terrains for tests and benchmarks: flat, tilted, stepped ground and a single rock."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from hopsim.terrain.types import Rock, Terrain

_TEXTURE = np.full((16, 16, 3), 128, np.uint8)


def plane_terrain(size_m: float = 30.0, n: int = 121, slope_deg: float = 0.0, z0: float = 0.0) -> Terrain:
    """Plane z = z0 + tan(slope)·x (rising towards +x)."""
    xs = np.linspace(-size_m / 2, size_m / 2, n)
    X, _ = np.meshgrid(xs, xs)
    return Terrain(heights=z0 + np.tan(np.deg2rad(slope_deg)) * X, size_m=size_m, texture=_TEXTURE)


def step_terrain(step_x_m: float, step_m: float, size_m: float = 30.0, n: int = 301) -> Terrain:
    """Flat ground at 0 for x < step_x_m and at ``step_m`` beyond (a raised or lowered block)."""
    xs = np.linspace(-size_m / 2, size_m / 2, n)
    X, _ = np.meshgrid(xs, xs)
    return Terrain(heights=np.where(step_x_m <= X, step_m, 0.0), size_m=size_m, texture=_TEXTURE)


def make_rock(center_xy: tuple[float, float], radius: float, ground_z: float = 0.0, n: int = 80) -> Rock:
    """A convex, roughly spherical rock resting half-buried at ``center_xy`` (deterministic)."""
    rng = np.random.default_rng(1)
    p = rng.normal(size=(n, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    center = np.array([center_xy[0], center_xy[1], ground_z])
    verts = center + radius * p
    hull = ConvexHull(verts)
    return Rock(center=verts[hull.vertices].mean(axis=0), radius=radius, vertices=verts, faces=hull.simplices,
                rgb=(0.5, 0.45, 0.4))


def with_rocks(terrain: Terrain, rocks: list[Rock]) -> Terrain:
    return Terrain(heights=terrain.heights, size_m=terrain.size_m, texture=terrain.texture, rocks=tuple(rocks))
