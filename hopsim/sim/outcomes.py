"""Hop outcome names and the rule that picks one (most severe first)."""

from __future__ import annotations

# The outcome words live in hopsim.status (one vocabulary); re-exported here for the simulator's callers.
from hopsim.status import (
    COLLISION,
    HOP_OUTCOMES,
    LANDED,
    OUT_OF_BOUNDS,
    PHYSICS_ERROR,
    STUCK,
    TIME_LIMIT,
    TIPPED,
    UNSAFE_LANDING,
)

ALL_OUTCOMES = HOP_OUTCOMES
__all__ = ["ALL_OUTCOMES", "COLLISION", "LANDED", "OUT_OF_BOUNDS", "PHYSICS_ERROR", "STUCK", "TIME_LIMIT", "TIPPED",
           "UNSAFE_LANDING", "classify"]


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
