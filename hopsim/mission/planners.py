"""The mission's planners: the scenario's planner cut at a near goal, and the recovery re-plan.

The recovery rule (``mission.recovery``; docs/usage.md): when the planner finds no safe target in its
annulus d_min..d_max, the mission does not end there if known safe ground lies nearer. The same planner
(the same flat-area criterion, ellipse and flight-path check, so a comparison of criteria still isolates
the criterion) plans again over ``mission.recovery_min_hop_m``..d_max. Its selection still prefers the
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
    """The scenario's planner, and copies with d_max shortened so as not to overshoot a near goal.

    The selection map prefers long hops (Eq. 5); once the goal is within d_max the rover should
    land at the goal rather than past it, so the annulus is cut at the goal distance.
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

    def for_goal(self, position: np.ndarray, goal: np.ndarray, d_min: float | None = None) -> NamedPlanner:
        """The planner for a hop from ``position`` (annulus from ``d_min``, default planner.d_min_m)."""
        pc = self.cfg.planner
        d_min = pc.d_min_m if d_min is None else d_min
        dist = norm(goal - position[:2])
        d_max = pc.d_max_m if dist >= pc.d_max_m else round(max(dist, pc.d_min_m + 0.5), 1)  # 0.1 m steps
        return self._copy(d_min, d_max)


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
    if plan.status == OK or not mc.recovery or mc.recovery_min_hop_m >= pc.d_min_m:
        return MissionPlan(plan)
    retry = planners.for_goal(position, goal, d_min=mc.recovery_min_hop_m).plan(cloud, position, goal, attitude)
    if retry.status != OK:
        return MissionPlan(plan)  # nothing safe nearer either: the ring's own reason stands
    why = (f"no safe target in {pc.d_min_m:g}-{pc.d_max_m:g} m ({plan.reason}); the longest safe hop from "
           f"{mc.recovery_min_hop_m:g} m")
    return MissionPlan(retry, why)
