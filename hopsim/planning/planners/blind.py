"""The ``blind`` baseline: straight at the goal at d_max (or the goal distance), no perception."""

from __future__ import annotations

import numpy as np

from hopsim.perception.cloud import PointCloud
from hopsim.planning.ballistics import hop_distance_derivatives, launch_speed
from hopsim.planning.base import PLANNERS, PlanContext, PlanResult
from hopsim.planning.config import PlannerConfig


@PLANNERS.register("blind")
class BlindPlanner:
    """Hops toward the goal assuming flat ground (h = 0); used for the bootstrap hop too."""

    needs_cloud = False

    def __init__(self, cfg: PlannerConfig, ctx: PlanContext) -> None:
        self.cfg, self.ctx = cfg, ctx

    def plan(self, cloud: PointCloud, position: np.ndarray, goal: np.ndarray,
             distance: float | None = None) -> PlanResult:
        delta = np.asarray(goal[:2], float) - np.asarray(position[:2], float)
        heading = float(np.arctan2(delta[1], delta[0]))
        d = float(np.clip(np.linalg.norm(delta), self.cfg.d_min_m, self.cfg.d_max_m)) if distance is None else distance
        th, g = self.ctx.launch_angle_rad, self.ctx.gravity_mps2
        v = float(launch_speed(d, th, g, 0.0))
        dth, dv = hop_distance_derivatives(v, th, g, 0.0)
        major = float(np.sqrt((dth * self.ctx.sigma_theta_rad) ** 2 + (dv * self.ctx.sigma_speed_mps) ** 2
                              + self.ctx.sigma_position_m**2))
        minor = float(np.sqrt(d**2 * np.sin(self.ctx.sigma_theta_rad) ** 2 + self.ctx.sigma_position_m**2))
        target = np.array([position[0] + d * np.cos(heading), position[1] + d * np.sin(heading), position[2]])
        return PlanResult("ok", target, heading, v, th, major, minor)
