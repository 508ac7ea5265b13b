"""Hop outcome names and the rule that picks one (most severe first)."""

from __future__ import annotations

LANDED = "landed"
COLLISION = "collision"  # touched a rock during the flight (before the first ground touchdown)
TIPPED = "tipped"  # body tilt at rest > rover.max_tip_deg
UNSAFE_LANDING = "unsafe_landing"  # resting ground slope > max_slope_deg (α)
OUT_OF_BOUNDS = "out_of_bounds"  # left the terrain square
PHYSICS_ERROR = "physics_error"  # NaN / MuJoCo instability warnings
TIME_LIMIT = "time_limit"  # not at rest within physics.hop_time_limit_s

ALL_OUTCOMES = (LANDED, COLLISION, TIPPED, UNSAFE_LANDING, OUT_OF_BOUNDS, PHYSICS_ERROR, TIME_LIMIT)
FAILURES = frozenset(ALL_OUTCOMES) - {LANDED}


def classify(
    *, physics_error: bool, out_of_bounds: bool, time_limit: bool, collision: bool,
    rest_tilt_deg: float, max_tip_deg: float, rest_slope_deg: float, max_slope_deg: float,
) -> str:
    """One outcome per hop, in order of severity."""
    if physics_error:
        return PHYSICS_ERROR
    if out_of_bounds:
        return OUT_OF_BOUNDS
    if time_limit:
        return TIME_LIMIT
    if collision:
        return COLLISION
    if rest_tilt_deg > max_tip_deg:
        return TIPPED
    if rest_slope_deg > max_slope_deg:
        return UNSAFE_LANDING
    return LANDED
