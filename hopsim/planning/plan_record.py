"""The one plan.json layout, written by ``hopsim plan`` and by the mission for every hop.

Every key is always there (None where a plan without a target has no value), plus the planner's
summary numbers it reports, and ``figures``: the figure files, relative to plan.json's folder.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hopsim.numerics import dot
from hopsim.planning.base import PlanResult
from hopsim.records.schema import to_jsonable

PLAN_JSON = "plan.json"
DIAGNOSTIC_KEYS = ("timing_s", "safe_fraction", "flat_fraction", "n_points", "n_points_in_map", "ground_plane")


def plan_record(result: PlanResult, position: np.ndarray, goal: np.ndarray,
                figures: Sequence[str] = ()) -> dict[str, Any]:
    """The JSON-able summary of a plan made at ``position`` (3,) toward ``goal`` (2,)."""
    rec: dict[str, Any] = {
        "status": result.status, "reason": result.reason,
        "planner": result.planner,
        "target": None, "distance_m": None, "deviation_deg": None, "heading_deg": None,
        "launch_angle_deg": None, "launch_speed": None, "ellipse": None,
    }
    if result.target is not None:
        pos, tgt = np.asarray(position, float), np.asarray(result.target, float)
        delta = tgt[:2] - pos[:2]
        fwd = np.asarray(goal[:2], float) - pos[:2]
        dev = np.degrees(np.arctan2(fwd[0] * delta[1] - fwd[1] * delta[0], dot(fwd, delta)))
        rec.update({
            "target": [float(v) for v in tgt],
            "distance_m": float(np.hypot(*delta)),
            "deviation_deg": float(dev),
            "heading_deg": float(np.degrees(result.heading_rad)),
            "launch_angle_deg": float(np.degrees(result.launch_angle_rad)),
            "launch_speed": float(result.launch_speed_mps),
            "ellipse": {"major_m": float(result.ellipse_major_m), "minor_m": float(result.ellipse_minor_m)},
        })
    rec.update({key: result.diagnostics[key] for key in DIAGNOSTIC_KEYS if key in result.diagnostics})
    rec["figures"] = [str(f) for f in figures]
    return to_jsonable(rec)


def write_plan_json(directory: Path, result: PlanResult, position: np.ndarray, goal: np.ndarray,
                    figures: Sequence[Path] = ()) -> dict[str, Any]:
    """Write ``directory/plan.json``; ``figures`` are paths of files written for the plan (under ``directory``)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    rel = [Path(f).relative_to(directory).as_posix() if Path(f).is_relative_to(directory) else str(f)
           for f in figures]
    rec = plan_record(result, position, goal, rel)
    (directory / PLAN_JSON).write_text(json.dumps(rec, indent=1))
    return rec
