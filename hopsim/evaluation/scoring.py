"""Ground-truth scoring of a plan: how well the planner's masks and target match the true terrain.

The truth (``hopsim.terrain.groundtruth.safety_map``) is a world-aligned grid; :func:`truth_on_plan_grid`
resamples it onto the planner's goal-up top level through the result's :class:`MapGeometry`.
The planner's map lives in the frame of the cloud it was given, which is anchored on the rover's
position *estimate*, not on the truth: map coordinates = true coordinates + the map frame's offset.
The truth is therefore sampled at (map coordinate - offset), so that the score measures the planner's
masks and not the localisation error (which the mission records separately).
Rates are computed over the candidate annulus d_min <= d <= d_max only (elsewhere the planner
does not decide anything):
  false-alarm rate = (planner unsafe and truly safe) / truly safe
  miss rate        = (planner safe and truly unsafe) / truly unsafe
for the flat mask (the per-pixel criterion that differs between planners) and for the safe mask
(after the error-ellipse test).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hopsim.planning.base import PlanResult
from hopsim.planning.geometry import MapGeometry, polar_grids
from hopsim.status import OK
from hopsim.terrain.groundtruth import safety_map


def _geometry(result: PlanResult) -> MapGeometry:
    if result.geometry is None:
        raise ValueError("the plan has no map geometry (only the image planners can be scored)")
    return result.geometry


def resample_to_plan_grid(values: np.ndarray, xs: np.ndarray, ys: np.ndarray,
                          geom: MapGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Nearest-neighbour sample of a world grid (``values[i, j]`` at (xs[j], ys[i]), uniform
    spacing) at every planner pixel centre; returns (values on the plan grid, known mask)."""
    x, y = geom.pixel_centers_world()
    dx, dy = (xs[-1] - xs[0]) / max(len(xs) - 1, 1), (ys[-1] - ys[0]) / max(len(ys) - 1, 1)
    j = np.rint((x - xs[0]) / dx).astype(np.int64)
    i = np.rint((y - ys[0]) / dy).astype(np.int64)
    known = (i >= 0) & (i < values.shape[0]) & (j >= 0) & (j < values.shape[1])
    out = np.zeros((geom.n_px, geom.n_px), values.dtype)
    out[known] = values[i[known], j[known]]
    return out, known


def truth_on_plan_grid(terrain: Any, result: PlanResult, max_slope_deg: float, footprint_m: float, *,
                       frame_offset: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Ground-truth safety on ``result``'s top-level grid: (safe, known).

    ``frame_offset`` ((2,) or (3,), m; only x and y matter for a safety mask) places the map frame
    in the world: map coordinates = true coordinates + offset (e.g. the launch estimate minus the
    true launch CoG of the flight that made the cloud). None means the map frame is the true one.
    The world-aligned truth square is made √2 larger than the plan square, at the same pixel size,
    so that it covers the rotated plan image whatever the goal direction.
    """
    geom = _geometry(result)
    off = np.zeros(2) if frame_offset is None else np.asarray(frame_offset, float).ravel()[:2]
    if off.shape != (2,) or not np.all(np.isfinite(off)):
        raise ValueError(f"frame_offset must be a finite (2,) or (3,) vector, got {frame_offset!r}")
    half = geom.half_size_m * np.sqrt(2.0)
    n = int(np.ceil(geom.n_px * np.sqrt(2.0)))
    sm = safety_map(terrain, tuple(geom.center_xy - off), half, n, max_slope_deg, footprint_m)
    # The truth pixel at true (xs[j], ys[i]) sits at (xs[j], ys[i]) + offset in the map frame.
    return resample_to_plan_grid(sm.safe, sm.xs + off[0], sm.ys + off[1], geom)


def ellipse_pixels(geom: MapGeometry, row: int, col: int, a_px: float, b_px: float) -> np.ndarray:
    """(n, n) bool: pixel centres inside the ellipse centred on (row, col), semi-axis ``a_px`` along
    the pixel's range direction and ``b_px`` across it (exact orientation, no quantisation)."""
    n = geom.n_px
    w = int(np.ceil(max(a_px, b_px))) + 1
    r0, r1, c0, c1 = max(row - w, 0), min(row + w + 1, n), max(col - w, 0), min(col + w + 1, n)
    rr, cc = np.mgrid[r0:r1, c0:c1]
    ux, uy = col + 0.5 - n / 2, row + 0.5 - n / 2  # range direction (col, row)
    norm = np.hypot(ux, uy) or 1.0
    ux, uy = ux / norm, uy / norm
    dx, dy = cc - col, rr - row
    along, across = dx * ux + dy * uy, -dx * uy + dy * ux
    out = np.zeros((n, n), bool)
    out[r0:r1, c0:c1] = (along / max(a_px, 1e-9)) ** 2 + (across / max(b_px, 1e-9)) ** 2 <= 1.0
    return out


def _rates(pred_safe: np.ndarray, truth: np.ndarray, region: np.ndarray) -> dict[str, float]:
    t, p = truth[region], pred_safe[region]
    n_safe, n_unsafe = int(t.sum()), int((~t).sum())
    fa, miss = int((~p & t).sum()), int((p & ~t).sum())
    return {"false_alarm_rate": fa / n_safe if n_safe else 0.0, "miss_rate": miss / n_unsafe if n_unsafe else 0.0,
            "false_alarms": fa, "misses": miss, "truly_safe_px": n_safe, "truly_unsafe_px": n_unsafe}


def score_plan(result: PlanResult, safety: np.ndarray, known: np.ndarray | None = None) -> dict[str, Any]:
    """Score ``result`` against the truth ``safety`` (bool, the planner's top-level grid).

    ``known`` (default all) limits the comparison to pixels where the truth is defined. The target
    is truly safe when no truly-unsafe (or unknown) pixel centre lies within its cleared ellipse
    (k·σ, k = ``result.ellipse_scale``; the truth already includes the footprint).
    """
    geom = _geometry(result)
    if safety.shape != (geom.n_px, geom.n_px):
        raise ValueError(f"truth grid {safety.shape} != planner grid {(geom.n_px, geom.n_px)}")
    known = np.ones_like(safety, bool) if known is None else known
    assert result.d_range_m is not None  # an image planner's result (it has a geometry)
    d_min, d_max = result.d_range_m
    d = polar_grids(geom.n_px, geom.half_size_m).dist_m
    region = known & (d >= d_min) & (d <= d_max)
    truth = safety.astype(bool)
    flat = _rates(result.maps["flat"], truth, region)
    # the landing-site mask (before the flight-path check, which the truth's site safety cannot judge)
    safe = _rates(result.maps.get("landing_site_safe", result.maps["safe"]), truth, region)
    out: dict[str, Any] = {**flat, "safe_mask": safe, "annulus_px": int(region.sum()), "status": result.status}
    if result.status == OK:
        assert result.target_pixel is not None
        r, c = result.target_pixel
        a = result.ellipse_scale * result.ellipse_major_m / geom.px_m
        b = result.ellipse_scale * result.ellipse_minor_m / geom.px_m
        inside = ellipse_pixels(geom, r, c, a, b)
        out["target_pixel_safe"] = bool(truth[r, c] and known[r, c])
        out["target_truly_safe"] = bool(np.all(truth[inside] & known[inside]))
        out["target_unsafe_px_in_ellipse"] = int((inside & ~(truth & known)).sum())
    return out
