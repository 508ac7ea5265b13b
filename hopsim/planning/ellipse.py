"""Stage 3: per-pixel error ellipses (Eqs. 2-3) and the safe mask (Sec. III-B, Fig. 10).

A pixel is safe iff its error ellipse, drawn on the top level, covers no unsafe pixel.

Quantisation (conservative, so the kernel always contains the exact ellipse):
* semi-axes in px = (ellipse_sigma · Eq. (2)/(3) + footprint_radius_m) / px + ellipse_margin_px,
  rounded UP to a multiple of ``ellipse_axis_step_px``;
* orientation = the pixel's bearing from the rover (the range direction, mod 180°), put in one of
  ``ellipse_orientations`` bins; the bin's kernel is the UNION of the ellipse over every orientation
  in the bin (closed form below), not the ellipse at the bin centre;
* an offset is covered when the centre of the offset pixel lies in that union.
``safe_mask_naive`` evaluates exactly this per-pixel kernel with a loop; ``safe_mask`` is identical.

Fast decomposition (no loop over pixels): with D² the exact squared Euclidean distance from a pixel
to the nearest unsafe pixel, and per kernel R_out² (largest covered |o|²) and R_in² (smallest
uncovered |o|²): D² > R_out² => safe; D² < R_in² => unsafe. Only the thin band R_in² <= D² <= R_out²
is checked explicitly, per bin, and only at kernel offsets with |o|² >= R_in² (nearer offsets are
known to be clear). The distances are integers, so the comparisons are exact.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import cv2
import numpy as np

from hopsim.planning.ballistics import hop_distance_derivatives, landing_branch, launch_speed
from hopsim.planning.base import PlanContext
from hopsim.planning.config import PlannerConfig
from hopsim.planning.geometry import PolarGrids


@dataclass
class EllipseField:
    """Hop parameters and quantised ellipses of the candidate pixels (1-D, in row-major order)."""

    candidate: np.ndarray  # (n, n) bool: data, d in [d_min, d_max], reachable, ellipse < ellipse_max_m
    idx: np.ndarray  # (K,) int64, flat indices of the candidates (ascending)
    d_m: np.ndarray  # (K,) horizontal distance
    h_m: np.ndarray  # (K,) z_launch - z_pixel
    speed_mps: np.ndarray  # (K,) launch speed reaching the pixel (Eq. 1 inverted)
    major_m: np.ndarray  # (K,) Eq. (2), 1 σ, without footprint or margin
    minor_m: np.ndarray  # (K,) Eq. (3)
    a_q: np.ndarray  # (K,) int32, quantised range semi-axis in units of axis_step_px
    b_q: np.ndarray  # (K,) int32, quantised cross-range semi-axis, same units
    o_q: np.ndarray  # (K,) int32, orientation bin
    axis_step_px: float
    n_orient: int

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


@lru_cache(maxsize=8)
def _ring_orientation(n_px: int, half_size_m: float, n_orient: int) -> np.ndarray:
    """(n, n) orientation bins of every pixel (static: the image is rover-centred and goal-up)."""
    from hopsim.planning.geometry import polar_grids

    ob = orientation_bin(polar_grids(n_px, half_size_m).bearing_rad, n_orient)
    ob.setflags(write=False)
    return ob


def ellipse_field(height: np.ndarray, valid: np.ndarray, polar: PolarGrids, px_m: float, z_launch: float,
                  cfg: PlannerConfig, ctx: PlanContext) -> EllipseField:
    """Eqs. (1)-(3) at every pixel of the annulus, then the conservative quantisation."""
    n = height.shape[0]
    ring_idx = _ring_index(n, n * px_m / 2.0, cfg.d_min_m, cfg.d_max_m)
    ring_idx = ring_idx[valid.ravel()[ring_idx]]
    d = polar.dist_m.ravel()[ring_idx]
    h = z_launch - height.ravel()[ring_idx].astype(np.float64)
    th, g = ctx.launch_angle_rad, ctx.gravity_mps2
    v = launch_speed(d, th, g, h)
    with np.errstate(invalid="ignore", divide="ignore"):
        dth, dv = hop_distance_derivatives(v, th, g, h, landing_branch(d, v, th, g))
        major = np.sqrt((dth * ctx.sigma_theta_rad) ** 2 + (dv * ctx.sigma_speed_mps) ** 2
                        + ctx.sigma_position_m**2)
    minor = np.sqrt(d**2 * np.sin(ctx.sigma_theta_rad) ** 2 + ctx.sigma_position_m**2)
    s, foot = cfg.ellipse_sigma, cfg.footprint_radius_m
    ok = np.isfinite(v) & np.isfinite(major)
    ok &= (s * np.where(ok, major, 0.0) + foot <= cfg.ellipse_max_m) & (s * minor + foot <= cfg.ellipse_max_m)
    idx, d, h, v, major, minor = ring_idx[ok], d[ok], h[ok], v[ok], major[ok], minor[ok]

    step = cfg.ellipse_axis_step_px

    def quant(axis_m: np.ndarray) -> np.ndarray:
        px = (s * axis_m + foot) / px_m + cfg.ellipse_margin_px
        return np.maximum(np.ceil(px / step), 1).astype(np.int32)  # round UP: conservative

    cand = np.zeros(n * n, bool)
    cand[idx] = True
    o_q = _ring_orientation(n, n * px_m / 2.0, cfg.ellipse_orientations).ravel()[idx]
    return EllipseField(cand.reshape(n, n), idx, d, h, v, major, minor, quant(major), quant(minor), o_q,
                        step, cfg.ellipse_orientations)


@lru_cache(maxsize=8)
def _ring_index(n_px: int, half_size_m: float, d_min: float, d_max: float) -> np.ndarray:
    """Flat indices of the pixels whose centre lies in [d_min, d_max] (static per config)."""
    from hopsim.planning.geometry import polar_grids

    d = polar_grids(n_px, half_size_m).dist_m.ravel()
    out = np.flatnonzero((d >= d_min) & (d <= d_max))
    out.setflags(write=False)
    return out


def orientation_bin(bearing_rad: np.ndarray, n_orient: int) -> np.ndarray:
    """Bin of the range direction in image (col, row) coordinates, mod π (ellipses are symmetric).

    A pixel at bearing β (clockwise from image up) lies along (sin β, -cos β) in (col, row).
    """
    psi = np.mod(np.arctan2(-np.cos(bearing_rad), np.sin(bearing_rad)), np.pi)
    return (np.rint(psi / (np.pi / n_orient)).astype(np.int64) % n_orient).astype(np.int32)


@dataclass(frozen=True)
class Kernel:
    """Covered offsets of one (a_q, b_q, o_q) bin."""

    dy: np.ndarray  # (K,) int, row offsets
    dx: np.ndarray  # (K,) int, column offsets
    r2: np.ndarray  # (K,) int, dy² + dx²
    r_in2: int  # smallest |o|² of an uncovered offset
    r_out2: int  # largest |o|² of a covered offset
    mask: np.ndarray  # (2w+1, 2w+1) bool, the kernel image (centre = offset 0)


@lru_cache(maxsize=8192)
def kernel(a_q: int, b_q: int, o_q: int, axis_step_px: float, n_orient: int) -> Kernel:
    """The union over the orientation bin of the ellipse with semi-axes (a, b) px.

    For an offset at angle Δ from the ellipse axis, ρ² (cos²Δ/a² + sin²Δ/b²) is monotone in sin²Δ,
    so over orientations within ±δ of the bin centre its minimum is at Δ - δ (a >= b) or Δ + δ
    (a < b), clamped to [0, π/2]: the offset is covered iff that minimum is <= 1.
    """
    a, b = a_q * axis_step_px, b_q * axis_step_px
    w = int(np.ceil(max(a, b))) + 1
    dy, dx = np.mgrid[-w:w + 1, -w:w + 1]
    phi = o_q * np.pi / n_orient
    delta = np.pi / (2 * n_orient)
    t = np.mod(np.arctan2(dy, dx) - phi, np.pi)
    ang = np.minimum(t, np.pi - t)  # in [0, π/2]
    ang = np.clip(ang - delta, 0.0, None) if a >= b else np.clip(ang + delta, None, np.pi / 2)
    r2 = dy * dy + dx * dx
    mask = r2 * (np.cos(ang) ** 2 / a**2 + np.sin(ang) ** 2 / b**2) <= 1.0
    mask[w, w] = True
    r_in2 = int(r2[~mask].min())
    r_out2 = int(r2[mask].max())
    for arr in (dy, dx, r2, mask):
        arr.setflags(write=False)
    return Kernel(dy[mask], dx[mask], r2[mask], r_in2, r_out2, mask)


@dataclass
class SafeMask:
    """The safe mask and how much work the exact band check needed."""

    safe: np.ndarray  # (n, n) bool
    stats: dict[str, int] = field(default_factory=dict)


def _sq_distance_to_unsafe(flat_win: np.ndarray) -> np.ndarray:
    """Squared distance (float64) from each pixel to the nearest non-flat pixel of the window.

    DIST_MASK_PRECISE is OpenCV's exact Euclidean transform (pixels beyond the window's edge count
    as flat). The true value is an integer and float32 sqrt keeps its square within far less than
    ±0.5 at these sizes, so comparisons against integers ± 0.5 are exact.
    """
    dist = cv2.distanceTransform(flat_win.view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    d = dist.astype(np.float64)
    return d * d


def safe_mask(flat: np.ndarray, ef: EllipseField, *, chunk: int = 1 << 21) -> SafeMask:
    """Candidates whose quantised ellipse covers only flat pixels (outside the map counts unsafe)."""
    n = flat.shape[0]
    keep = flat.ravel()[ef.idx]  # an unsafe pixel is covered by its own ellipse (offset 0)
    safe = np.zeros((n, n), bool)
    if not keep.any():
        return SafeMask(safe, {"candidates": 0, "bins": 0, "band": 0})
    rows, cols = np.divmod(ef.idx[keep], n)
    a, b, o = ef.a_q[keep], ef.b_q[keep], ef.o_q[keep]
    # Dense bin keys: a lookup table instead of np.unique (a sort of ~10^5 keys).
    nb, no = int(b.max()) + 1, ef.n_orient
    key = (a.astype(np.int64) * nb + b) * no + o
    present = np.flatnonzero(np.bincount(key))
    kernels = [kernel(int(k // (nb * no)), int(k // no % nb), int(k % no), ef.axis_step_px, no) for k in present]
    # Dense per-key tables: one gather per pixel for each of (kernel id, R_in², R_out²).
    lut = np.zeros((3, int(present[-1]) + 1), np.int64)
    lut[:, present] = [np.arange(present.size), [k.r_in2 for k in kernels], [k.r_out2 for k in kernels]]
    kid, r_in2, r_out2 = lut[:, key]
    pad = int(np.ceil(np.sqrt(max(k.r_out2 for k in kernels)))) + 1
    flat_pad = np.pad(flat, pad, constant_values=False)
    # The distance transform only needs the candidates' bounding box plus every kernel's reach: an
    # unsafe pixel beyond it is farther than R_out from every candidate, so either way it is "safe".
    r0, r1 = int(rows.min()), int(rows.max()) + 2 * pad + 1
    c0, c1 = int(cols.min()), int(cols.max()) + 2 * pad + 1
    d2 = _sq_distance_to_unsafe(flat_pad[r0:r1, c0:c1])[rows + pad - r0, cols + pad - c0]
    sure = d2 > r_out2 + 0.5
    safe[rows[sure], cols[sure]] = True
    band = np.flatnonzero((d2 > r_in2 - 0.5) & ~sure)

    wp = n + 2 * pad
    unsafe_flat = ~flat_pad.ravel()
    p_flat = (rows[band] + pad) * wp + (cols[band] + pad)
    order = np.argsort(kid[band], kind="stable")
    band, p_flat, bkid = band[order], p_flat[order], kid[band][order]
    starts = np.flatnonzero(np.r_[True, bkid[1:] != bkid[:-1]]) if band.size else np.zeros(0, np.int64)
    ends = np.r_[starts[1:], band.size][: starts.size]
    for s0, s1 in zip(starts, ends, strict=True):
        k = kernels[bkid[s0]]
        ring = k.r2 >= k.r_in2  # nearer offsets hold no unsafe pixel for any band pixel of this bin
        offs = (k.dy[ring] * wp + k.dx[ring]).astype(np.int64)
        step = max(1, chunk // max(offs.size, 1))
        for c0 in range(s0, s1, step):
            c1 = min(c0 + step, s1)
            hit = unsafe_flat[p_flat[c0:c1, None] + offs[None, :]].any(axis=1)
            sel = band[c0:c1][~hit]
            safe[rows[sel], cols[sel]] = True
    return SafeMask(safe, {"candidates": int(rows.size), "bins": len(kernels), "band": int(band.size)})


def safe_mask_naive(flat: np.ndarray, ef: EllipseField) -> np.ndarray:
    """Reference: for each candidate pixel, test its quantised kernel window directly (slow)."""
    n = flat.shape[0]
    pad = 0
    for i in range(ef.idx.size):
        pad = max(pad, kernel(int(ef.a_q[i]), int(ef.b_q[i]), int(ef.o_q[i]), ef.axis_step_px,
                              ef.n_orient).mask.shape[0] // 2)
    unsafe = np.pad(~flat, pad, constant_values=True)  # outside the map is unsafe
    safe = np.zeros((n, n), bool)
    for i, flat_i in enumerate(ef.idx):
        r, c = divmod(int(flat_i), n)
        k = kernel(int(ef.a_q[i]), int(ef.b_q[i]), int(ef.o_q[i]), ef.axis_step_px, ef.n_orient)
        w = k.mask.shape[0] // 2
        win = unsafe[r + pad - w:r + pad + w + 1, c + pad - w:c + pad + w + 1]
        safe[r, c] = not (win & k.mask).any()
    return safe
