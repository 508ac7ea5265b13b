"""Mission statuses (the record's ``status``) and how a hop's physical outcome maps to them.

The words themselves live in :mod:`hopsim.status`; this module keeps the mission's rule.
"""

from __future__ import annotations

from hopsim.status import FATAL_HOP_OUTCOMES, MISSION_STATUSES, SUCCESS, MissionStatus

__all__ = ["FATAL_HOP_OUTCOMES", "MISSION_STATUSES", "SUCCESS", "MissionStatus", "status_for_hop_outcome"]


def status_for_hop_outcome(outcome: str) -> str | None:
    """The mission status a hop outcome ends the mission with, or None if the mission goes on."""
    return FATAL_HOP_OUTCOMES.get(outcome)
