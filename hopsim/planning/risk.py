"""Stage 3b: the hop-risk map (planner.risk): the expected probability that a hop aimed at a pixel fails.

The paper's rule is binary: a pixel is a target when its k-σ error ellipse covers no unsafe pixel.
Every such target is treated as equally safe, yet the dispersion runs show most failed hops touched
down inside the ellipse: on ground the normal map called flat (slope under α) the rover still tips,
and the 10 % of touchdowns outside a 90 % ellipse, and the bounce after touchdown, reach ground the
ellipse never looked at. The risk map replaces "clear or not" by a probability:

  risk(target) = Σ_x P(rest at x | target) · p_fail(x)

* p_fail(x), per pixel: the tipping probability at the map's slope there, from the simulator-measured
  landing model (:meth:`hopsim.physics.bounce.BounceModel.tip_probability`, ~0.1 % at 8°, ~4 % at 16°,
  ~20 % at 20°) on ground the planner's own flat mask passes; 1 on ground it marks unsafe (rock, slope
  over α, drop) and on ground no flight has seen (unknown is unsafe, as in the safe mask), except a
  gap of a few pixels between the points of a sparse map, which takes the worst value around it.
* P(rest at x | target): the touchdown Gaussian (Eqs. 2-3, 1 σ, at the candidate's own axes)
  widened by the bounce spread and moved by the mean bounce along range (the same model), as an
  isotropic Gaussian of the two axes' RMS. Isotropy is the simplification: the along-range axis is the
  longer one, so ground beside the target is weighted a little too much, ground beyond it too little.

Cost: the field is averaged over ``block_px`` blocks, blurred once per width on a geometric ladder
(``level_ratio``; separable, scipy's compiled correlation, the same bits on every machine) and sampled
at each safe candidate's rest centre (only a safe pixel can be a target).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from scipy import ndimage

from hopsim.numerics import cos, exp, log
from hopsim.physics.bounce import BounceModel
from hopsim.planning.config import PlannerConfig
from hopsim.planning.ellipse import EllipseField

MIN_SIGMA_M = 0.02  # the ladder of rest-distribution widths starts here (every width is at least Δs)
GAUSS_HALF_WIDTH_SIGMA = 3.0  # the blur kernel is cut at ±3 σ (0.3 % of the mass left out, renormalised)


@dataclass
class HopRisk:
    """The per-pixel failure field and the expected failure of a hop aimed at each candidate."""

    pixel: np.ndarray  # (n, n) float32: P(failure | the rover comes to rest there)
    idx: np.ndarray  # (K,) flat indices of the pixels evaluated (candidates of the EllipseField)
    hop: np.ndarray  # (K,) float64, expected failure of a hop aimed at each

    def at(self, flat_index: int) -> float:
        """The hop risk of one pixel (row-major flat index); 1 where it was not evaluated."""
        i = int(np.searchsorted(self.idx, flat_index))
        return float(self.hop[i]) if i < self.idx.size and self.idx[i] == flat_index else 1.0

    def full(self) -> np.ndarray:
        """The hop risk as an image, NaN off the evaluated pixels."""
        out = np.full(self.pixel.size, np.nan)
        out[self.idx] = self.hop
        return out.reshape(self.pixel.shape)


# 0.05° steps: slope <-> n_v by interpolation (np.arccos is dispatched by processor, its last bit differs
# with AVX2 or AVX-512, and the hop risk goes into the record: docs/determinism.md)
SLOPE_KNOTS_DEG = np.linspace(0.0, 90.0, 1801)

@lru_cache(maxsize=1)
def _n_v_knots() -> np.ndarray:
    """n_v = cos(slope) at SLOPE_KNOTS_DEG, ascending (so the slope knots descend)."""
    return cos(SLOPE_KNOTS_DEG[::-1] * (np.pi / 180.0))


def slope_deg(n_v: np.ndarray) -> np.ndarray:
    """Ground slope from the map's vertical normal component (no data: level), float64 degrees,
    interpolated on SLOPE_KNOTS_DEG (within 0.01° of arccos above 1°)."""
    x = np.clip(np.nan_to_num(np.asarray(n_v, np.float64), nan=1.0), 0.0, 1.0)
    return np.interp(x, _n_v_knots(), SLOPE_KNOTS_DEG[::-1])


def pixel_failure(flat: np.ndarray, valid: np.ndarray, n_v: np.ndarray, model: BounceModel,
                  hole_px: int = 1, hazard: float = 1.0, smooth_px: int = 1) -> np.ndarray:
    """P(failure) of coming to rest on each pixel: tipping by slope where flat, ``hazard`` where the flat
    mask marks it unsafe (planner.risk.hazard_pixel_risk), 1 where no flight has seen it.

    The law is evaluated at the slope knots and interpolated linearly in n_v (np.interp), which is ~10
    times cheaper than arccos and exp at every pixel of the map."""
    x = np.clip(np.nan_to_num(n_v.astype(np.float64), nan=1.0), 0.0, 1.0)
    if smooth_px > 1:  # the mean n_v over the square (no data counts as level there: it is 1 or 0 anyway)
        x = ndimage.uniform_filter(x, smooth_px, mode="nearest")
    p = np.interp(x, _n_v_knots(), model.tip_probability(SLOPE_KNOTS_DEG[::-1]))
    p = np.where(flat & valid, p, np.where(valid, hazard, 1.0)).astype(np.float32)
    # A gap of one cell of the coarsest pyramid level between the points of a sparse map (~3 % of those
    # cells are empty where a camera-like cloud is thin) is sampling, not unknown ground: a hole the
    # closing of the valid mask by ``hole_px`` fills takes the worst value around it (beside a rock: a rock)
    if hole_px <= 1:
        return p
    kernel = np.ones((hole_px, hole_px), np.uint8)
    holes = cv2.morphologyEx(valid.astype(np.uint8), cv2.MORPH_CLOSE, kernel).astype(bool) & ~valid
    if holes.any():
        worst = cv2.dilate(np.where(valid, p, np.float32(0.0)), kernel)
        p[holes] = worst[holes]
    return p


def gaussian_weights(sigma_px: float) -> np.ndarray:
    """A normalised 1-D Gaussian cut at ±3 σ (at least one tap each side)."""
    half = max(1, int(np.ceil(GAUSS_HALF_WIDTH_SIGMA * sigma_px)))
    x = np.arange(-half, half + 1, dtype=float)
    w = exp(-0.5 * (x / max(sigma_px, 1e-6)) ** 2)
    return w / np.sum(w)


def blur(field: np.ndarray, sigma_px: float) -> np.ndarray:
    """Separable Gaussian blur; outside the map counts as certain failure (unknown ground)."""
    w = gaussian_weights(sigma_px)
    out = ndimage.correlate1d(field.astype(np.float64), w, axis=0, mode="constant", cval=1.0)
    return ndimage.correlate1d(out, w, axis=1, mode="constant", cval=1.0)


def block_mean(field: np.ndarray, block: int) -> np.ndarray:
    """Mean over block × block tiles (the edge padded with certain failure to a whole number of tiles)."""
    n0, n1 = field.shape
    p0, p1 = -n0 % block, -n1 % block
    f = np.pad(field.astype(np.float64), ((0, p0), (0, p1)), constant_values=1.0)
    return f.reshape(f.shape[0] // block, block, f.shape[1] // block, block).mean(axis=(1, 3))


def rest_spread(speed_mps: np.ndarray, major_m: np.ndarray, minor_m: np.ndarray, slope: np.ndarray,
                model: BounceModel) -> tuple[np.ndarray, np.ndarray]:
    """(mean bounce along range, isotropic 1-σ width) of the rest distribution of each candidate, m."""
    mu, s_along, s_across = model.lookup(speed_mps, slope)
    along2 = major_m**2 + s_along**2
    across2 = minor_m**2 + s_across**2
    return np.asarray(mu, float), np.sqrt(0.5 * (along2 + across2))


def hop_risk(flat: np.ndarray, valid: np.ndarray, n_v: np.ndarray, ef: EllipseField, px_m: float,
             cfg: PlannerConfig, model: BounceModel, where: np.ndarray | None = None) -> HopRisk:
    """The expected failure probability of a hop aimed at the candidate pixels of ``ef`` (those in the
    (n, n) mask ``where`` only, e.g. the safe ones, as no other pixel can be a target)."""
    n = flat.shape[0]
    pixel = pixel_failure(flat, valid, n_v, model, max(cfg.pyramid_levels) // min(cfg.pyramid_levels) + 1,
                          cfg.risk.hazard_pixel_risk, max(1, round(cfg.risk.slope_scale_m / px_m)))
    pos = np.arange(ef.idx.size) if where is None else np.flatnonzero(where.ravel()[ef.idx])
    idx = ef.idx[pos]
    hop = np.ones(idx.size)
    if idx.size == 0:
        return HopRisk(pixel, idx, hop)
    mu, sigma = rest_spread(ef.speed_mps[pos], ef.major_m[pos], ef.minor_m[pos], slope_deg(n_v.ravel()[idx]), model)
    block = cfg.risk.block_px
    coarse = block_mean(pixel, block)
    coarse_px = block * px_m
    # the rest centre: the target moved by the mean bounce along range (away from the image centre)
    row, col = np.divmod(idx, n)
    dv, du = row + 0.5 - n / 2.0, col + 0.5 - n / 2.0
    r = np.sqrt(du * du + dv * dv)
    shift_px = mu / px_m / np.where(r > 0, r, 1.0)
    rc = np.clip(((row + 0.5 + dv * shift_px) // block).astype(np.int64), 0, coarse.shape[0] - 1)
    cc = np.clip(((col + 0.5 + du * shift_px) // block).astype(np.int64), 0, coarse.shape[1] - 1)
    # each candidate's width rounded up to the next level of a fixed geometric ladder: the result of a
    # pixel does not depend on which other pixels were evaluated
    step = log(np.array(cfg.risk.level_ratio))
    k = np.ceil(log(np.maximum(sigma, MIN_SIGMA_M) / MIN_SIGMA_M) / step - 1e-9).astype(np.int64)
    for level in np.unique(k):
        pick = k == level
        hop[pick] = blur(coarse, float(MIN_SIGMA_M * exp(level * step)) / coarse_px)[rc[pick], cc[pick]]
    return HopRisk(pixel, idx, np.clip(hop, 0.0, 1.0))
