"""Importing this package registers every planner."""

from hopsim.planning.planners import blind  # noqa: F401
