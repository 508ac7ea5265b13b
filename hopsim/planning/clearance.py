"""Stage 3b: does the flight to a target clear the ground between? (not in the paper).

The paper checks only the landing site. On rugged ground a crater rim, a bench edge or a rock on the
way meets the parabola first: the rover then comes down metres short of its target, outside the
ellipse the planner kept clear (measured on ``crater-field``: 6 of 200 planned hops, 2–7 m short).
A target is kept only if the CoG's parabola stays ``planner.flight_path.clearance_m`` above the map's
highest point within ``planner.flight_path.corridor_m`` of the path, sampled every ≤ 2·corridor along it.

Where the check starts and stops: the first ``corridor`` + 0.1 m is the rover's own launch site, and
the last stretch before the target (the cleared ellipse's along-range semi-axis) is the landing
site the safe mask already judges (its slope is ≤ α, below the descent, so the parabola meets it
there, as intended). Pixels without data count as clear: the map cannot tell, and treating them as
walls would drop most targets behind a gap in the reconstruction.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from hopsim.planning.config import PlannerConfig
from hopsim.planning.ellipse import EllipseField

_CHUNK = 8192  # candidates per pass
LAUNCH_SITE_EXTRA_M = 0.1  # beyond the corridor radius: the ground the rover stands on and pushes from


@dataclass
class FlightClearance:
    """Which candidate targets the flight reaches without meeting the map's ground."""

    clear: np.ndarray  # (n, n) bool: True where a candidate's path clears (False elsewhere)
    n_checked: int  # candidates checked
    n_blocked: int  # of which the path meets the ground


def flight_clearance(height: np.ndarray, valid: np.ndarray, ef: EllipseField, px_m: float, z_cog_launch: float,
                     gravity_mps2: float, cfg: PlannerConfig, check: np.ndarray | None = None) -> FlightClearance:
    """Check the ballistic path (speed and elevation of ``ef``) from the image centre to each candidate.

    ``z_cog_launch`` is the CoG height the flight starts from (the position estimate); ``check``
    (optional (n, n) bool) restricts the work to those candidates (e.g. the safe ones).
    """
    n = height.shape[0]
    clear = np.zeros(n * n, bool)
    sel = np.arange(ef.idx.size) if check is None else np.flatnonzero(check.ravel()[ef.idx])
    if sel.size == 0:
        return FlightClearance(clear.reshape(n, n), 0, 0)
    corridor_px = max(int(np.ceil(cfg.flight_path.corridor_m / px_m)), 1)
    ground = np.where(valid, height, -np.inf).astype(np.float32)
    # the highest ground within the corridor's radius of each point (a square: conservative)
    ground_max = cv2.dilate(ground, np.ones((2 * corridor_px + 1, 2 * corridor_px + 1), np.uint8))
    n_samples = max(int(np.ceil(cfg.d_max_m / (2 * cfg.flight_path.corridor_m))), 2)
    frac = np.linspace(0.0, 1.0, n_samples)
    n_blocked = 0
    # In chunks of candidates: the (K, S) temporaries stay in cache (x2 faster than one pass at 10^5 K).
    for lo in range(0, sel.size, _CHUNK):
        idx = ef.idx[sel[lo:lo + _CHUNK]]
        blocked = _blocked(idx, ef, sel[lo:lo + _CHUNK], ground_max, frac, px_m, z_cog_launch, gravity_mps2, cfg, n)
        clear[idx[~blocked]] = True
        n_blocked += int(blocked.sum())
    return FlightClearance(clear.reshape(n, n), int(sel.size), n_blocked)


def _blocked(idx: np.ndarray, ef: EllipseField, sel: np.ndarray, ground_max: np.ndarray, frac: np.ndarray,
             px_m: float, z_cog_launch: float, gravity_mps2: float, cfg: PlannerConfig, n: int) -> np.ndarray:
    """(K,) bool: the path to each candidate ``idx`` (ellipse-field entries ``sel``) meets the ground."""
    d, v, th = ef.d_m[sel], ef.speed_mps[sel], ef.theta_rad[sel]
    # end of the checked stretch: the cleared ellipse's along-range extent before the target
    landing_px = ef.a_q[sel] * ef.axis_step_px
    x0 = cfg.flight_path.corridor_m + LAUNCH_SITE_EXTRA_M
    x1 = d - landing_px * px_m
    x = x0 + np.maximum(x1 - x0, 0.0)[:, None] * frac[None, :]  # (K, S) m along the path
    z = z_cog_launch + x * np.tan(th)[:, None] - gravity_mps2 * x**2 / (2 * (v * np.cos(th))[:, None] ** 2)
    rows, cols = np.divmod(idx, n)
    half = n / 2.0
    t = x / d[:, None]  # the path is the straight image line from the centre to the pixel centre
    rr = np.clip((half + t * (rows[:, None] + 0.5 - half)).astype(np.int64), 0, n - 1)
    cc = np.clip((half + t * (cols[:, None] + 0.5 - half)).astype(np.int64), 0, n - 1)
    below = z - cfg.flight_path.clearance_m < ground_max[rr, cc]
    return (below & (x1 > x0)[:, None]).any(axis=1)
