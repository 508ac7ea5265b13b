"""The terrain-generator registry and the relief helpers every generator shares.

Below ``generators`` and ``climbing`` (both import it; it imports neither), so the registry fills
from below.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import ndimage

from hopsim.registry import Registry
from hopsim.terrain.config import TerrainConfig
from hopsim.terrain.noise import fbm, smoothstep

HeightGenerator = Callable[[TerrainConfig, np.random.Generator, np.ndarray, np.ndarray], np.ndarray]

TERRAIN_GENERATORS: Registry[HeightGenerator] = Registry("terrain generator")


def edge_weight(cfg: TerrainConfig, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """1 inside, fading to 0 over the last ``edge_taper_m`` before the border (Chebyshev distance)."""
    half = cfg.size_m / 2
    if cfg.edge_taper_m <= 0:
        return np.ones_like(X)
    return 1.0 - smoothstep(half - cfg.edge_taper_m, half, np.maximum(np.abs(X), np.abs(Y)))


def roughness(cfg: TerrainConfig, rng: np.random.Generator, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Fractal small-scale relief with RMS ``roughness_m``, octaves down to ~2 grid cells."""
    cell = cfg.size_m / (cfg.resolution - 1)
    octaves = max(1, int(np.floor(np.log2(cfg.roughness_wavelength_m / (2 * cell)))) + 1)
    return cfg.roughness_m * fbm(rng, X, Y, cfg.size_m, cfg.roughness_wavelength_m / 2, octaves, gain=0.55)


def smooth(cfg: TerrainConfig, h: np.ndarray, sigma_m: float) -> np.ndarray:
    """Round creases (crater rims, plateau edges) with a Gaussian of ``sigma_m``."""
    cell = cfg.size_m / (cfg.resolution - 1)
    return ndimage.gaussian_filter(h, sigma_m / cell, mode="nearest")
