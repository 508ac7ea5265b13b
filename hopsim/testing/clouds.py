"""Synthetic camera-like clouds of analytic terrains, for the planner tests and the benchmark.

Points are drawn around a centre with a radius that is uniform in [0, radius], so the areal density
falls off as 1/r: dense near the rover, sparse far away, like a cloud from the rover's camera.
Normals come from the height function's central-difference gradient.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hopsim.perception.cloud import PointCloud

HeightFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def terrain_cloud(height: HeightFn, n_points: int, *, center: tuple[float, float] = (0.0, 0.0),
                  radius: float = 10.0, seed: int = 0, eps: float = 1e-3) -> PointCloud:
    """``n_points`` samples of the surface z = height(x, y) within ``radius`` of ``center``."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.0, radius, n_points)
    a = rng.uniform(-np.pi, np.pi, n_points)
    x, y = center[0] + r * np.cos(a), center[1] + r * np.sin(a)
    z = height(x, y)
    gx = (height(x + eps, y) - height(x - eps, y)) / (2 * eps)
    gy = (height(x, y + eps) - height(x, y - eps)) / (2 * eps)
    nrm = np.stack([-gx, -gy, np.ones_like(gx)], axis=1)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    shade = 0.35 + 0.5 * nrm[:, 2:3] ** 4  # steep = dark, so the figures show the relief
    col = np.clip(np.repeat(shade, 3, axis=1) + rng.normal(0, 0.02, (n_points, 1)), 0, 1)
    return PointCloud(np.stack([x, y, z], axis=1), nrm, col)


def flat_ground(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.zeros_like(np.asarray(x, float))


def rock(cx: float, cy: float, radius: float, base: HeightFn = flat_ground) -> HeightFn:
    """A hemispherical boulder of ``radius`` at (cx, cy) on ``base``."""

    def h(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        rho2 = (x - cx) ** 2 + (y - cy) ** 2
        return base(x, y) + np.sqrt(np.clip(radius**2 - rho2, 0.0, None))

    return h


def plateau(x0: float, x1: float, half_width: float, height_m: float, flank_m: float = 0.3) -> HeightFn:
    """A flat-topped block x in [x0, x1], |y| <= half_width, raised by ``height_m``, steep flanks."""

    def ramp(t: np.ndarray) -> np.ndarray:
        return np.clip(t / flank_m, 0.0, 1.0)

    def h(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        inside = np.minimum(np.minimum(ramp(x - x0), ramp(x1 - x)), ramp(half_width - np.abs(y)))
        return height_m * inside

    return h


def rocky_field(n_rocks: int, extent: float, seed: int, r_range: tuple[float, float] = (0.1, 0.4),
                keep_clear: float = 1.0) -> HeightFn:
    """Gently rolling ground with ``n_rocks`` hemispherical rocks (none within keep_clear of 0)."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-extent, extent, (n_rocks * 2, 2))
    xy = xy[np.hypot(xy[:, 0], xy[:, 1]) > keep_clear][:n_rocks]
    rr = rng.uniform(*r_range, len(xy))

    def h(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        x, y = np.asarray(x, float), np.asarray(y, float)
        z = 0.15 * np.sin(0.4 * x) * np.cos(0.3 * y)
        # Points sorted by x once; each rock then touches only its own x-slice (no N x rocks pass).
        order = np.argsort(x, kind="stable")
        xs = x[order]
        for (cx, cy), r in zip(xy, rr, strict=True):
            lo, hi = np.searchsorted(xs, [cx - r, cx + r])
            sel = order[lo:hi]
            sel = sel[np.abs(y[sel] - cy) < r]
            rho2 = (x[sel] - cx) ** 2 + (y[sel] - cy) ** 2
            z[sel] += np.sqrt(np.clip(r**2 - rho2, 0.0, None))
        return z

    return h
