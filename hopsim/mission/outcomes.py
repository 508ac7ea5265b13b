"""Mission statuses (the record's ``status``) and how a hop's physical outcome maps to them."""

from __future__ import annotations

from typing import Literal

MissionStatus = Literal[
    "reached_goal", "collision", "unsafe_landing", "tipped", "no_safe_target", "max_hops",
    "perception_failed", "out_of_bounds", "physics_error", "time_limit", "stuck",
]
MISSION_STATUSES: tuple[str, ...] = MissionStatus.__args__  # type: ignore[attr-defined]
SUCCESS = "reached_goal"

# Hop outcomes from hopsim.sim that end the mission, and the status they end it with.
# ``time_limit``: the rover never settled within physics.hop_time_limit_s (its own status, not a
# physics error). ``stuck``: a launch failed and its retries were spent (never ``perception_failed``).
FATAL_HOP_OUTCOMES: dict[str, str] = {
    "collision": "collision",
    "tipped": "tipped",
    "unsafe_landing": "unsafe_landing",
    "out_of_bounds": "out_of_bounds",
    "physics_error": "physics_error",
    "time_limit": "time_limit",
    "stuck": "stuck",
}


def status_for_hop_outcome(outcome: str) -> str | None:
    """The mission status a hop outcome ends the mission with, or None if the mission goes on."""
    return FATAL_HOP_OUTCOMES.get(outcome)
