"""Stage 3: per-pixel error ellipses (Eqs. 2-3) and the safe mask (Sec. III-B, Fig. 10).

A pixel is safe iff its error ellipse, drawn on the top level, covers no unsafe pixel.

Quantisation (conservative, so the kernel always contains the exact ellipse):
* semi-axes in px = (k · Eq. (2)/(3) + footprint) / px + planner.ellipse.margin_px, k from planner.ellipse.confidence
  (chi-square, 2 dof) and the footprint the shell radius from the model (PlanContext),
  rounded UP to a multiple of ``planner.ellipse.axis_step_px``;
* orientation = the pixel's bearing from the rover (the range direction, mod 180°), put in one of
  ``planner.ellipse.orientations`` bins; the bin's kernel is the UNION of the ellipse over every orientation
  in the bin (closed form below), not the ellipse at the bin centre;
* an offset is covered when the centre of the offset pixel lies in that union.
``safe_mask_naive`` evaluates exactly this per-pixel kernel with a loop; ``safe_mask`` is identical.

Fast decomposition (no loop over pixels): a chamfer distance transform brackets each pixel's
distance D to the nearest unsafe pixel; D above the kernel's outer radius => safe, below its inner
radius => unsafe. Only pixels near an obstacle edge are checked explicitly, and only at the kernel
offsets beyond their lower bound on D (see ``safe_mask``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import cv2
import numpy as np
from scipy import ndimage

from hopsim.physics.ballistics import hop_distance_derivatives, landing_branch, launch_speed
from hopsim.physics.bounce import rest_region
from hopsim.planning.base import PlanContext
from hopsim.planning.config import PlannerConfig
from hopsim.planning.geometry import PolarGrids


def landing_sigma_axes(d: np.ndarray, v: np.ndarray, theta: np.ndarray | float, g: float, h: np.ndarray,
                       ctx: PlanContext) -> tuple[np.ndarray, np.ndarray]:
    """1-σ (along-range, cross-range) axes of the touchdown distribution, Eqs. (2)-(3), m.

    The same definitions the simulator injects (``hopsim.sim.launch``): the elevation error enters
    through ∂f/∂Θ at the launch's actual elevation ``theta`` (attitude-aware, per pixel), the speed
    error through ∂f/∂v, the horizontal-direction error as d·sin σ_az (Eq. 3), Δs on both axes.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        dth, dv = hop_distance_derivatives(v, theta, g, h, landing_branch(d, v, theta, g))
        major = np.sqrt((dth * ctx.sigma_elevation_rad) ** 2 + (dv * ctx.sigma_speed_mps) ** 2
                        + ctx.sigma_position_m**2)
    minor = np.sqrt(np.asarray(d, float) ** 2 * np.sin(ctx.sigma_azimuth_rad) ** 2 + ctx.sigma_position_m**2)
    return major, minor


def tilted_minor_axis(d: np.ndarray, gain: np.ndarray, ctx: PlanContext) -> np.ndarray:
    """Eq. (3) for a rover resting tilted: the cross-range 1-σ axis with the world-frame azimuth error.

    The launcher's direction error is a rotation about the BODY's up axis (``hopsim.sim.launch``: the
    mechanism's error, which turns with the body). Rotating the launch direction d (elevation Θ in the
    body) by δ about the body's up axis n moves it by δ·(n × d) = δ·cosΘ·y, with y the body's lateral
    axis; its world azimuth then changes by ``gain``·δ, gain = cosΘ·(d_x y_y − d_y y_x)/(d_x² + d_y²)
    (:meth:`hopsim.physics.launch_geometry.LaunchAttitude.azimuth_error_gain`; ≈ cosΘ/cosθ, θ the launch's
    world elevation). On level ground gain = 1 and this is the paper's Eq. (3); on a tilted rover
    launching uphill θ > Θ and the cross-range error is wider (×1.41 at θ = 60°, Θ = 45°: a 15° tilt),
    downhill narrower. Measured in ``hopsim dispersion`` (issue 24): without this the launch-azimuth
    error beyond the planned σ grew with the tilt on apollo15 (0.3° below 8°, 1.3–1.6° above 14°).
    The elevation error's gain stays within 5 % of 1 up to a 20° tilt, so Eq. (2) keeps Δθ.
    """
    sigma_az = ctx.sigma_azimuth_rad * np.abs(gain)
    return np.sqrt(np.asarray(d, float) ** 2 * np.sin(sigma_az) ** 2 + ctx.sigma_position_m**2)


# The along-range factor tanγ/(tanγ + s) grows without bound as the ground falls away as steeply as
# the descent; beyond this the ellipse is no longer a useful model and the pixel drops out via planner.ellipse.max_m.
MAX_SLOPE_FACTOR = 3.0
# Half-baseline of the secant slope along range: at least a few top-level pixels, at most the 1.5 m
# of the largest allowed ellipse (the slope that matters is the one over the region touchdowns fall in).
SLOPE_BASELINE_MIN_M, SLOPE_BASELINE_MAX_M = 0.1, 1.5


def landing_slope_factor(height: np.ndarray, idx: np.ndarray, bearing_rad: np.ndarray, px_m: float,
                         half_baseline_m: np.ndarray, d: np.ndarray, v: np.ndarray, theta: np.ndarray | float,
                         g: float) -> tuple[np.ndarray, np.ndarray]:
    """(factor, s): how much the landing site's slope along range stretches Eq. (2)'s along-range error.

    Eq. (2) gives the error of the point where the flight crosses the horizontal plane through the
    target. Near touchdown the flight is a line z = z_t + m (r - d') (m = dz/dr of the parabola at d,
    m = tanΘ - g d / (v² cos²Θ), m = -tanγ on the descending branch) and the ground a line
    z = z_t + s (r - d); they meet at r - d = m / (m - s) · (d' - d). So a landing on ground falling
    away from the rover (s < 0) spreads more than on level ground, one rising toward it (s > 0) less.
    ``s`` is the map's secant slope over ±``half_baseline_m`` along range (bilinear, NaN-free map
    assumed; NaN → level). Ascending-branch landings (m > 0) keep factor 1. Derived here; the paper's
    Eq. (2) is the level-ground case s = 0 (see README, departures).
    """
    n = height.shape[1]
    rows, cols = idx // n + 0.5, idx % n + 0.5  # pixel centres, (u, v) = (col, row)
    step = half_baseline_m / px_m
    du, dv = np.sin(bearing_rad) * step, -np.cos(bearing_rad) * step  # range direction in the image
    # map_coordinates samples at integer positions = pixel centres, hence the -0.5.
    far = ndimage.map_coordinates(height, [rows + dv - 0.5, cols + du - 0.5], order=1, mode="nearest")
    near = ndimage.map_coordinates(height, [rows - dv - 0.5, cols - du - 0.5], order=1, mode="nearest")
    s = np.nan_to_num((far - near) / (2.0 * half_baseline_m), nan=0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        m = np.tan(theta) - g * d / (v**2 * np.cos(theta) ** 2)
        descent = -m
        denom = descent + s
        factor = np.where(descent > 0,
                          np.where(denom * MAX_SLOPE_FACTOR > descent, descent / np.where(denom > 0, denom, 1.0),
                                   MAX_SLOPE_FACTOR), 1.0)
    return np.nan_to_num(factor, nan=1.0), s


@dataclass
class EllipseField:
    """Hop parameters and quantised ellipses of the candidate pixels (1-D, in row-major order)."""

    candidate: np.ndarray  # (n, n) bool: data, d in [d_min, d_max], reachable, ellipse < planner.ellipse.max_m
    idx: np.ndarray  # (K,) int64, flat indices of the candidates (ascending)
    d_m: np.ndarray  # (K,) horizontal distance
    h_m: np.ndarray  # (K,) z_launch - z_pixel
    speed_mps: np.ndarray  # (K,) launch speed reaching the pixel (Eq. 1 inverted)
    theta_rad: np.ndarray  # (K,) launch elevation toward the pixel (attitude-aware)
    major_m: np.ndarray  # (K,) Eq. (2), 1 σ, without footprint or margin
    minor_m: np.ndarray  # (K,) Eq. (3)
    rest_shift_m: np.ndarray  # (K,) mean bounce along range (0 unless bounce-aware)
    rest_major_m: np.ndarray  # (K,) 1-σ axes of the predicted rest distribution (= touchdown's unless bounce-aware)
    rest_minor_m: np.ndarray  # (K,)
    a_q: np.ndarray  # (K,) int32, quantised range semi-axis in units of axis_step_px
    b_q: np.ndarray  # (K,) int32, quantised cross-range semi-axis, same units
    o_q: np.ndarray  # (K,) int32, orientation bin
    axis_step_px: float
    n_orient: int
    slope_factor: np.ndarray | None = None  # (K,) tanγ/(tanγ + s) applied to major_m (None: level-ground Eq. 2)

    def full(self, name: str, fill: float = np.nan) -> np.ndarray:
        """A per-candidate quantity as an (n, n) image (``fill`` elsewhere)."""
        out = np.full(self.candidate.shape, fill, dtype=np.float64)
        out.ravel()[self.idx] = getattr(self, name)
        return out

    def at(self, row: int, col: int) -> int:
        """Position of candidate pixel (row, col) in the 1-D arrays."""
        flat = row * self.candidate.shape[1] + col
        i = int(np.searchsorted(self.idx, flat))
        if i >= self.idx.size or self.idx[i] != flat:
            raise KeyError(f"pixel {(row, col)} is not a candidate")
        return i


@dataclass(frozen=True)
class Ring:
    """Hop-independent per-pixel quantities of the candidate annulus (the image is rover-centred
    and goal-up, so they depend on the config only): computed once per planner."""

    idx: np.ndarray  # (R,) flat indices of the pixels with d in [d_min, d_max]
    d_m: np.ndarray  # (R,) their horizontal distance
    minor_m: np.ndarray  # (R,) Eq. (3): depends on d only
    b_q: np.ndarray  # (R,) int32, quantised minor semi-axis
    o_q: np.ndarray  # (R,) int32, orientation bin


def _quantise(axis_m: np.ndarray, px_m: float, cfg: PlannerConfig, ctx: PlanContext) -> np.ndarray:
    """Semi-axis (k·σ + footprint) in units of planner.ellipse.axis_step_px, rounded UP (conservative)."""
    return _quantise_cleared(cfg.ellipse_scale * axis_m, px_m, cfg, ctx)


def _quantise_cleared(cleared_m: np.ndarray, px_m: float, cfg: PlannerConfig, ctx: PlanContext) -> np.ndarray:
    """A cleared semi-axis (m, before the footprint) in units of planner.ellipse.axis_step_px, rounded UP."""
    px = (cleared_m + ctx.footprint_radius_m) / px_m + cfg.ellipse.margin_px
    return np.maximum(np.ceil(px / cfg.ellipse.axis_step_px), 1).astype(np.int32)


def ring_geometry(polar: PolarGrids, px_m: float, cfg: PlannerConfig, ctx: PlanContext) -> Ring:
    """The static part of :func:`ellipse_field` for one (config, context)."""
    d_all = polar.dist_m.ravel()
    idx = np.flatnonzero((d_all >= cfg.d_min_m) & (d_all <= cfg.d_max_m))
    d = d_all[idx]
    minor = np.sqrt(d**2 * np.sin(ctx.sigma_azimuth_rad) ** 2 + ctx.sigma_position_m**2)
    o_q = orientation_bin(polar.bearing_rad.ravel()[idx], cfg.ellipse.orientations)
    return Ring(idx, d, minor, _quantise(minor, px_m, cfg, ctx), o_q)


def ellipse_field(height: np.ndarray, valid: np.ndarray, polar: PolarGrids, px_m: float, z_launch: float,
                  cfg: PlannerConfig, ctx: PlanContext, ring: Ring | None = None,
                  theta_rad: np.ndarray | float | None = None, n_v: np.ndarray | None = None,
                  azimuth_gain: np.ndarray | None = None) -> EllipseField:
    """Eqs. (1)-(3) at every pixel of the annulus with data, then the conservative quantisation.

    ``ring`` (from :func:`ring_geometry`) may be passed to reuse the hop-independent part.
    ``theta_rad`` is the launch elevation toward each ring pixel (shape of ``ring.idx``; from the
    rover's sensed attitude, :class:`hopsim.physics.launch_geometry.LaunchAttitude`), or one value;
    default Θ (level ground). A pixel no speed within the spring's range reaches is no candidate.
    With ``planner.ellipse.bounce_aware`` (and ``ctx.bounce``, ``n_v`` = the map's vertical normal component)
    the cleared region also holds the predicted rest region (``hopsim.physics.bounce``).
    ``azimuth_gain`` (shape of ``ring.idx``; planner.ellipse.tilted_azimuth) scales Eq. (3)'s azimuth error
    to the world frame of a tilted rover (:func:`tilted_minor_axis`).
    """
    n = height.shape[0]
    ring = ring or ring_geometry(polar, px_m, cfg, ctx)
    sel = np.flatnonzero(valid.ravel()[ring.idx])
    idx, d = ring.idx[sel], ring.d_m[sel]
    h = z_launch - height.ravel()[idx].astype(np.float64)
    theta_all = np.broadcast_to(np.asarray(ctx.launch_angle_rad if theta_rad is None else theta_rad, float),
                                ring.idx.shape)
    th, g = theta_all[sel], ctx.gravity_mps2
    v = launch_speed(d, th, g, h)
    major, minor = landing_sigma_axes(d, v, th, g, h, ctx)
    tilted = azimuth_gain is not None
    if tilted:
        minor = tilted_minor_axis(d, np.broadcast_to(np.asarray(azimuth_gain, float), ring.idx.shape)[sel], ctx)
    k, foot = cfg.ellipse_scale, ctx.footprint_radius_m
    slope_factor = np.ones_like(d)
    if cfg.ellipse.landing_slope and idx.size:
        baseline = np.clip(k * np.nan_to_num(major, nan=0.0), SLOPE_BASELINE_MIN_M, SLOPE_BASELINE_MAX_M)
        slope_factor, _ = landing_slope_factor(height, idx, polar.bearing_rad.ravel()[idx], px_m, baseline, d, v,
                                               th, g)
        major = major * slope_factor
    ok = np.isfinite(v) & np.isfinite(major) & (np.where(np.isfinite(v), v, np.inf) <= ctx.max_speed_mps)
    bounce = cfg.ellipse.bounce_aware and ctx.bounce is not None and n_v is not None
    if bounce:
        assert ctx.bounce is not None and n_v is not None
        slope = np.degrees(np.arccos(np.clip(n_v.ravel()[idx].astype(np.float64), -1.0, 1.0)))
        shift, rest_major, rest_minor = rest_region(ctx.bounce, np.where(ok, v, 0.0), slope,
                                                    np.where(ok, major, 0.0), minor)
        along = np.maximum(k * major, np.abs(shift) + k * rest_major)
        across = np.maximum(k * minor, k * rest_minor)
    else:
        shift, rest_major, rest_minor = np.zeros_like(d), major, minor
        along, across = k * major, k * minor
    ok &= (np.where(ok, along, np.inf) + foot <= cfg.ellipse.max_m) & (across + foot <= cfg.ellipse.max_m)
    keep = sel[ok]
    idx, d, h, v, major, th = idx[ok], d[ok], h[ok], v[ok], major[ok], th[ok]
    cand = np.zeros(n * n, bool)
    cand[idx] = True
    b_q = _quantise_cleared(across[ok], px_m, cfg, ctx) if bounce or tilted else ring.b_q[keep]
    minor_kept = minor[ok] if tilted else ring.minor_m[keep]
    return EllipseField(cand.reshape(n, n), idx, d, h, v, th, major, minor_kept, shift[ok], rest_major[ok],
                        rest_minor[ok], _quantise_cleared(along[ok], px_m, cfg, ctx), b_q, ring.o_q[keep],
                        cfg.ellipse.axis_step_px, cfg.ellipse.orientations,
                        slope_factor[ok] if cfg.ellipse.landing_slope else None)


def orientation_bin(bearing_rad: np.ndarray, n_orient: int) -> np.ndarray:
    """Bin of the range direction in image (col, row) coordinates, mod π (ellipses are symmetric).

    A pixel at bearing β (clockwise from image up) lies along (sin β, -cos β) in (col, row).
    """
    psi = np.mod(np.arctan2(-np.cos(bearing_rad), np.sin(bearing_rad)), np.pi)
    return (np.rint(psi / (np.pi / n_orient)).astype(np.int64) % n_orient).astype(np.int32)


@dataclass(frozen=True)
class Kernel:
    """Covered offsets of one (a_q, b_q, o_q) bin."""

    dy: np.ndarray  # (K,) int16, row offsets, sorted by r2
    dx: np.ndarray  # (K,) int16, column offsets
    r2: np.ndarray  # (K,) int32, dy² + dx², ascending
    mask: np.ndarray  # (2w+1, 2w+1) bool, the kernel image (centre = offset 0)

    @property
    def nbytes(self) -> int:
        return self.dy.nbytes + self.dx.nbytes + self.r2.nbytes + self.mask.nbytes


@dataclass(frozen=True)
class _Grid:
    """The offsets of a (2w+1)² kernel window and what every kernel of that size shares."""

    dy: np.ndarray  # (2w+1, 2w+1) int, row offsets
    dx: np.ndarray  # (2w+1, 2w+1) int, column offsets
    r2: np.ndarray  # (2w+1, 2w+1) int, dy² + dx²
    atan: np.ndarray  # (2w+1, 2w+1) float64, arctan2(dy, dx)
    order: np.ndarray  # ((2w+1)²,) the stable argsort of r2 (raveled)


@lru_cache(maxsize=64)  # ~20 window sizes per mission
def _grid(w: int) -> _Grid:
    dy, dx = np.mgrid[-w:w + 1, -w:w + 1]
    r2 = dy * dy + dx * dx
    out = _Grid(dy, dx, r2, np.arctan2(dy, dx), np.argsort(r2.ravel(), kind="stable"))
    for arr in (out.dy, out.dx, out.r2, out.atan, out.order):
        arr.setflags(write=False)
    return out


@lru_cache(maxsize=256)  # a few hundred per mission, each (2w+1)² × 16 bytes (w: 20-40 px typically)
def _angular_terms(w: int, o_q: int, n_orient: int, wide: bool) -> tuple[np.ndarray, np.ndarray]:
    """cos² and sin² of each offset's clamped angle to the bin's axis (``wide``: a >= b). Every kernel of
    one window size and orientation bin shares them; only the semi-axes that divide them differ."""
    g = _grid(w)
    phi = o_q * np.pi / n_orient
    delta = np.pi / (2 * n_orient)
    t = np.mod(g.atan - phi, np.pi)
    ang = np.minimum(t, np.pi - t)  # in [0, π/2]
    ang = np.clip(ang - delta, 0.0, None) if wide else np.clip(ang + delta, None, np.pi / 2)
    cos2, sin2 = np.cos(ang) ** 2, np.sin(ang) ** 2
    cos2.setflags(write=False)
    sin2.setflags(write=False)
    return cos2, sin2


@lru_cache(maxsize=256)
def kernel(a_q: int, b_q: int, o_q: int, axis_step_px: float, n_orient: int) -> Kernel:
    """The union over the orientation bin of the ellipse with semi-axes (a, b) px.

    For an offset at angle Δ from the ellipse axis, ρ² (cos²Δ/a² + sin²Δ/b²) is monotone in sin²Δ,
    so over orientations within ±δ of the bin centre its minimum is at Δ - δ (a >= b) or Δ + δ
    (a < b), clamped to [0, π/2]: the offset is covered iff that minimum is <= 1.

    The window's offsets, their angles and the angular terms are shared by every kernel of the same
    window size and bin (:func:`_grid`, :func:`_angular_terms`); the same arithmetic on the same values,
    so the same bits as computing them per kernel. The offsets come sorted by r2 from the window's one
    stable argsort, restricted to the covered ones (a stable sort of a subsequence is the subsequence
    of the stable sort).
    """
    a, b = a_q * axis_step_px, b_q * axis_step_px
    w = int(np.ceil(max(a, b))) + 1
    g = _grid(w)
    cos2, sin2 = _angular_terms(w, o_q, n_orient, a >= b)
    mask = g.r2 * (cos2 / a**2 + sin2 / b**2) <= 1.0
    mask[w, w] = True
    mask.setflags(write=False)
    flat = g.order[mask.ravel()[g.order]]  # covered offsets, ascending r2, ties in raster order
    # compact dtypes: a 1.5 m semi-axis at 2 cm pixels is a ~20 000-offset kernel, and bounce-aware
    # planning meets thousands of distinct kernels (the int64 version held ~0.5 MB each)
    return Kernel(g.dy.ravel()[flat].astype(np.int16), g.dx.ravel()[flat].astype(np.int16),
                  g.r2.ravel()[flat].astype(np.int32), mask)


_KERNELS_BY_KEY: dict[tuple[float, int, int], Kernel] = {}
# Memo budget: the memo is emptied when it would pass this (a mission meets the same few hundred
# kernels hop after hop; an unbounded memo grew a bounce-aware batch worker past its memory).
KERNEL_MEMO_BYTES = 256 * 2**20
_kernel_memo_bytes = 0


def _kernels_for_keys(keys: list[int], step: float, n_orient: int) -> list[Kernel]:
    """Kernels for packed keys (a << 24 | b << 12 | o), memoised by key (a dict is ~10x cheaper per
    lookup than the lru_cache call with unpacked arguments, and hops reuse the same few hundred)."""
    global _kernel_memo_bytes
    out = []
    for k in keys:
        ker = _KERNELS_BY_KEY.get((step, n_orient, k))
        if ker is None:
            ker = kernel.__wrapped__(k >> 24, (k >> 12) & 0xFFF, k & 0xFFF, step, n_orient)
            if _kernel_memo_bytes + ker.nbytes > KERNEL_MEMO_BYTES:
                _KERNELS_BY_KEY.clear()
                _kernel_memo_bytes = 0
            _KERNELS_BY_KEY[(step, n_orient, k)] = ker
            _kernel_memo_bytes += ker.nbytes
        out.append(ker)
    return out


@dataclass
class SafeMask:
    """The safe mask and how much work the exact band check needed."""

    safe: np.ndarray  # (n, n) bool
    stats: dict[str, int] = field(default_factory=dict)


@lru_cache(maxsize=8)
def _border_d(n: int) -> np.ndarray:
    """(n²,) float32 distance from each pixel to the nearest pixel outside the n x n map."""
    i = np.arange(n)
    e = np.minimum(i + 1, n - i).astype(np.float32)
    out = np.minimum(e[:, None], e[None, :]).ravel()
    out.setflags(write=False)
    return out


# Bounds of OpenCV's 5x5 chamfer distance (DIST_L2, DIST_MASK_5: steps (1,0), (1,1), (2,1) weighing
# 1, 1.4, 2.1969) relative to the Euclidean distance: the ratio lies in [0.98249, 1.01920] (minimum
# along (2,1), maximum at slope 0.1969 between (1,0) and (2,1)); rounded outward. A test checks it.
CHAMFER_LO, CHAMFER_HI = 0.982, 1.020


def safe_mask(flat: np.ndarray, ef: EllipseField, *, chunk: int = 1 << 21) -> SafeMask:
    """Candidates whose quantised ellipse covers only flat pixels (outside the map counts unsafe).

    Exact (identical to :func:`safe_mask_naive`). D = distance to the nearest unsafe pixel is
    bracketed by a fast chamfer distance transform, D in [lower, upper]; then
      1. lower > max(a, b)  -> safe    (the kernel lies within the disc of radius max(a, b));
         upper < min(a, b)  -> unsafe  (the disc of radius min(a, b) lies within the kernel);
      2. the rest (pixels near an obstacle edge): each pixel's kernel offsets with |o| >= lower
         are tested explicitly (nearer offsets cannot hold an unsafe pixel).
    Both steps are whole-array operations: step 2 gathers every (pixel, offset) pair at once, in
    chunks of ``chunk`` pairs; there is no loop over pixels or kernels.
    """
    n = flat.shape[0]
    safe = np.zeros(n * n, bool)
    keep = np.flatnonzero(flat.ravel()[ef.idx])  # an unsafe pixel is covered by its own ellipse
    if keep.size == 0:
        return SafeMask(safe.reshape(n, n), {"candidates": 0, "bins": 0, "band": 0})
    cidx = ef.idx[keep]
    a, b = ef.a_q[keep], ef.b_q[keep]
    step = ef.axis_step_px
    if max(int(a.max()), int(b.max())) >= 1 << 12:  # the packed kernel key below has 12 bits per axis
        raise ValueError("ellipse semi-axis >= 4096 steps: lower planner.ellipse.max_m or raise "
                         "planner.ellipse.axis_step_px")
    reach = int(np.ceil(max(int(a.max()), int(b.max())) * step)) + 1
    lower, upper = _distance_bracket(flat, cidx, reach)
    hi = np.maximum(a, b).astype(np.float32) * np.float32(step)
    lo = np.minimum(a, b).astype(np.float32) * np.float32(step)
    sure = lower > hi
    safe[cidx[sure]] = True
    rest = np.flatnonzero(~sure & (upper >= lo))
    stats = {"candidates": int(cidx.size), "bins": 0, "band": int(rest.size)}
    if rest.size:
        stats["bins"] = _check_band(safe, flat, ef, keep[rest], cidx[rest], lower[rest], reach, chunk)
    return SafeMask(safe.reshape(n, n), stats)


def _distance_bracket(flat: np.ndarray, cidx: np.ndarray, reach: int) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) bounds of each candidate's distance to the nearest unsafe pixel, px.

    Chamfer transform of the candidates' rows plus every kernel's reach (rows farther away cannot be
    covered); pixels beyond the window's edge count as flat, and the map's outside enters via the
    exact distance to the border."""
    n = flat.shape[0]
    w0, w1 = max(int(cidx[0] // n) - reach, 0), min(int(cidx[-1] // n) + reach + 1, n)
    dist = cv2.distanceTransform(np.ascontiguousarray(flat[w0:w1]).view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5)
    d = dist.ravel()[cidx - w0 * n]
    border = _border_d(n)[cidx]
    eps = np.float32(1e-3)
    # a window with no unsafe pixel gives OpenCV's "infinite" distance (FLT_MAX): the scaled value
    # overflows to inf, and the border distance bounds it anyway
    with np.errstate(over="ignore"):
        lower = np.minimum(d * np.float32(1.0 / CHAMFER_HI), border) - eps
        upper = np.minimum(d * np.float32(1.0 / CHAMFER_LO), border) + eps
    return lower, upper


def _check_band(safe: np.ndarray, flat: np.ndarray, ef: EllipseField, kr: np.ndarray, band: np.ndarray,
                lower: np.ndarray, reach: int, chunk: int) -> int:
    """Step 2 of :func:`safe_mask` on the band pixels (marks the safe ones in ``safe``); the kernel count.

    Fully vectorised: every (pixel, kernel offset with |o| >= lower) pair is gathered at once. The
    kernels' offsets are concatenated (each sorted by |o|²), so a pixel's pairs are one contiguous
    slice [start, end) found with a single searchsorted."""
    n, step = flat.shape[0], ef.axis_step_px
    key = (ef.a_q[kr].astype(np.int64) << 24) | (ef.b_q[kr].astype(np.int64) << 12) | ef.o_q[kr]
    uk, kid = np.unique(key, return_inverse=True)
    kernels = _kernels_for_keys(uk.tolist(), step, ef.n_orient)
    lens = np.array([k.r2.size for k in kernels], np.int64)
    seg0 = np.cumsum(lens) - lens
    dy = np.concatenate([k.dy for k in kernels]).astype(np.int64)  # int16 * row width would overflow
    dx = np.concatenate([k.dx for k in kernels]).astype(np.int64)
    big = int(reach * reach * 4 + 8)  # > any |o|²: makes (kernel, |o|²) one sortable key
    comb = np.repeat(np.arange(len(kernels), dtype=np.int64), lens) * big + np.concatenate([k.r2 for k in kernels])
    low = np.maximum(lower, 0.0).astype(np.float64)
    start = np.searchsorted(comb, kid * big + np.floor(low * low).astype(np.int64))
    end = seg0[kid] + lens[kid]
    count = np.maximum(end - start, 0)
    pad = reach
    wp = n + 2 * pad
    unsafe_pad = np.pad(~flat, pad, constant_values=True).ravel()
    rows, cols = np.divmod(band, n)
    p_flat = (rows + pad) * wp + (cols + pad)
    bounds = np.searchsorted(np.cumsum(count), np.arange(0, int(count.sum()), chunk), side="right")
    for i0, i1 in zip(np.r_[0, bounds[1:]], np.r_[bounds[1:], band.size], strict=True):
        c = count[i0:i1]
        if c.sum() == 0:
            safe[band[i0:i1]] = True
            continue
        pix = np.repeat(np.arange(i1 - i0), c)
        off = np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c) + np.repeat(start[i0:i1], c)
        hit = unsafe_pad[p_flat[i0:i1][pix] + dy[off] * wp + dx[off]]
        hits = np.bincount(pix, weights=hit, minlength=i1 - i0)
        safe[band[i0:i1][hits == 0]] = True
    return len(kernels)


def safe_mask_naive(flat: np.ndarray, ef: EllipseField, *, cached_kernels: bool = True) -> np.ndarray:
    """Reference: for each candidate pixel, test its quantised kernel window directly (slow).

    ``cached_kernels=False`` rebuilds every pixel's ellipse (the fully naive algorithm); the
    default reuses the cached kernel of the pixel's bin, which gives the same result faster.
    """
    n = flat.shape[0]
    make = kernel if cached_kernels else kernel.__wrapped__
    pad = 0
    for i in range(ef.idx.size):
        pad = max(pad, kernel(int(ef.a_q[i]), int(ef.b_q[i]), int(ef.o_q[i]), ef.axis_step_px,
                              ef.n_orient).mask.shape[0] // 2)
    unsafe = np.pad(~flat, pad, constant_values=True)  # outside the map is unsafe
    safe = np.zeros((n, n), bool)
    for i, flat_i in enumerate(ef.idx):
        r, c = divmod(int(flat_i), n)
        k = make(int(ef.a_q[i]), int(ef.b_q[i]), int(ef.o_q[i]), ef.axis_step_px, ef.n_orient)
        w = k.mask.shape[0] // 2
        win = unsafe[r + pad - w:r + pad + w + 1, c + pad - w:c + pad + w + 1]
        safe[r, c] = not (win & k.mask).any()
    return safe
