"""A vision mission flown twice from the same seed gives the same record (timings aside).

Deterministic vision (``perception.vision.sfm.deterministic``: one SfM thread, fixed RANSAC and mapper
seeds) is what lets the vision regression keep per-seed reference outcomes. Tolerance: every number
equal to 1e-9 relative (the runs are bit-identical on one machine; the margin absorbs nothing but
float printing), every string and status identical.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from hopsim.config import load_scenario
from hopsim.mission.loop import run_mission

# 320x240 so SfM registers (at 160x120 the reduced hop fails SfM), two hops so ICP runs once.
CONFIG = ["camera.width=320", "camera.height=240", "camera.frame_interval_s=0.2", "max_hops=2",
          "planner.pyramid_levels=[50,100,200]", "perception.mode=vision", "perception.vision.dense.width=160"]
VOLATILE = {"timing_s", "wall_s", "started_at", "finished_at", "created", "date", "host", "duration_s",
            "mission_wall_s", "wall_time_s"}


def _diff(a: Any, b: Any, path: str, out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            out.append(f"{path}: keys {sorted(set(a) ^ set(b))}")
        for k in set(a) & set(b):
            if k not in VOLATILE:
                _diff(a[k], b[k], f"{path}.{k}", out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: length {len(a)} != {len(b)}")
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            _diff(x, y, f"{path}[{i}]", out)
    elif isinstance(a, float) and isinstance(b, float):
        if not (a == b or (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)):
            out.append(f"{path}: {a!r} != {b!r}")
    elif a != b:
        out.append(f"{path}: {a!r} != {b!r}")


def test_same_seed_same_vision_record(tmp_path: Path) -> None:
    cfg = load_scenario("valley-plateau", CONFIG)
    run_mission(cfg, tmp_path / "a", save_artifacts=False)
    run_mission(cfg, tmp_path / "b", save_artifacts=False)
    first, second = (json.loads((tmp_path / d / "record.json").read_text()) for d in ("a", "b"))
    assert first["hops"][0]["perception"]["status"] == "ok", first["hops"][0]["perception"].get("reason")
    differences: list[str] = []
    _diff(first, second, "record", differences)
    assert not differences, "\n".join(differences[:20])
