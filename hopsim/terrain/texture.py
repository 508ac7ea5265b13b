"""Procedural albedo textures: regolith for the height field, a grain texture for rocks.

The albedo carries structure at every scale from metres down to single texels (fBm, pebbles,
speckles) so feature detectors find texture wherever the camera looks; no lighting is baked in.
"""

from __future__ import annotations

import cv2
import numpy as np

from hopsim.terrain.noise import grid_fbm

_REGOLITH_RGB = np.array([0.56, 0.53, 0.49], np.float32)
W_GRIT, W_GRAVEL, W_STONES, W_PATCH, W_CLOD = 0.14, 0.22, 0.20, 0.20, 0.18
_WARM = np.array([1.0, 0.15, -0.9], np.float32)  # hue axis: reddish-brown <-> bluish-grey


def _upsample(img: np.ndarray, n: int) -> np.ndarray:
    return img if img.shape[0] == n else cv2.resize(img, (n, n), interpolation=cv2.INTER_CUBIC)


def _blobs(rng: np.random.Generator, n: int, density: float, sigma_px: float) -> np.ndarray:
    """Sparse ±1 impulses blurred into round blobs of ~``sigma_px``, peak amplitude ~±1, hard-edged."""
    count = int(density * n * n)
    img = np.zeros((n, n), np.float32)
    idx = rng.integers(0, n * n, count)
    img.ravel()[idx] = rng.choice(np.array([-1.0, 1.0], np.float32), count) * rng.uniform(0.4, 1.0, count).astype(
        np.float32
    )
    k = int(np.ceil(3 * sigma_px)) * 2 + 1
    img = cv2.GaussianBlur(img, (k, k), sigma_px) * np.float32(2 * np.pi * sigma_px**2)
    return np.tanh(np.float32(2.5) * img)  # flat-topped pebbles with crisp rims


def _gravel(white: np.ndarray, sigma_px: float, sharpness: float) -> np.ndarray:
    """Band-limited noise pushed through tanh: crisp-edged patches ~``sigma_px`` across, in ±1."""
    k = int(np.ceil(3 * sigma_px)) * 2 + 1
    g = cv2.GaussianBlur(white, (k, k), sigma_px)
    g *= np.float32(sharpness / max(float(np.std(g[::8, ::8])), 1e-6))
    return np.tanh(g)


def ground_texture(
    heights: np.ndarray, size_m: float, n_px: int, contrast: float, rng: np.random.Generator
) -> np.ndarray:
    """(n_px, n_px, 3) uint8 regolith albedo; row 0 is the +y edge (image convention)."""
    n = n_px
    low = min(n, 512)  # metre-scale fields are built coarse and upsampled once (saves ~0.3 s)
    large = _upsample(grid_fbm(rng, low, base_cells=max(2, int(size_m / 15)), octaves=4, gain=0.6), n)
    hue = _upsample(grid_fbm(rng, low, base_cells=max(2, int(size_m / 6)), octaves=3, gain=0.5), n)
    mottle = grid_fbm(rng, n, base_cells=max(4, n // 64), octaves=4, gain=0.7)
    white = rng.standard_normal((n, n), dtype=np.float32)
    grit = _gravel(white, 1.0, 1.5)
    gravel = _gravel(white, 2.5, 2.5)
    stones = _gravel(rng.standard_normal((n, n), dtype=np.float32), 6.0, 3.0)
    pebbles = _blobs(rng, n, 0.0015, 1.5)
    patches = _gravel(cv2.resize(rng.standard_normal((n // 4, n // 4), dtype=np.float32), (n, n)), 4.0, 2.0)
    clods = _upsample(_gravel(rng.standard_normal((n // 16, n // 16), dtype=np.float32), 1.5, 2.0), n)

    # Steeper ground is a little brighter (fresher material): albedo, not shading.
    gy, gx = np.gradient(heights, size_m / (heights.shape[0] - 1))
    slope = np.hypot(gx, gy).astype(np.float32)
    slope = cv2.resize(slope, (n, n), interpolation=cv2.INTER_LINEAR)[::-1]

    c = np.float32(contrast)
    # In-place float32 passes: the full-size temporaries dominate the cost at 4096².
    lum = large
    lum *= 0.10 * c
    lum += (0.20 * c) * mottle
    lum += (W_GRIT * c) * grit
    lum += (W_GRAVEL * c) * gravel
    lum += (W_STONES * c) * stones
    lum += (0.25 * c) * pebbles
    lum += (W_PATCH * c) * patches
    lum += (W_CLOD * c) * clods
    lum += 0.08 * np.tanh(slope)
    lum += 1.0
    np.maximum(lum, 0.0, out=lum)
    hue *= 0.035 * c
    out = np.empty((n, n, 3), np.uint8)
    for k in range(3):
        chan = hue * _WARM[k]
        chan += _REGOLITH_RGB[k]
        chan *= lum
        out[..., k] = cv2.convertScaleAbs(chan, alpha=255.0)  # saturating round to uint8
    return out


def rock_texture(n_px: int, rng: np.random.Generator) -> np.ndarray:
    """(n_px, n_px, 3) uint8 grey grain texture; rock materials tint it with their own colour."""
    n = n_px
    grain = grid_fbm(rng, n, base_cells=4, octaves=7, gain=0.7)
    spots = 0.7 * _blobs(rng, n, 0.004, 1.0) + 0.8 * _blobs(rng, n, 0.001, 2.5)
    lum = np.clip(0.78 + 0.12 * grain + 0.15 * spots, 0.3, 1.0)
    return np.repeat((lum * 255.0 + 0.5).astype(np.uint8)[..., None], 3, axis=2)
