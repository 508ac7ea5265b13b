"""Ground-truth evaluation of a hop's plan (the simulator knows the terrain; the rover does not)."""

from __future__ import annotations

from typing import Any

import numpy as np

from hopsim.config import ScenarioConfig
from hopsim.evaluation.scoring import score_plan, truth_on_plan_grid
from hopsim.mapping.fused import FusedMap
from hopsim.perception.cloud import PointCloud
from hopsim.perception.metrics import annulus_coverage
from hopsim.planning.base import PlanResult
from hopsim.terrain.types import Terrain


def map_metrics(cfg: ScenarioConfig, fused: FusedMap, flight: PointCloud, frame_offset: np.ndarray | None,
                rest_true: np.ndarray) -> dict[str, Any]:
    """The fused map's size and its cover of the next hop's annulus against the flight's own cloud.

    Both in the true frame through the newest flight's ``frame_offset`` (the older flights' own offsets
    differ by their relative error: a few cm to dm, below the 0.25 m reach of a covered cell).
    """
    off = np.zeros(3) if frame_offset is None else np.asarray(frame_offset, float)
    d_min, d_max = cfg.planner.d_min_m, cfg.planner.d_max_m
    out: dict[str, Any] = {"map_points": len(fused), "map_bytes": fused.nbytes, "map_hops": len(fused.hops())}
    out["annulus_coverage_flight"] = annulus_coverage(flight.points - off, rest_true, d_min, d_max)
    out["annulus_coverage_map"] = annulus_coverage(fused.cloud.points - off, rest_true, d_min, d_max)
    return out


def score_hop_plan(plan: PlanResult, terrain: Terrain, cfg: ScenarioConfig, footprint_radius_m: float,
                   frame_offset: np.ndarray | None = None) -> dict[str, Any]:
    """False-alarm and miss rates of the planner's masks and whether its target is truly safe.

    Empty for planners without a map (``blind``). Scored like a lander's hazard detection: the
    terrain's ground-truth safety map (slope at the footprint <= α, no rock under the footprint; the
    footprint is the shell's, ``footprint_radius_m``, the same the planner and the judge use),
    registered on the map through ``frame_offset`` (map = true + offset; that of the cloud planned on).
    """
    if plan.geometry is None or "safe" not in plan.maps:
        return {}
    truth, known = truth_on_plan_grid(terrain, plan, cfg.planner.max_slope_deg, 2.0 * footprint_radius_m,
                                      frame_offset=frame_offset)
    return score_plan(plan, truth, known)
