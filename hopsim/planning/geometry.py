"""The planner's image frame: a square, rover-centred, goal-up map of the horizontal plane.

Pixel convention (all planning maps): array index ``[row, col]``; continuous pixel coordinates
``(u, v) = (col, row)`` with the centre of pixel ``[r, c]`` at ``(c + 0.5, r + 0.5)``. The rover sits
at ``(n/2, n/2)``; image up (decreasing row) is the goal direction, image right is the goal
direction turned 90° clockwise (seen from above). Every level of the pyramid covers the same square
``[-half_size_m, half_size_m]²`` of that rotated frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np


@dataclass(frozen=True)
class MapGeometry:
    """Pixel <-> world mapping of the top pyramid level (also usable for any side ``n_px``)."""

    center_xy: np.ndarray  # (2,) m, rover position estimate (image centre)
    forward: np.ndarray  # (2,) unit, goal direction in the world (image up)
    half_size_m: float  # m, half the side of the covered square
    n_px: int  # side of the image, px

    @staticmethod
    def facing(position: np.ndarray, goal: np.ndarray, half_size_m: float, n_px: int) -> MapGeometry:
        """Centred on ``position`` with ``goal`` up; a goal on the rover itself means +x up."""
        c = np.asarray(position[:2], float)
        delta = np.asarray(goal[:2], float) - c
        norm = float(np.hypot(*delta))
        fwd = delta / norm if norm > 1e-9 else np.array([1.0, 0.0])
        return MapGeometry(c, fwd, float(half_size_m), int(n_px))

    @property
    def px_m(self) -> float:
        """Side of one pixel, m."""
        return 2.0 * self.half_size_m / self.n_px

    @property
    def right(self) -> np.ndarray:
        """World direction of image +u (goal direction turned clockwise)."""
        return np.array([self.forward[1], -self.forward[0]])

    @property
    def goal_heading_rad(self) -> float:
        return float(np.arctan2(self.forward[1], self.forward[0]))

    def world_to_pixel(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Continuous pixel coordinates (u = column, v = row) of world points."""
        dx = np.asarray(x, float) - self.center_xy[0]
        dy = np.asarray(y, float) - self.center_xy[1]
        r, f = self.right, self.forward
        half = self.n_px / 2.0
        u = half + (dx * r[0] + dy * r[1]) / self.px_m
        v = half - (dx * f[0] + dy * f[1]) / self.px_m
        return u, v

    def pixel_to_world(self, u: np.ndarray | float, v: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """World (x, y) of continuous pixel coordinates; a pixel's centre is (col + 0.5, row + 0.5)."""
        half = self.n_px / 2.0
        a = (np.asarray(u, float) - half) * self.px_m  # along ``right``
        b = (half - np.asarray(v, float)) * self.px_m  # along ``forward``
        r, f = self.right, self.forward
        return self.center_xy[0] + a * r[0] + b * f[0], self.center_xy[1] + a * r[1] + b * f[1]

    def pixel_centers_world(self) -> tuple[np.ndarray, np.ndarray]:
        """(n, n) world x and y of every pixel centre."""
        idx = np.arange(self.n_px) + 0.5
        return self.pixel_to_world(idx[None, :], idx[:, None])


@dataclass(frozen=True)
class PolarGrids:
    """Rover-relative grids that depend only on (n_px, half_size_m): identical for every hop."""

    dist_m: np.ndarray  # (n, n) float64, horizontal distance of each pixel centre from the rover
    bearing_rad: np.ndarray  # (n, n) float64, angle of the pixel from the goal direction, [-π, π]
    cos_goal: np.ndarray  # (n, n) float64, cosine of that angle
    px_m: float  # pixel side, m


@lru_cache(maxsize=8)
def polar_grids(n_px: int, half_size_m: float) -> PolarGrids:
    """Cached: the image is rover-centred and goal-up, so these never change between hops."""
    px = 2.0 * half_size_m / n_px
    idx = np.arange(n_px) + 0.5 - n_px / 2.0
    a = idx[None, :] * px  # right
    b = -idx[:, None] * px  # forward
    a, b = np.broadcast_arrays(a, b)
    d = np.hypot(a, b)
    bearing = np.arctan2(a, b)  # 0 straight at the goal, positive to the right
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_goal = np.where(d > 0, b / np.where(d > 0, d, 1.0), 1.0)
    for arr in (d, bearing, cos_goal):
        arr.setflags(write=False)
    return PolarGrids(d, bearing, cos_goal, px)
