"""Seeded noise primitives: coordinate-based value noise for heights, grid fBm for textures.

Every function takes its own ``numpy.random.Generator`` and draws a fixed number of values, so the
output is bit-for-bit reproducible for a given seed.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy import ndimage

# Named random streams: each purpose gets its own SeedSequence child so one never shifts another.
STREAM_HEIGHTS = 1
STREAM_ROCKS = 2
STREAM_TEXTURE = 3
STREAM_ROCK_TEXTURE = 4


def stream(seed: int, stream_id: int) -> np.random.Generator:
    """The random generator for one purpose (heights, rocks, texture...) of a terrain seed."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(stream_id)]))


class ValueNoise:
    """Smooth random field defined on world coordinates (cubic B-spline through a random lattice).

    The lattice covers ``[-extent/2 - pad, extent/2 + pad]``; ``shift`` moves the sampling window
    inside it so callers can try several phases of the same field.
    """

    def __init__(self, rng: np.random.Generator, spacing_m: float, extent_m: float, pad_m: float = 0.0):
        self.spacing = float(spacing_m)
        self.origin = -extent_m / 2 - pad_m - 2 * spacing_m
        n = int(np.ceil((extent_m + 2 * pad_m) / spacing_m)) + 5
        # Prefilter once so each evaluation is a plain order-3 spline lookup.
        self.coeffs = ndimage.spline_filter(rng.standard_normal((n, n)), order=3, mode="mirror")

    def __call__(self, x: np.ndarray, y: np.ndarray, shift: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        u = (np.asarray(x, dtype=np.float64) + shift[0] - self.origin) / self.spacing
        v = (np.asarray(y, dtype=np.float64) + shift[1] - self.origin) / self.spacing
        pts = np.stack([v.ravel(), u.ravel()])
        out = ndimage.map_coordinates(self.coeffs, pts, order=3, mode="mirror", prefilter=False)
        return out.reshape(np.shape(x))


def fbm(
    rng: np.random.Generator,
    x: np.ndarray,
    y: np.ndarray,
    extent_m: float,
    base_spacing_m: float,
    octaves: int,
    gain: float = 0.5,
) -> np.ndarray:
    """Fractal value noise (spacing halves, amplitude × ``gain`` per octave), unit RMS on the grid."""
    total = np.zeros(np.shape(x))
    amp = 1.0
    for k in range(octaves):
        total += amp * ValueNoise(rng, base_spacing_m / 2**k, extent_m)(x, y)
        amp *= gain
    rms = float(np.sqrt(np.mean(total**2)))
    return total / rms if rms > 0 else total


def grid_fbm(
    rng: np.random.Generator, n: int, base_cells: int, octaves: int, gain: float = 0.5
) -> np.ndarray:
    """(n, n) float32 fractal noise for images: random lattices resized (bicubic) to ``n``, ~unit RMS.

    Octave k has ``base_cells * 2**k`` lattice cells across; octaves finer than the pixel grid are
    skipped. Uses cv2.resize, which is ~100× faster than spline lookups at texture resolution.
    """
    total = np.zeros((n, n), np.float32)
    amp = 1.0
    norm = 0.0
    for k in range(octaves):
        cells = base_cells * 2**k
        if cells > n:
            break
        lattice = rng.standard_normal((cells + 1, cells + 1), dtype=np.float32)
        layer = lattice[:n, :n] if cells == n else cv2.resize(lattice, (n, n), interpolation=cv2.INTER_CUBIC)
        total += amp * layer
        norm += amp**2
        amp *= gain
    return total / np.float32(np.sqrt(norm))


def smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    """Hermite ramp from 0 (x <= e0) to 1 (x >= e1)."""
    t = np.clip((np.asarray(x, dtype=np.float64) - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)
