"""The ``blind`` baseline: straight at the goal at d_max (or the goal distance), no perception."""

from __future__ import annotations

import numpy as np

from hopsim.numerics import norm
from hopsim.perception.cloud import PointCloud
from hopsim.physics.ballistics import launch_speed
from hopsim.physics.launch_geometry import LaunchAttitude
from hopsim.planning.base import PLANNERS, PlanContext, PlanResult
from hopsim.planning.config import PlannerConfig
from hopsim.planning.ellipse import landing_sigma_axes
from hopsim.status import BLIND_PLANNER, OK


@PLANNERS.register(BLIND_PLANNER)
class BlindPlanner:
    """Hops toward the goal assuming flat ground (h = 0); used for the bootstrap hop too."""

    needs_cloud = False

    def __init__(self, cfg: PlannerConfig, ctx: PlanContext) -> None:
        self.cfg, self.ctx = cfg, ctx

    def plan(self, cloud: PointCloud, position: np.ndarray, goal: np.ndarray,
             attitude: LaunchAttitude | None = None, distance: float | None = None) -> PlanResult:
        delta = np.asarray(goal[:2], float) - np.asarray(position[:2], float)
        heading = float(np.arctan2(delta[1], delta[0]))
        d = float(np.clip(norm(delta), self.cfg.d_min_m, self.cfg.d_max_m)) if distance is None else distance
        g = self.ctx.gravity_mps2
        th = self.ctx.launch_angle_rad if attitude is None else float(attitude.elevation_for_azimuth(heading))
        v = float(launch_speed(d, th, g, 0.0))
        major, minor = landing_sigma_axes(np.asarray(d), np.asarray(v), th, g, np.asarray(0.0), self.ctx)
        target = np.array([position[0] + d * np.cos(heading), position[1] + d * np.sin(heading), position[2]])
        return PlanResult(OK, target, heading, v, th, float(major), float(minor),
                          ellipse_scale=self.cfg.ellipse_scale)
