"""Monocular vision perception for one hop: SfM -> parabola scale -> dense cloud -> (ICP) -> landing.

Entry point :func:`perceive_vision`. It never raises for a failed reconstruction: too few registered
images or a degenerate parabola fit is retried, first cheaply (relaxed mapping on the same matches),
then with fully relaxed SfM, then reported as status "failed" with a reason. The world yaw comes from
the body axis at release (see :func:`hopsim.perception.scale.fit_trajectory`), the position from the
launch estimate corrected by ICP against the previous hop's cloud. Artefacts stay in ``work_dir``:
``images/``, ``database.db``, ``sparse/0`` (COLMAP model), ``sparse/points3D.ply``, ``cloud.ply``
and ``vision_poses.json``.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from hopsim.atomic import write_image
from hopsim.numerics import matmul, norm, rigid_inverse
from hopsim.perception.checks import failed_checks_reason, reconstruction_checks
from hopsim.perception.cloud import PointCloud, cloud_ground
from hopsim.perception.config import PerceptionConfig, ScaleConfig
from hopsim.perception.dense import reconstruct_dense
from hopsim.perception.icp import IcpResult, correct_position, overlap_center, rotated_about, yaw_matrix
from hopsim.perception.scale import ScaleResult, fit_trajectory, predict_landing
from hopsim.perception.sfm import SfmResult, map_database, run_sfm
from hopsim.perception.types import PerceptionResult
from hopsim.render.frames import FrameSet
from hopsim.status import FAILED, OK

POSES_FILE = "vision_poses.json"
LANDING_GROUND_RADIUS_M = 0.3  # the ground under the descent, for where the parabola meets it


def _write_images(frames: FrameSet, image_dir: Path) -> list[str]:
    image_dir.mkdir(parents=True, exist_ok=True)
    for fr in frames.frames:
        path = image_dir / fr.name
        if not path.exists():
            write_image(path, cv2.cvtColor(fr.image, cv2.COLOR_RGB2BGR))
    return [fr.name for fr in frames.frames]


def _sfm_and_fit(
    frames: FrameSet,
    names: list[str],
    launch: np.ndarray,
    heading_rad: float,
    cfg: PerceptionConfig,
    gravity: float,
    work_dir: Path,
    relaxed: bool,
    remap_only: bool = False,
) -> tuple[SfmResult, ScaleResult | None, str, float, dict[str, float]]:
    """SfM, the parabola fit and the bad-map checks; returns (sfm, fit or None, failure reason or "",
    fit seconds, the checks' values: empty when the try failed before them).

    ``remap_only``: keep the features and matches already in ``work_dir/database.db`` and only rerun
    the (relaxed) incremental mapping.
    """
    vc = cfg.vision
    if remap_only:
        t0 = time.perf_counter()
        sfm = map_database(work_dir / "database.db", work_dir / "images", names, vc.sfm, work_dir / "sparse",
                           relaxed=True)
        sfm.seconds = time.perf_counter() - t0
    else:
        sfm = run_sfm(work_dir / "images", names, frames.intrinsics, vc.sfm, work_dir, relaxed=relaxed)
    if not sfm.ok:
        return sfm, None, sfm.reason, 0.0, {}
    need = max(vc.sfm.min_registered, int(np.ceil(vc.sfm.min_registered_fraction * len(names))))
    if sfm.num_registered < need:
        return sfm, None, f"only {sfm.num_registered}/{len(names)} images registered (need {need})", 0.0, {}
    t0 = time.perf_counter()
    fit, offsets, kept = fit_flight(frames, sfm.world_from_cam, launch, heading_rad, vc.scale, gravity)
    if len(kept) < sfm.num_registered:  # the frames off the flight are treated as unregistered
        sfm = replace(sfm, world_from_cam=kept)
        if sfm.num_registered < need:
            return (sfm, None, f"only {sfm.num_registered}/{len(names)} images on the fitted flight (need {need})",
                    time.perf_counter() - t0, {})
    if not fit.ok:
        return sfm, fit, fit.reason, time.perf_counter() - t0, {}
    checks = reconstruction_checks(fit, sfm.world_from_cam, sfm.mean_reproj_error_px, frames.inertial, gravity,
                                   vc.checks)
    reason = failed_checks_reason(checks) if vc.checks.enabled else ""
    values = {f"check_{c.name}": c.value for c in checks}
    values.update(frame_offset_max_m=max(offsets.values()), frames_off_flight=len(offsets) - len(kept))
    return sfm, fit, reason, time.perf_counter() - t0, values


def fit_flight(frames: FrameSet, world_from_cam: dict[str, np.ndarray], launch: np.ndarray, heading_rad: float,
               vc: ScaleConfig, gravity: float) -> tuple[ScaleResult, dict[str, float], dict[str, np.ndarray]]:
    """The parabola fit, without the registered frames that lie off the fitted flight.

    Returns the fit, each registered frame's offset from the first fit (m) and the SfM poses kept: those
    within ``vc.max_frame_offset_m`` (refitted without the others when any was dropped).
    """
    fit = _fit_ballistic(frames, world_from_cam, launch, heading_rad, vc, gravity)
    if not fit.ok:
        return fit, {}, world_from_cam
    offsets = _frame_offsets_m(fit, world_from_cam, frames, gravity)
    kept = {k: v for k, v in world_from_cam.items() if offsets[k] <= vc.max_frame_offset_m}
    if len(kept) < len(world_from_cam) and len(kept) >= 3:
        fit = _fit_ballistic(frames, kept, launch, heading_rad, vc, gravity)
    return fit, offsets, kept


def _fit_ballistic(frames: FrameSet, world_from_cam: dict[str, np.ndarray], launch: np.ndarray, heading_rad: float,
                   vc: ScaleConfig, gravity: float) -> ScaleResult:
    """The parabola fit on the registered frames of the ballistic phase."""
    # Frames during the spring push (t ~ 0) are not ballistic: on the mission renderer's frames, keeping
    # the t = 0 frame gave a 0.5 % scale error from the true poses alone (2.2 % end to end).
    reg = [fr for fr in frames.frames if fr.name in world_from_cam and fr.time_s >= vc.fit_min_time_s]
    times = np.array([fr.time_s for fr in reg])
    poses = np.array([world_from_cam[fr.name] for fr in reg])
    # The heading reference: the body axis in the earliest registered frame (at release, before any spin).
    first = min((fr for fr in frames.frames if fr.name in world_from_cam), key=lambda fr: fr.time_s)
    return fit_trajectory(times, poses, frames.cog_from_cam, gravity, heading_rad, launch, vc,
                          world_from_cam[first.name])


def _frame_offsets_m(fit: ScaleResult, world_from_cam: dict[str, np.ndarray], frames: FrameSet,
                     gravity: float) -> dict[str, float]:
    """Distance (m) of each registered frame's CoG from the fitted flight at the frame's time stamp.

    Also for the frames the fit leaves out (the spring push at t ~ 0, on the parabola's start to < 2 cm),
    whose poses nothing else constrains.
    """
    cam_from_cog = rigid_inverse(frames.cog_from_cam)
    out = {}
    for fr in frames.frames:
        if fr.name in world_from_cam:
            cog = matmul(fit.pose_to_world(world_from_cam[fr.name]), cam_from_cog)[:3, 3]
            out[fr.name] = norm(cog - fit.cog_world(max(fr.time_s, 0.0), gravity)[0])
    return out


@dataclass
class _Hop:
    """What one hop's perception steps hand each other."""

    frames: FrameSet
    launch: np.ndarray  # (3,) launch estimate (t = 0 CoG), world
    heading_rad: float
    cfg: PerceptionConfig
    gravity_mps2: float
    work_dir: Path
    metrics: dict = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict)


_REASON_KEYS = {"first": "first_try_reason", "remap": "remap_reason", "full": "full_reason"}


def _reconstruct(hop: _Hop, names: list[str]) -> tuple[SfmResult, ScaleResult | None, str]:
    """SfM + fit + checks, with the retry ladder: the same matches remapped with relaxed thresholds
    (a few seconds), then fully relaxed SfM (upsampled SIFT, 2x features and overlap: ~4x SfM)."""
    vc = hop.cfg.vision
    tries = [("first", False, False)] + ([("remap", True, True), ("full", True, False)] if vc.sfm.retry_relaxed else [])
    hop.timing["sfm"] = hop.timing["scale"] = 0.0
    hop.metrics["retried"] = False
    for k, (label, relaxed, remap_only) in enumerate(tries):
        sfm, fit, reason, t_fit, checks = _sfm_and_fit(hop.frames, names, hop.launch, hop.heading_rad, hop.cfg,
                                                       hop.gravity_mps2, hop.work_dir, relaxed, remap_only)
        hop.timing["sfm"] += sfm.seconds
        hop.timing["scale"] += t_fit
        hop.metrics.update(checks)  # the last try that reached the checks
        if k:
            hop.metrics["retried"], hop.metrics["retry"] = True, label
        if not reason:
            break
        hop.metrics[_REASON_KEYS[label]] = reason
    hop.metrics.update(num_registered=sfm.num_registered, mean_reproj_error_px=sfm.mean_reproj_error_px,
                       num_sparse_points=len(sfm.points))
    return sfm, fit, reason


def _align_to_previous(hop: _Hop, prev_cloud: PointCloud, cloud: PointCloud, landing: np.ndarray,
                       poses_w: list[np.ndarray]) -> tuple[PointCloud, np.ndarray, list[np.ndarray], np.ndarray,
                                                           IcpResult]:
    """ICP against the previous hop's cloud; returns the cloud, landing, poses, the correction and ICP's result."""
    vc = hop.cfg.vision
    t0 = time.perf_counter()
    # Both hops see the ground around the new launch point (the old one on its descent): align there.
    center = overlap_center(prev_cloud, cloud, hop.launch, hop.heading_rad, vc.icp)
    icp = correct_position(prev_cloud, cloud, center, vc.icp, pivot=hop.launch)
    hop.timing["icp"] = time.perf_counter() - t0
    hop.metrics.update(
        icp_applied=icp.applied, icp_reason=icp.reason, icp_fitness=icp.fitness, icp_rmse_m=icp.rmse_m,
        icp_translation=icp.translation.tolist(), icp_coarse_ncc=icp.coarse_ncc,
        icp_yaw_deg=float(np.degrees(icp.yaw_rad)), **{f"icp_{k}": v for k, v in icp.support.items()},
    )
    if not icp.applied:
        return cloud, landing, poses_w, np.zeros(3), icp
    # x -> R (x - launch) + launch + t: the yaw (usually 0) turns about the launch point.
    R, t, launch = yaw_matrix(icp.yaw_rad), icp.translation, hop.launch
    moved = []
    for T in poses_w:
        M = np.eye(4)
        M[:3, :3] = matmul(R, T[:3, :3])
        M[:3, 3] = matmul(R, T[:3, 3] - launch) + launch + t
        moved.append(M)
    cloud = rotated_about(cloud, icp.yaw_rad, launch).translated(t)
    return cloud, matmul(R, landing - launch) + launch + t, moved, t, icp


def _write_outputs(hop: _Hop, cloud: PointCloud, reg: list, poses_w: list[np.ndarray], fit: ScaleResult,
                   correction: np.ndarray) -> None:
    cloud.save_ply(hop.work_dir / "cloud.ply")
    poses = {
        "world_from_cam": {fr.name: T.tolist() for fr, T in zip(reg, poses_w, strict=True)},
        "time_s": {fr.name: fr.time_s for fr in reg},
        "scale_m_per_unit": fit.scale_m_per_unit,
        "gravity_dir_sfm": fit.gravity_dir_sfm.tolist() if fit.gravity_dir_sfm is not None else None,
        "icp_correction": correction.tolist(),
    }
    (hop.work_dir / POSES_FILE).write_text(json.dumps(poses, indent=1))


def perceive_vision(
    frames: FrameSet,
    launch_estimate: np.ndarray,
    heading_rad: float,
    cfg: PerceptionConfig,
    gravity_mps2: float,
    work_dir: Path,
    *,
    prev_cloud: PointCloud | None = None,
) -> PerceptionResult:
    """Reconstruct one hop into a metric, gravity-aligned world cloud anchored at ``launch_estimate``.

    ``launch_estimate`` is the CoG position at spring release (t = 0) in the world frame; the SfM
    frame's heading is fixed by ``heading_rad`` (the rover's gyro-integrated body-yaw estimate at release:
    the body axis in the first frame is put on it). With ``prev_cloud``
    (the previous hop's cloud) the position is corrected by ICP; the correction is in metrics.
    A reconstruction that fails a check (hopsim/perception/checks.py) after its retries is "failed".
    """
    t_start = time.perf_counter()
    hop = _Hop(frames, np.asarray(launch_estimate, float), heading_rad, cfg, gravity_mps2, Path(work_dir))
    hop.work_dir.mkdir(parents=True, exist_ok=True)
    vc = cfg.vision

    def failed(reason: str) -> PerceptionResult:
        hop.timing["total"] = time.perf_counter() - t_start
        return PerceptionResult(FAILED, PointCloud.empty(), None, reason, hop.metrics, hop.timing)

    names = _write_images(frames, hop.work_dir / "images")
    hop.metrics["num_images"] = len(names)
    if len(names) < vc.sfm.min_registered:
        return failed(f"only {len(names)} frames")
    sfm, fit, reason = _reconstruct(hop, names)
    if reason or fit is None:
        return failed(reason or "no fit")

    reg = [fr for fr in frames.frames if fr.name in sfm.world_from_cam]
    poses_w = [fit.pose_to_world(sfm.world_from_cam[fr.name]) for fr in reg]
    hop.metrics.update(scale_m_per_unit=fit.scale_m_per_unit, fit_rms_m=fit.rms_residual_m,
                       curvature_snr=fit.curvature_snr, v0_estimate=fit.v0_world.tolist())
    dense = reconstruct_dense([fr.image for fr in reg], [fr.name for fr in reg], frames.intrinsics, poses_w,
                              fit.points_to_world(sfm.points), cfg)
    hop.timing.update({f"dense_{k}": v for k, v in dense.timing_s.items()})
    if not dense.ok:
        return failed(dense.reason)
    cloud = dense.cloud

    t0 = time.perf_counter()
    interval = float(np.median(np.diff([f.time_s for f in frames.frames]))) if len(frames.frames) > 1 else 0.1
    ground = cloud_ground(cloud, LANDING_GROUND_RADIUS_M)
    landing, t_land, method = predict_landing(fit, ground, reg[-1].time_s, gravity_mps2, interval)
    hop.timing["landing"] = time.perf_counter() - t0
    hop.metrics.update(landing_method=method, flight_time_estimate_s=t_land)
    return _anchored(hop, prev_cloud, cloud, landing, reg, poses_w, fit, t_start)


def _anchored(hop: _Hop, prev_cloud: PointCloud | None, cloud: PointCloud, landing: np.ndarray, reg: list,
              poses_w: list[np.ndarray], fit: ScaleResult, t_start: float) -> PerceptionResult:
    """ICP against the previous map (when there is one), the outputs written, the result."""
    landing_before_icp, correction, icp = landing.copy(), np.zeros(3), None
    if prev_cloud is not None and hop.cfg.vision.icp.enabled and len(prev_cloud):
        cloud, landing, poses_w, correction, icp = _align_to_previous(hop, prev_cloud, cloud, landing, poses_w)
    _write_outputs(hop, cloud, reg, poses_w, fit, correction)
    hop.metrics["num_points"] = len(cloud)
    hop.timing["total"] = time.perf_counter() - t_start
    applied = icp is not None and icp.applied
    return PerceptionResult(OK, cloud, landing, "", hop.metrics, hop.timing, launch_corrected=hop.launch + correction,
                            launch_before_icp=hop.launch.copy(), landing_before_icp=landing_before_icp,
                            icp_applied=applied, icp_yaw_rad=float(icp.yaw_rad) if applied and icp else 0.0)


def load_estimated_poses(work_dir: Path) -> dict[str, np.ndarray]:
    """The metric world poses ``perceive_vision`` estimated (image name -> (4, 4)), for evaluation."""
    data = json.loads((Path(work_dir) / POSES_FILE).read_text())
    return {k: np.array(v) for k, v in data["world_from_cam"].items()}
