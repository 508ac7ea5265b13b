"""``hopsim plan``: run one planner on a PLY cloud and write plan.json plus the figures.

The argparse wrapper lives in the CLI; this module holds the logic so it is testable on its own.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from hopsim.config import ScenarioConfig
from hopsim.perception.cloud import PointCloud
from hopsim.planning.base import PlanResult, plan_context
from hopsim.planning.factory import make_planner
from hopsim.planning.figures import write_plan_figures


def plan_record(result: PlanResult, position: np.ndarray, goal: np.ndarray) -> dict[str, Any]:
    """The JSON-able summary of a plan (the plan.json schema)."""
    rec: dict[str, Any] = {"status": result.status, "reason": result.reason,
                           "planner": result.extras.get("criterion", "blind")}
    if result.status == "ok" and result.target is not None:
        pos, tgt = np.asarray(position, float), result.target
        delta = tgt[:2] - pos[:2]
        fwd = np.asarray(goal[:2], float) - pos[:2]
        dev = np.degrees(np.arctan2(fwd[0] * delta[1] - fwd[1] * delta[0], fwd @ delta))
        rec.update({
            "target": [float(v) for v in tgt],
            "distance_m": float(np.hypot(*delta)),
            "deviation_deg": float(dev),
            "heading_deg": float(np.degrees(result.heading_rad)),
            "launch_angle_deg": float(np.degrees(result.launch_angle_rad)),
            "launch_speed": float(result.launch_speed_mps),
            "ellipse": {"major_m": float(result.ellipse_major_m), "minor_m": float(result.ellipse_minor_m)},
        })
    for key in ("timing_s", "safe_fraction", "flat_fraction", "n_points", "n_points_in_map", "ground_plane"):
        if key in result.extras:
            rec[key] = result.extras[key]
    return rec


def run_plan(cloud_path: Path, position: np.ndarray, goal: np.ndarray, cfg: ScenarioConfig,
             out_dir: Path) -> dict[str, Any]:
    """Plan with ``cfg.planner`` on the cloud at ``cloud_path`` (z up); write plan.json and figures."""
    cloud = PointCloud.load_ply(Path(cloud_path))
    position = np.asarray(position, float)
    goal = np.asarray(goal, float)
    result = make_planner(cfg.planner, plan_context(cfg)).plan(cloud, position, goal)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rec = plan_record(result, position, goal)
    rec["figures"] = [p.name for p in write_plan_figures(result, out_dir)]
    (out_dir / "plan.json").write_text(json.dumps(rec, indent=2))
    return rec
