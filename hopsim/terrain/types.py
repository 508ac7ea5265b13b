"""The terrain data shared by the world builder, the renderer and the ground-truth scorer.

Frame convention (used everywhere in hopsim): world frame, metres, z up, gravity along -z.
The height grid is square, centred on the origin, and covers [-size_m/2, size_m/2]^2.
``heights[i, j]`` is the ground elevation at x = xs[j], y = ys[i] (row index = y, increasing).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Rock:
    """One rock: a convex mesh already placed in the world frame."""

    center: np.ndarray  # (3,) m, centroid of the rock's mesh in world frame
    radius: float  # m, nominal radius of the noisy sphere it was made from
    vertices: np.ndarray  # (N, 3) m, world-frame vertices
    faces: np.ndarray  # (M, 3) int, triangles (convex hull)
    rgb: tuple[float, float, float]  # base albedo in [0, 1]


@dataclass(frozen=True)
class Terrain:
    """A generated terrain: height grid, albedo texture and rocks."""

    heights: np.ndarray  # (n, n) float64, m, absolute elevation (min may be != 0)
    size_m: float  # m, side length of the square grid
    texture: np.ndarray  # (T, T, 3) uint8 albedo; texture row 0 is the +y edge (image convention)
    rocks: tuple[Rock, ...] = field(default_factory=tuple)
    seed: int = 0
    cache_key: str = ""  # hash of (generator, parameters, seed)

    @property
    def n(self) -> int:
        return int(self.heights.shape[0])

    @property
    def cell_m(self) -> float:
        return self.size_m / (self.n - 1)

    @property
    def coords(self) -> np.ndarray:
        """(n,) grid coordinates along x (and y), m."""
        return np.linspace(-self.size_m / 2, self.size_m / 2, self.n)
