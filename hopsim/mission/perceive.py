"""The mission's perception step: oracle or vision, then the new position estimate."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hopsim.mission.noise import HopNoise
from hopsim.perception.oracle import perceive_oracle
from hopsim.perception.types import PerceptionResult
from hopsim.render.frames import FrameSet

if TYPE_CHECKING:
    from hopsim.config import ScenarioConfig
    from hopsim.mission.loop import MissionState


@dataclass
class PerceivedHop:
    """A perception result plus the rover's new position estimate and the metrics for the record."""

    result: PerceptionResult
    estimate: np.ndarray  # (3,) CoG estimate after this hop
    metrics: dict[str, Any] = field(default_factory=dict)


def perceive_hop(cfg: ScenarioConfig, frames: FrameSet, hop: Any, state: MissionState, noise: HopNoise,
                 hop_dir: Path) -> PerceivedHop:
    """Build this flight's cloud and update the position estimate.

    Oracle: exact displacement plus the injected Δs (the paper's position uncertainty).
    Vision: the parabola's landing prediction, corrected by ICP against the previous hop's cloud.
    """
    if cfg.perception.mode == "oracle":
        res = perceive_oracle(frames, hop.start_true, state.estimate, hop.rest_true, cfg.perception)
        if res.status != "ok" or res.landing_estimate is None:
            return PerceivedHop(res, state.estimate, {"status": res.status, "reason": res.reason})
        estimate = res.landing_estimate + noise.position_error_m
        metrics = dict(res.metrics)
        metrics["position_error_m"] = float(np.linalg.norm(estimate - hop.rest_true))
        return PerceivedHop(res, estimate, metrics)
    return _perceive_vision(cfg, frames, hop, state, hop_dir)


def _perceive_vision(cfg: ScenarioConfig, frames: FrameSet, hop: Any, state: MissionState,
                     hop_dir: Path) -> PerceivedHop:
    from hopsim.perception.icp import correct_position
    from hopsim.perception.vision import perceive_vision

    heading = float(hop.heading_actual_rad)
    res = perceive_vision(frames, state.estimate, heading, cfg.perception, cfg.gravity_mps2, hop_dir / "sfm")
    metrics: dict[str, Any] = dict(res.metrics)
    metrics["status"] = res.status
    if res.status != "ok" or res.landing_estimate is None:
        metrics["reason"] = res.reason
        return PerceivedHop(res, state.estimate, metrics)
    estimate = np.asarray(res.landing_estimate, float)
    metrics["position_error_before_icp_m"] = float(np.linalg.norm(estimate - hop.rest_true))
    if state.cloud is not None and len(state.cloud) > 0:
        icp = correct_position(state.cloud, res.cloud)
        metrics["icp"] = {k: v for k, v in vars(icp).items() if isinstance(v, int | float | bool | str)}
        if icp.accepted:
            shift = np.asarray(icp.translation, float)
            estimate = estimate + shift
            res.cloud = res.cloud.translated(shift)
    metrics["position_error_m"] = float(np.linalg.norm(estimate - hop.rest_true))
    return PerceivedHop(res, estimate, metrics)
