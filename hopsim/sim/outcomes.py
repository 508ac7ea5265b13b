"""Hop outcome names and the rule that picks one (most severe first)."""

from __future__ import annotations

LANDED = "landed"
COLLISION = "collision"  # struck a rock face faster than physics.rock_impact_speed_mps, in flight or bouncing
TIPPED = "tipped"  # body tilt at rest > rover.max_tip_deg
UNSAFE_LANDING = "unsafe_landing"  # resting surface slope > max_slope_deg (α): bare ground, or the rock top
STUCK = "stuck"  # the launch failed (the IMU saw the push deliver under half the speed)
OUT_OF_BOUNDS = "out_of_bounds"  # left the terrain square
PHYSICS_ERROR = "physics_error"  # NaN / MuJoCo instability warnings
TIME_LIMIT = "time_limit"  # not at rest within physics.hop_time_limit_s

ALL_OUTCOMES = (LANDED, COLLISION, TIPPED, UNSAFE_LANDING, OUT_OF_BOUNDS, PHYSICS_ERROR, TIME_LIMIT, STUCK)


def classify(
    *, physics_error: bool, out_of_bounds: bool, time_limit: bool, collision: bool,
    rest_tilt_deg: float, max_tip_deg: float, rest_slope_deg: float, max_slope_deg: float, stuck: bool = False,
) -> str:
    """One outcome per hop, in order of severity. A failed launch of a rover on its feet is ``stuck``
    before the slope rule (it never flew; the mission retries it up to ``physics.max_launch_retries``)."""
    if physics_error:
        return PHYSICS_ERROR
    if out_of_bounds:
        return OUT_OF_BOUNDS
    if time_limit:
        return TIME_LIMIT
    if collision:
        return COLLISION
    if rest_tilt_deg > max_tip_deg:  # a rover lying tipped is tipped, whether or not its launch failed
        return TIPPED
    if stuck:
        return STUCK
    if rest_slope_deg > max_slope_deg:
        return UNSAFE_LANDING
    return LANDED
