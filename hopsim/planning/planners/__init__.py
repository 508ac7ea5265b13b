"""Importing this package registers every planner."""

from hopsim.planning.planners import blind, normal, protrusion  # noqa: F401
