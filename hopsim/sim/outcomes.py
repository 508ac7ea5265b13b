"""Hop outcome names and the rule that picks one (most severe first)."""

from __future__ import annotations

LANDED = "landed"
COLLISION = "collision"  # struck a rock face faster than physics.rock_impact_speed_mps, in flight or bouncing
TIPPED = "tipped"  # body tilt at rest > rover.max_tip_deg
UNSAFE_LANDING = "unsafe_landing"  # resting surface slope > max_slope_deg (α): bare ground, or the rock top
STUCK = "stuck"  # the launch failed (the IMU saw no free fall) and the retries are spent
OUT_OF_BOUNDS = "out_of_bounds"  # left the terrain square
PHYSICS_ERROR = "physics_error"  # NaN / MuJoCo instability warnings
TIME_LIMIT = "time_limit"  # not at rest within physics.hop_time_limit_s

ALL_OUTCOMES = (LANDED, COLLISION, TIPPED, UNSAFE_LANDING, OUT_OF_BOUNDS, PHYSICS_ERROR, TIME_LIMIT, STUCK)
FAILURES = frozenset(ALL_OUTCOMES) - {LANDED}


def classify(
    *, physics_error: bool, out_of_bounds: bool, time_limit: bool, collision: bool,
    rest_tilt_deg: float, max_tip_deg: float, rest_slope_deg: float, max_slope_deg: float, stuck: bool = False,
) -> str:
    """One outcome per hop, in order of severity (a failed launch is ``stuck`` before any landing rule:
    the rover never flew; the mission may retry it)."""
    if physics_error:
        return PHYSICS_ERROR
    if out_of_bounds:
        return OUT_OF_BOUNDS
    if time_limit:
        return TIME_LIMIT
    if collision:
        return COLLISION
    if stuck:
        return STUCK
    if rest_tilt_deg > max_tip_deg:
        return TIPPED
    if rest_slope_deg > max_slope_deg:
        return UNSAFE_LANDING
    return LANDED
