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
  over α, drop) and on ground no flight has seen (unknown is unsafe, as in the safe mask).
* P(rest at x | target): the touchdown Gaussian (Eqs. 2-3, 1 σ, at the candidate's own axes)
  widened by the bounce spread and moved by the mean bounce along range (the same model), as an
  isotropic Gaussian of the two axes' RMS. Isotropy is the simplification: the along-range axis is the
  longer one, so ground beside the target is weighted a little too much, ground beyond it too little.

Cost: the field is averaged over ``block_px`` blocks, blurred at ``levels`` widths (separable, scipy's
compiled correlation, the same bits on every machine) and sampled at each candidate's rest centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from hopsim.numerics import exp, log
from hopsim.physics.bounce import BounceModel
from hopsim.planning.config import PlannerConfig
from hopsim.planning.ellipse import EllipseField

GAUSS_HALF_WIDTH_SIGMA = 3.0  # the blur kernel is cut at ±3 σ (0.3 % of the mass left out, renormalised)


@dataclass
class HopRisk:
    """The per-pixel failure field and the expected failure of a hop aimed at each candidate."""

    pixel: np.ndarray  # (n, n) float32: P(failure | the rover comes to rest there)
    idx: np.ndarray  # (K,) flat indices of the candidates (those of the EllipseField)
    hop: np.ndarray  # (K,) float64, expected failure of a hop aimed at each
    sigma_m: np.ndarray  # (K,) the rest distribution's isotropic 1-σ width used for each, m

    def full(self) -> np.ndarray:
        """The hop risk as an image, NaN off the candidates."""
        out = np.full(self.pixel.size, np.nan)
        out[self.idx] = self.hop
        return out.reshape(self.pixel.shape)


def slope_deg(n_v: np.ndarray) -> np.ndarray:
    """Ground slope from the map's vertical normal component (no data: level), float64 degrees."""
    return np.degrees(np.arccos(np.clip(np.nan_to_num(np.asarray(n_v, np.float64), nan=1.0), -1.0, 1.0)))


N_V_KNOTS = 4097  # the tipping law is tabulated over n_v in [0, 1] (0.12° steps at 14°) and interpolated


def pixel_failure(flat: np.ndarray, valid: np.ndarray, n_v: np.ndarray, model: BounceModel) -> np.ndarray:
    """P(failure) of coming to rest on each pixel: tipping by slope where flat, 1 elsewhere.

    The law is evaluated at N_V_KNOTS values of the normal's vertical component and interpolated
    linearly (np.interp), which is ~10 times cheaper than arccos and exp at every pixel of the map."""
    knots = np.linspace(0.0, 1.0, N_V_KNOTS)
    p = np.interp(np.nan_to_num(n_v.astype(np.float64), nan=1.0), knots, model.tip_probability(slope_deg(knots)))
    return np.where(flat & valid, p, 1.0).astype(np.float32)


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


def rest_spread(ef: EllipseField, slope_deg: np.ndarray, model: BounceModel) -> tuple[np.ndarray, np.ndarray]:
    """(mean bounce along range, isotropic 1-σ width) of the rest distribution of each candidate, m."""
    mu, s_along, s_across = model.lookup(ef.speed_mps, slope_deg)
    along2 = ef.major_m**2 + s_along**2
    across2 = ef.minor_m**2 + s_across**2
    return np.asarray(mu, float), np.sqrt(0.5 * (along2 + across2))


def hop_risk(flat: np.ndarray, valid: np.ndarray, n_v: np.ndarray, ef: EllipseField, px_m: float,
             cfg: PlannerConfig, model: BounceModel) -> HopRisk:
    """The expected failure probability of a hop aimed at every candidate pixel of ``ef``."""
    n = flat.shape[0]
    pixel = pixel_failure(flat, valid, n_v, model)
    hop = np.ones(ef.idx.size)
    if ef.idx.size == 0:
        return HopRisk(pixel, ef.idx, hop, np.zeros(0))
    mu, sigma = rest_spread(ef, slope_deg(n_v.ravel()[ef.idx]), model)
    block = cfg.risk.block_px
    coarse = block_mean(pixel, block)
    coarse_px = block * px_m
    # the rest centre: the target moved by the mean bounce along range (away from the image centre)
    row, col = np.divmod(ef.idx, n)
    dv, du = row + 0.5 - n / 2.0, col + 0.5 - n / 2.0
    r = np.sqrt(du * du + dv * dv)
    shift_px = mu / px_m / np.where(r > 0, r, 1.0)
    rc = np.clip(((row + 0.5 + dv * shift_px) // block).astype(np.int64), 0, coarse.shape[0] - 1)
    cc = np.clip(((col + 0.5 + du * shift_px) // block).astype(np.int64), 0, coarse.shape[1] - 1)
    levels = _sigma_levels(sigma, cfg.risk.levels)
    which = np.minimum(np.searchsorted(levels, sigma - 1e-12), levels.size - 1)  # next wider level
    for i, s_m in enumerate(levels):
        pick = which == i
        if pick.any():
            hop[pick] = blur(coarse, float(s_m) / coarse_px)[rc[pick], cc[pick]]
    return HopRisk(pixel, ef.idx, np.clip(hop, 0.0, 1.0), levels[which])


def _sigma_levels(sigma: np.ndarray, n_levels: int) -> np.ndarray:
    lo, hi = float(np.min(sigma)), float(np.max(sigma))
    if n_levels == 1 or hi <= lo * 1.0001:
        return np.array([hi])
    return lo * exp(np.arange(n_levels) / (n_levels - 1) * log(np.array(hi / lo)))
