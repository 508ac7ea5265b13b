"""``hopsim plan``: run one planner on a PLY cloud and write plan.json plus the figures.

The argparse wrapper lives in the CLI; this module holds the logic so it is testable on its own.
plan.json has the mission's per-hop layout (:mod:`hopsim.planning.plan_record`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from hopsim.config import ScenarioConfig
from hopsim.mission.execute import mission_bounce_model
from hopsim.perception.cloud import PointCloud
from hopsim.planning.base import plan_context
from hopsim.planning.factory import make_planner
from hopsim.planning.figures import write_plan_figures
from hopsim.planning.plan_record import plan_record, write_plan_json

__all__ = ["plan_record", "run_plan"]


def run_plan(cloud_path: Path, position: np.ndarray, goal: np.ndarray, cfg: ScenarioConfig,
             out_dir: Path) -> dict[str, Any]:
    """Plan with ``cfg.planner`` on the cloud at ``cloud_path`` (z up); write plan.json and figures."""
    cloud = PointCloud.load_ply(Path(cloud_path))
    position = np.asarray(position, float)
    goal = np.asarray(goal, float)
    result = make_planner(cfg.planner, plan_context(cfg, bounce=mission_bounce_model(cfg))).plan(cloud, position, goal)
    out_dir = Path(out_dir)
    return write_plan_json(out_dir, result, position, goal, write_plan_figures(result, out_dir))
