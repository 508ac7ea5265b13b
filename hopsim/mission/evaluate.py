"""Ground-truth evaluation of a hop's plan (the simulator knows the terrain; the rover does not)."""

from __future__ import annotations

from typing import Any

import numpy as np

from hopsim.config import ScenarioConfig
from hopsim.evaluation.scoring import score_plan, truth_on_plan_grid
from hopsim.planning.base import PlanResult
from hopsim.sim.hop import FOOTPRINT_M
from hopsim.terrain.types import Terrain


def score_hop_plan(plan: PlanResult, terrain: Terrain, cfg: ScenarioConfig,
                   frame_offset: np.ndarray | None = None) -> dict[str, Any]:
    """False-alarm and miss rates of the planner's masks and whether its target is truly safe.

    Empty for planners without a map (``blind``). Scored like a lander's hazard detection: the
    terrain's ground-truth safety map (slope at the footprint <= α, no rock under the footprint),
    registered on the map through ``frame_offset`` (map = true + offset; that of the cloud planned on).
    """
    if plan.geometry is None or "safe" not in plan.maps:
        return {}
    truth, known = truth_on_plan_grid(terrain, plan, cfg.planner.max_slope_deg, FOOTPRINT_M,
                                      frame_offset=frame_offset)
    return score_plan(plan, truth, known, ellipse_sigma=cfg.planner.ellipse_sigma,
                      footprint_radius_m=cfg.planner.footprint_radius_m)
