"""Stage 3b: the hop-risk map (planner.risk): the expected probability that a hop aimed at a pixel fails.

The paper's rule is binary: a pixel is a target when its k-σ error ellipse covers no unsafe pixel.
Every such target is treated as equally safe, yet the dispersion runs show most failed hops touched
down inside the ellipse: on ground the normal map called flat (slope under α) the rover still tips,
and the 10 % of touchdowns outside a 90 % ellipse, and the bounce after touchdown, reach ground the
ellipse never looked at. The risk map replaces "clear or not" by a probability:

  risk(target) = Σ_x P(rest at x | target) · p_fail(x)

* p_fail(x), per pixel: the tipping probability at the slope of the ground plane there (the map's
  height averaged over ``slope_scale_m``, :func:`ground_plane`: the law was measured against a plane's
  nominal slope) from the simulator-measured landing model
  (:meth:`hopsim.physics.bounce.BounceModel.tip_probability`, ~0.1 % at 8°, ~4 % at 16°, ~20 % at 20°)
  on ground the planner's own flat mask passes; ``hazard_pixel_risk`` (1) on ground it marks unsafe
  (slope over α, drop); 1 within the footprint of a rock (ground over ``rock_height_m`` above the
  ground plane, whatever the flat mask says); on ground no flight has seen, inside the map or beyond its edge,
  ``unknown_ground``: the mean over the seen ground (default) or 1. A gap of a few pixels between the
  points of a sparse map takes the worst value around it.
* P(rest at x | target): the touchdown Gaussian (Eqs. 2-3, 1 σ, at the candidate's own axes) widened
  by the landing model's residual scatter, a core and a heavy tail (a mixture of two Gaussians), and
  moved by its drifts: along range, and down the ground
  plane's fall line at the target (on a 14-20° plane the rover rolls downhill whichever way it came in;
  pooled over directions that drift looked like a metre of scatter and made the model five times too
  pessimistic: docs/results.md). Each component is isotropic, of the two axes' RMS; isotropy is the
  simplification: the along-range axis is the longer one, so ground beside the target is weighted a
  little too much, ground beyond it too little.

Cost: the field is built at the landing model's speed knots that bracket the candidates' impact speeds
(the tipping law depends on it), averaged over ``block_px`` blocks, blurred once per width on a
geometric ladder (``level_ratio``; wide widths on coarser tiles; separable, scipy's compiled
correlation, the same bits on every machine) and sampled at each safe candidate's rest centre (only a
safe pixel can be a target).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from scipy import ndimage

from hopsim.numerics import cos, exp, log
from hopsim.physics.bounce import BounceModel, grid_cell
from hopsim.planning.config import PlannerConfig
from hopsim.planning.ellipse import EllipseField

MIN_SIGMA_M = 0.02  # the ladder of rest-distribution widths starts here (every width is at least Δs)
BLUR_SIGMA_PX = 3.0  # a level is blurred on tiles of about σ / 3 (its σ is 3-6 tiles)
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


def ground_plane(height: np.ndarray, support: np.ndarray, n_v: np.ndarray, px_m: float,
                 scale_px: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ground's plane at the rover's scale: (n_v of the plane, (2, n, n) unit downhill direction in pixel
    axes (col, row), 0 where level or unknown; the plane's height, NaN where it has no support).

    The tipping law and the drift were measured against a plane's nominal slope, and the rover's pads span
    tens of centimetres, so the slope they read is that of the height box-averaged over ``scale_px``
    (normalised by the ``support`` pixels: seen ground the flat mask passes, as a rock is a hazard of its
    own and its height would tilt the ground around it), by central differences; where that has no data
    the pixel's own n_v stands (scale_px ≤ 1: the pixel's own n_v, no direction). n_v = 1/√(1 + |∇h|²): square root and
    division only (the same bits on every machine)."""
    if scale_px <= 1:
        return (np.clip(np.nan_to_num(n_v.astype(np.float64), nan=1.0), 0.0, 1.0), np.zeros((2, *height.shape)),
                height.astype(np.float64))
    w = support.astype(np.float64)
    num = ndimage.uniform_filter(np.where(support, np.nan_to_num(height.astype(np.float64)), 0.0), scale_px,
                                 mode="constant", cval=0.0)
    den = ndimage.uniform_filter(w, scale_px, mode="constant", cval=0.0)
    smooth = np.where(den > 1e-6, num / np.where(den > 1e-6, den, 1.0), np.nan)
    g_row, g_col = np.gradient(smooth, px_m)
    known = np.isfinite(g_row) & np.isfinite(g_col)
    g_row, g_col = np.where(known, g_row, 0.0), np.where(known, g_col, 0.0)
    grad = np.sqrt(g_row * g_row + g_col * g_col)
    plane_n_v = np.where(known, 1.0 / np.sqrt(1.0 + grad * grad), np.nan_to_num(n_v.astype(np.float64), nan=1.0))
    inv = np.where(grad > 1e-9, 1.0 / np.where(grad > 1e-9, grad, 1.0), 0.0)
    return np.clip(plane_n_v, 0.0, 1.0), np.stack([-g_col * inv, -g_row * inv]), smooth


@dataclass(frozen=True)
class SlopeLookup:
    """Where each pixel's ground-plane n_v falls among the slope knots: the tipping law at any speed is then
    two gathers and a lerp per pixel (np.interp's arithmetic, its search done once per plan)."""

    lower: np.ndarray  # (n, n) int: knot index (ascending n_v)
    frac: np.ndarray  # (n, n) float64: fraction of the way to the next knot

    @staticmethod
    def of(plane_n_v: np.ndarray) -> SlopeLookup:
        xp = _n_v_knots()
        x = np.clip(np.nan_to_num(plane_n_v.astype(np.float64), nan=1.0), xp[0], xp[-1])
        j = np.clip(np.searchsorted(xp, x, side="right") - 1, 0, xp.size - 2)
        return SlopeLookup(j, (x - xp[j]) / (xp[j + 1] - xp[j]))

    def tip(self, model: BounceModel, speed_mps: float) -> np.ndarray:
        """P(tipped) at every pixel for a landing at this speed."""
        fp = model.tip_probability(SLOPE_KNOTS_DEG[::-1], speed_mps)
        return fp[self.lower] * (1.0 - self.frac) + fp[self.lower + 1] * self.frac


def pixel_failure(flat: np.ndarray, valid: np.ndarray, tip: np.ndarray, hole_px: int = 1, hazard: float = 1.0,
                  unknown_ground: str = "certain", rock: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """(P(failure) of coming to rest on each pixel, the value given to unseen ground): ``tip`` (the tipping
    law at the ground plane's slope, :class:`SlopeLookup`) where the flat mask passes, ``hazard`` where it
    marks the pixel unsafe (planner.risk.hazard_pixel_risk), on ground no flight has seen
    (planner.risk.unknown_ground) ``certain`` 1 or ``seen_mean`` the mean over the ground this map has
    seen (unseen ground is the same terrain: its expected failure is the seen ground's, neither certain
    nor none). A ``rock`` pixel (the body touches a rock there) is a certain failure."""
    p = np.where(flat, tip, hazard)
    if rock is not None:
        p = np.where(rock, 1.0, p)
    unknown = 1.0
    if unknown_ground == "seen_mean" and valid.any():
        unknown = float(np.mean(p[valid], dtype=np.float64))
    p = np.where(valid, p, unknown).astype(np.float32)
    # A gap of one cell of the coarsest pyramid level between the points of a sparse map (~3 % of those
    # cells are empty where a camera-like cloud is thin) is sampling, not unknown ground: a hole the
    # closing of the valid mask by ``hole_px`` fills takes the worst value around it (beside a rock: a rock)
    if hole_px <= 1:
        return p, unknown
    kernel = np.ones((hole_px, hole_px), np.uint8)
    holes = cv2.morphologyEx(valid.astype(np.uint8), cv2.MORPH_CLOSE, kernel).astype(bool) & ~valid
    if holes.any():
        worst = cv2.dilate(np.where(valid, p, np.float32(0.0)), kernel)
        p[holes] = worst[holes]
    return p, unknown


def gaussian_weights(sigma_px: float) -> np.ndarray:
    """A normalised 1-D Gaussian cut at ±3 σ (at least one tap each side)."""
    half = max(1, int(np.ceil(GAUSS_HALF_WIDTH_SIGMA * sigma_px)))
    x = np.arange(-half, half + 1, dtype=float)
    w = exp(-0.5 * (x / max(sigma_px, 1e-6)) ** 2)
    return w / np.sum(w)


def blur(field: np.ndarray, sigma_px: float, outside: float = 1.0) -> np.ndarray:
    """Separable Gaussian blur; outside the map counts as ``outside`` (ground no flight has seen)."""
    w = gaussian_weights(sigma_px)
    out = ndimage.correlate1d(field.astype(np.float64), w, axis=0, mode="constant", cval=outside)
    return ndimage.correlate1d(out, w, axis=1, mode="constant", cval=outside)


def block_mean(field: np.ndarray, block: int, outside: float = 1.0) -> np.ndarray:
    """Mean over block × block tiles (the edge padded with ``outside`` to a whole number of tiles)."""
    n0, n1 = field.shape
    p0, p1 = -n0 % block, -n1 % block
    f = np.pad(field.astype(np.float64), ((0, p0), (0, p1)), constant_values=outside)
    return f.reshape(f.shape[0] // block, block, f.shape[1] // block, block).mean(axis=(1, 3))


def rest_spread(speed_mps: np.ndarray, major_m: np.ndarray, minor_m: np.ndarray, slope: np.ndarray,
                model: BounceModel) -> tuple[np.ndarray, ...]:
    """(drift along range, drift downhill, core width, tail fraction, tail width) of each candidate's rest
    distribution, m: a mixture of two isotropic Gaussians, the touchdown one (the RMS of its axes)
    widened by the landing model's residual core and by its tail; the drifts are its mean."""
    along, downhill, core, fraction, tail = model.lookup_directional(speed_mps, slope)
    touchdown2 = 0.5 * (np.asarray(major_m) ** 2 + np.asarray(minor_m) ** 2)
    return (np.asarray(along, float), np.asarray(downhill, float), np.sqrt(touchdown2 + core**2),
            np.clip(np.asarray(fraction, float), 0.0, 1.0), np.sqrt(touchdown2 + tail**2))


def _rocks(height: np.ndarray, plane_height: np.ndarray, valid: np.ndarray, rock_height_m: float,
           radius_px: int) -> np.ndarray | None:
    """Where the rover's body would touch a rock: ground more than ``rock_height_m`` above the ground plane
    (a rock whose top the normal map calls flat still stands above it), dilated by the footprint."""
    if rock_height_m <= 0:
        return None
    rock = valid & (np.nan_to_num(height - plane_height, nan=0.0) > rock_height_m)
    if radius_px > 0 and rock.any():
        disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius_px + 1, 2 * radius_px + 1))
        rock = cv2.dilate(rock.astype(np.uint8), disc).astype(bool) & valid
    return rock


def _rest_centres(idx: np.ndarray, n: int, px_m: float, drift_along: np.ndarray, drift_down: np.ndarray,
                  downhill: np.ndarray, block: int, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(row, col) in the block-averaged field of each candidate's rest centre: the target moved by the drift
    along range (away from the image centre, where the rover stands) and down the ground plane's fall line
    there."""
    row, col = np.divmod(idx, n)
    dv, du = row + 0.5 - n / 2.0, col + 0.5 - n / 2.0
    r = np.sqrt(du * du + dv * dv)
    along_px = drift_along / px_m / np.where(r > 0, r, 1.0)
    down_px = drift_down / px_m
    down_u, down_v = downhill[0].ravel()[idx], downhill[1].ravel()[idx]
    rr = np.clip(((row + 0.5 + dv * along_px + down_v * down_px) // block).astype(np.int64), 0, shape[0] - 1)
    cc = np.clip(((col + 0.5 + du * along_px + down_u * down_px) // block).astype(np.int64), 0, shape[1] - 1)
    return rr, cc


def hop_risk(flat: np.ndarray, valid: np.ndarray, height: np.ndarray, n_v: np.ndarray, ef: EllipseField,
             px_m: float, cfg: PlannerConfig, model: BounceModel, where: np.ndarray | None = None,
             footprint_m: float = 0.0) -> HopRisk:
    """The expected failure probability of a hop aimed at the candidate pixels of ``ef`` (those in the
    (n, n) mask ``where`` only, e.g. the safe ones, as no other pixel can be a target).

    The field is that of the rover's CoG: a CoG within ``footprint_m`` of a rock puts the body against it,
    so the rocks are dilated by the footprint (as the binary safe mask's ellipse is widened by it).

    The tipping law depends on the impact speed, so the field is built at the landing model's speed knots
    that bracket the candidates' speeds, and each candidate's risk interpolated linearly between them."""
    rc = cfg.risk
    plane_n_v, downhill, plane_height = ground_plane(height, valid & flat, n_v, px_m,
                                                     max(1, round(rc.slope_scale_m / px_m)))
    rock = _rocks(height, plane_height, valid, rc.rock_height_m, round(footprint_m / px_m))
    pos = np.arange(ef.idx.size) if where is None else np.flatnonzero(where.ravel()[ef.idx])
    idx = ef.idx[pos]
    speed = ef.speed_mps[pos]
    knot, frac = grid_cell(model.speeds_mps, speed)
    shown = int(np.clip(np.searchsorted(model.speeds_mps, np.median(speed) if idx.size else 0.0), 0,
                        model.speeds_mps.size - 1))
    drift_along, drift_down, core, fraction, tail = rest_spread(speed, ef.major_m[pos], ef.minor_m[pos],
                                                                slope_deg(plane_n_v.ravel()[idx]), model)
    rr, cc = _rest_centres(idx, flat.shape[0], px_m, drift_along, drift_down, downhill, rc.block_px,
                           (-(-flat.shape[0] // rc.block_px), -(-flat.shape[1] // rc.block_px)))
    hop = np.zeros(idx.size)
    pixel_shown = None
    lookup = SlopeLookup.of(plane_n_v)
    hole_px = max(cfg.pyramid_levels) // min(cfg.pyramid_levels) + 1
    for k in range(model.speeds_mps.size):
        weight = np.where(knot == k, 1.0 - frac, 0.0) + np.where(knot + 1 == k, frac, 0.0)
        if k != shown and not (weight > 0).any():
            continue
        pixel, unknown = pixel_failure(flat, valid, lookup.tip(model, float(model.speeds_mps[k])), hole_px,
                                       rc.hazard_pixel_risk, rc.unknown_ground, rock)
        if k == shown:
            pixel_shown = pixel
        use = weight > 0
        if use.any():
            hop[use] += weight[use] * _expected(block_mean(pixel, rc.block_px, unknown), unknown, rc.block_px * px_m,
                                                rc.level_ratio, core[use], fraction[use], tail[use], rr[use], cc[use])
    assert pixel_shown is not None
    return HopRisk(pixel_shown, idx, np.clip(hop, 0.0, 1.0) if idx.size else np.ones(0))


def _expected(coarse: np.ndarray, outside: float, coarse_px: float, level_ratio: float, core: np.ndarray,
              fraction: np.ndarray, tail: np.ndarray, rr: np.ndarray, cc: np.ndarray) -> np.ndarray:
    """The block field averaged over each candidate's rest mixture (core and tail Gaussians centred at
    (rr, cc)). Each component's width is rounded up to the next level of a fixed geometric ladder (the
    result of a pixel does not depend on which other pixels were evaluated), and a wide level is blurred
    on the field averaged over tiles of about a third of its σ (a tail of metres at centimetre blocks
    would cost a second per plan; the tile moves the sampled centre by at most σ/6)."""
    step = log(np.array(level_ratio))
    levels = [np.ceil(log(np.maximum(w, MIN_SIGMA_M) / MIN_SIGMA_M) / step - 1e-9).astype(np.int64)
              for w in (core, tail)]
    levels[1] = np.where(fraction > 0, levels[1], levels[0])  # no tail: no blur of its own
    parts = [np.zeros(core.size), np.zeros(core.size)]
    tiled = {1: coarse}
    for level in np.unique(np.concatenate(levels)):
        sigma_px = float(MIN_SIGMA_M * exp(level * step)) / coarse_px
        tile = max(1, int(sigma_px // BLUR_SIGMA_PX))
        if tile not in tiled:
            tiled[tile] = block_mean(coarse, tile, outside)
        field = blur(tiled[tile], sigma_px / tile, outside)
        for part, k in zip(parts, levels, strict=True):
            pick = k == level
            part[pick] = field[rr[pick] // tile, cc[pick] // tile]
    return (1.0 - fraction) * parts[0] + fraction * parts[1]
