"""The mission's perception step: oracle or vision, then the new position estimate."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hopsim.errors import disk_full
from hopsim.mission.noise import HopNoise
from hopsim.numerics import norm
from hopsim.perception.cloud import PointCloud, cloud_ground
from hopsim.perception.oracle import perceive_oracle
from hopsim.perception.types import PerceptionResult
from hopsim.render.frames import FrameSet
from hopsim.status import OK, ORACLE
from hopsim.terrain.types import Terrain

if TYPE_CHECKING:
    from hopsim.config import ScenarioConfig
    from hopsim.mission.loop import MissionState


VISION_DIR = "vision"  # hop_XX/vision/: the COLMAP model, database, dense cloud and estimated poses


@dataclass
class PerceivedHop:
    """A perception result plus the rover's new position estimate and the metrics for the record.

    ``frame_offset`` is for evaluation only (the rover never sees it): where the cloud's frame sits in
    the world, cloud coordinates = true coordinates + offset, i.e. the launch position the cloud is
    anchored on minus the true launch CoG. The next hop's plan is scored through it.
    """

    result: PerceptionResult
    estimate: np.ndarray  # (3,) CoG estimate after this hop
    metrics: dict[str, Any] = field(default_factory=dict)
    frame_offset: np.ndarray | None = None  # (3,) m, truth-derived; None when there is no cloud
    # yaw the map was turned by to fit the previous one (vision's ICP): the heading estimate follows it,
    # or the next turn (gyro frame) and the next plan (map frame) would disagree by that much
    yaw_correction_rad: float = 0.0


def perceive_hop(cfg: ScenarioConfig, frames: FrameSet, hop: Any, state: MissionState, noise: HopNoise,
                 heading_rad: float, terrain: Terrain, hop_dir: Path, yaw_error_rad: float = 0.0, *,
                 stance: RestStance | None = None) -> PerceivedHop:
    """Build this flight's cloud and update the position estimate.

    ``heading_rad`` is the rover's own body-yaw estimate at release (gyro-integrated; vision anchors
    the reconstruction's yaw on it); ``yaw_error_rad`` its error (the oracle builds its exact map in
    the rover's estimated frame with it).
    Oracle: exact displacement plus the injected Δs (the paper's position uncertainty).
    Vision: the parabola's landing prediction, corrected by ICP against the previous hop's cloud; with
    ``stance`` (the rover's geometry) and ``perception.vision.rest_height_from_map``, its height is the
    cloud's ground under it plus the standing CoG height.
    """
    if cfg.perception.mode == ORACLE:
        res = perceive_oracle(frames, hop.start_true, state.estimate, hop.rest_true, cfg.perception,
                              stride=cfg.perception.oracle_stride, yaw_offset_rad=yaw_error_rad)
        if res.status != OK or res.landing_estimate is None:
            return PerceivedHop(res, state.estimate, {"status": res.status, "reason": res.reason})
        estimate = res.landing_estimate + noise.position_error_m
        metrics = dict(res.metrics)
        metrics["position_error_m"] = norm(estimate - hop.rest_true)
        # perceive_oracle anchors the exact cloud on the launch estimate it was handed.
        offset = np.asarray(state.estimate, float) - np.asarray(hop.start_true, float)
        metrics["cloud_frame_offset"] = offset.tolist()
        return PerceivedHop(res, estimate, metrics, offset)
    return _perceive_vision(cfg, frames, hop, state, heading_rad, terrain, hop_dir, stance)


REST_GROUND_MIN_POINTS = 10  # cloud points under the footprint for its ground to count as seen (~28 at 5 cm voxels)


@dataclass(frozen=True)
class RestStance:
    """What the rover knows of its own geometry at rest: where its CoG sits above the ground it stands on."""

    standing_cog_height_m: float  # CoG above flat ground when standing on foot and wheel
    footprint_radius_m: float  # the shell's radius: the ground under the rover


def rest_height_from_cloud(estimate: np.ndarray, cloud: PointCloud,
                           stance: RestStance) -> tuple[np.ndarray, float | None]:
    """``estimate`` with its height put on the cloud's ground under it (median within the footprint) plus the
    standing CoG height, and how far it moved (None, and ``estimate`` unchanged, where the cloud has no ground
    there).

    Why: vision's landing point is the parabola half a frame past the last frame (the launch site is not
    in the flight's cloud, so the ground method of ``predict_landing`` rarely applies). At a descent of
    ~2 m/s that is up to 0.15 m above or below the touchdown, and the rover then plans with its launch
    height off by as much against the very cloud it plans on: low, every flight path seems to start
    inside the ground (the mission ends no_safe_target); high, the launch speed is computed for a drop
    that is not there (CHANGELOG, 2026-12-25). The rover stands on the ground its last
    descent filmed, so the map itself fixes the height. The bounce after touchdown (median 3 cm, 90th
    percentile 0.4 m) is not dead-reckoned: the ground is taken under the touchdown estimate.
    """
    ground = cloud_ground(cloud, stance.footprint_radius_m, REST_GROUND_MIN_POINTS)(*estimate[:2])
    if not np.isfinite(ground):
        return estimate, None
    out = np.array(estimate, float)
    out[2] = ground + stance.standing_cog_height_m
    return out, float(out[2] - estimate[2])


def _perceive_vision(cfg: ScenarioConfig, frames: FrameSet, hop: Any, state: MissionState, heading_rad: float,
                     terrain: Terrain, hop_dir: Path, stance: RestStance | None) -> PerceivedHop:
    """SfM + dense + parabola scale; ICP against the previous cloud corrects this hop's launch point.

    The heading handed to the pipeline is the rover's body-yaw estimate at release (its gyro), never
    the true yaw; the injected launch errors stay hidden.
    """
    from hopsim.perception.metrics import vision_metrics
    from hopsim.perception.vision import perceive_vision
    from hopsim.terrain.groundtruth import surface_height, surface_normal

    work_dir = hop_dir / VISION_DIR
    res = perceive_vision(frames, state.estimate, heading_rad, cfg.perception, cfg.gravity_mps2, work_dir,
                          prev_cloud=state.cloud)
    metrics: dict[str, Any] = {k: v for k, v in res.metrics.items() if not isinstance(v, list)}
    try:
        # Judged against the surface the camera sees, rocks included: a rock is steep in the cloud and
        # in the truth (against bare ground, even the oracle's exact cloud agreed on only 92-95 % of
        # flat-rocky's points; against the surface, 98-99.7 %).
        metrics.update(vision_metrics(
            res, frames, work_dir,
            lambda x, y: surface_height(terrain, x, y),
            ground_normal=lambda x, y: surface_normal(terrain, x, y, cfg.perception.normal_radius_m),
            alpha_deg=cfg.planner.max_slope_deg, d_max_m=cfg.planner.d_max_m,
            true_landing=hop.touchdown_true, true_launch=hop.start_true,
        ))
    except Exception as exc:  # evaluation must never cost the mission its results
        if disk_full(exc):
            raise  # nor hide a full disk: the batch stops and re-runs the mission
        metrics["metrics_error"] = f"{type(exc).__name__}: {exc}"
    metrics["status"] = res.status
    if res.status != OK or res.landing_estimate is None:
        metrics["reason"] = res.reason
        return PerceivedHop(res, state.estimate, metrics)
    estimate = np.asarray(res.landing_estimate, float)
    if stance is not None and cfg.perception.vision.rest_height_from_map:
        estimate, moved = rest_height_from_cloud(estimate, res.cloud, stance)
        if moved is not None:
            metrics["rest_height_from_map_m"] = moved
    launch_corrected = np.asarray(state.estimate if res.launch_corrected is None else res.launch_corrected, float)
    metrics["launch_error_before_icp_m"] = norm(state.estimate - hop.start_true)
    metrics["launch_error_after_icp_m"] = norm(launch_corrected - hop.start_true)
    metrics["position_error_m"] = norm(estimate - hop.rest_true)
    # The pipeline is translation-equivariant (the cloud is anchored on the launch estimate), so the
    # estimate the rover would have without ICP is the sum of these displacements: the benchmark
    # compares it with the corrected one on the very same hops.
    assert res.landing_before_icp is not None and res.launch_before_icp is not None  # an ok vision result
    metrics["displacement_before_icp"] = (res.landing_before_icp - res.launch_before_icp).tolist()
    metrics["icp_correction"] = (launch_corrected - state.estimate).tolist()
    # The cloud is anchored on the ICP-corrected launch point (ICP's small yaw is not modelled).
    offset = launch_corrected - np.asarray(hop.start_true, float)
    metrics["cloud_frame_offset"] = offset.tolist()
    metrics.update(_coverage_metrics(cfg, frames, res.cloud.points - offset, hop.rest_true))
    yaw_fix = res.icp_yaw_rad if res.icp_applied else 0.0
    return PerceivedHop(res, estimate, metrics, offset, yaw_fix)


def _coverage_metrics(cfg: ScenarioConfig, frames: FrameSet, points_true_frame: np.ndarray,
                      rest_true: np.ndarray) -> dict[str, float]:
    """Evaluation: how much of the next hop's annulus the vision map covers, and the oracle's cover
    from the same frames (the upper bound the camera allows)."""
    from hopsim.perception.metrics import annulus_coverage, oracle_points

    d_min, d_max = cfg.planner.d_min_m, cfg.planner.d_max_m
    m = {"annulus_coverage": annulus_coverage(points_true_frame, rest_true, d_min, d_max)}
    truth = oracle_points(frames, cfg.perception.max_range_m, cfg.perception.oracle_stride)  # the oracle's sampling
    if len(truth):
        m["annulus_coverage_oracle"] = annulus_coverage(truth, rest_true, d_min, d_max)
        m["annulus_coverage_ratio"] = (m["annulus_coverage"] / m["annulus_coverage_oracle"]
                                       if m["annulus_coverage_oracle"] > 0 else float("nan"))
    return m
