"""The mission's planners: the scenario's planner cut at a near goal, and the recovery re-plan.

The recovery rule (``mission.recovery``; docs/usage.md): when the planner finds no safe target in its
annulus d_min..d_max, the mission does not end there if known safe ground lies nearer. The same planner
(the same flat-area criterion, ellipse and flight-path check, so a comparison of criteria still isolates
the criterion) plans again over ``mission.short_hop_min_m``..d_max. Its selection still prefers the
longest hop toward the goal, so a recovery hop is the longest safe hop short of the ring; the body-fixed
camera films along that heading, and the next map sees the ring it could not. Only when that re-plan
finds nothing either does the hop end the mission ``no_safe_target``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hopsim.config import ScenarioConfig
from hopsim.numerics import norm
from hopsim.perception.cloud import PointCloud
from hopsim.physics.launch_geometry import LaunchAttitude
from hopsim.planning.base import PlanContext, PlanResult
from hopsim.planning.factory import NamedPlanner, make_planner
from hopsim.status import OK


class GoalAwarePlanners:
    """The scenario's planner, and copies whose annulus fits a near goal.

    The selection map prefers long hops (Eq. 5); once the goal is within d_max the rover should land at
    the goal rather than past it. ``mission.goal_approach``:

    * ``cut`` (before 2026-12-21): the annulus is cut at the goal distance, d_min..max(dist, d_min + 0.5).
      Within ~3 m of the goal that ring is half a metre wide: of the normal planner's 17 oracle missions
      that ended ``no_safe_target`` on seeds 100-105 (9 scenarios, last-flight and fused maps), 15 ended
      there, 2.2-3.3 m from the goal.
    * ``disk``: the annulus reaches to dist + r/2 (r the goal radius) and from d_min, or from dist - r/2
      when the goal is that close (no shorter than ``mission.short_hop_min_m``): it holds the inner half
      of the goal disk, and the selection's preference for long hops toward the goal aims at that half's
      far side, so a landing error up to r/2 still ends in the disk.
    """

    def __init__(self, cfg: ScenarioConfig, ctx: PlanContext) -> None:
        self.cfg, self.ctx = cfg, ctx
        self.base = make_planner(cfg.planner, ctx)
        self._copies: dict[tuple[float, float], NamedPlanner] = {}

    def _copy(self, d_min: float, d_max: float) -> NamedPlanner:
        pc = self.cfg.planner
        if (d_min, d_max) == (pc.d_min_m, pc.d_max_m):
            return self.base
        if (d_min, d_max) not in self._copies:
            self._copies[d_min, d_max] = make_planner(pc.model_copy(update={"d_min_m": d_min, "d_max_m": d_max}),
                                                      self.ctx)
        return self._copies[d_min, d_max]

    def annulus(self, position: np.ndarray, goal: np.ndarray, d_min: float | None = None) -> tuple[float, float]:
        """The landing distances a hop from ``position`` searches (d_min: default planner.d_min_m)."""
        pc, mc = self.cfg.planner, self.cfg.mission
        d_min = pc.d_min_m if d_min is None else d_min
        dist = norm(goal - position[:2])
        if dist >= pc.d_max_m:
            return d_min, pc.d_max_m
        if mc.goal_approach == "cut":
            return d_min, round(max(dist, pc.d_min_m + 0.5), 1)  # 0.1 m steps keep the cache small
        half = 0.5 * self.cfg.goal.radius_m
        lo = round(min(d_min, max(mc.short_hop_min_m, dist - half)), 1)
        hi = round(min(pc.d_max_m, max(dist + half, lo + 0.5)), 1)
        return lo, hi

    def for_goal(self, position: np.ndarray, goal: np.ndarray, d_min: float | None = None) -> NamedPlanner:
        """The planner for a hop from ``position`` (its annulus: :meth:`annulus`)."""
        return self._copy(*self.annulus(position, goal, d_min))


@dataclass(frozen=True)
class MissionPlan:
    """A hop's plan, and why it is a recovery hop (None for an ordinary one)."""

    plan: PlanResult
    recovery: str | None = None


def plan_with_recovery(planners: GoalAwarePlanners, cloud: PointCloud, position: np.ndarray, goal: np.ndarray,
                       attitude: LaunchAttitude) -> MissionPlan:
    """The planner's target; if it has none and ``mission.recovery`` is on, the recovery re-plan's."""
    plan = planners.for_goal(position, goal).plan(cloud, position, goal, attitude)
    mc, pc = planners.cfg.mission, planners.cfg.planner
    if plan.status == OK or not mc.recovery or mc.short_hop_min_m >= pc.d_min_m:
        return MissionPlan(plan)
    retry = planners.for_goal(position, goal, d_min=mc.short_hop_min_m).plan(cloud, position, goal, attitude)
    if retry.status != OK:
        return MissionPlan(plan)  # nothing safe nearer either: the ring's own reason stands
    why = (f"no safe target in {pc.d_min_m:g}-{pc.d_max_m:g} m ({plan.reason}); the longest safe hop from "
           f"{mc.short_hop_min_m:g} m")
    return MissionPlan(retry, why)
