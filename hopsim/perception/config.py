"""Perception parameters (owned by hopsim/perception)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import model_validator

from hopsim.configbase import MAX_SEED, Section, param, refuse_moved_keys
from hopsim.status import ORACLE, PerceptionMode


class SfmConfig(Section):
    """Structure from Motion (hopsim/perception/sfm.py): pycolmap on the CPU, and its retry ladder."""

    deterministic: bool = param(
        True, unit="bool", doc="one thread and a fixed seed (multi-threaded SfM differs slightly)"
    )
    seed: int = param(0, unit="-", doc="random seed for SfM and RANSAC in deterministic mode", ge=0, le=MAX_SEED)
    num_threads: int = param(-1, unit="-", doc="SfM threads when not deterministic (-1 = all cores)")
    sift_first_octave: int = param(
        0, unit="-", doc="SIFT first octave: 0 = native resolution (4x faster than -1, scale error 0.17% vs 0.07%)"
    )
    sift_max_features: int = param(4096, unit="-", doc="SIFT features per image", gt=0)
    match_overlap: int = param(
        6, unit="frames", gt=0,
        doc="sequential matching: pair each image with the next N (6 instead of 10: total x0.92, scale error "
            "-0.01 points; benchmarks/bench_vision_levers.py)")
    min_registered_fraction: float = param(
        0.6, unit="-", doc="fewer registered images than this fraction of the frames fails the hop", gt=0, le=1
    )
    min_registered: int = param(5, unit="frames", doc="absolute minimum of registered images", ge=3)
    retry_relaxed: bool = param(True, unit="bool", doc="retry a failed reconstruction once with relaxed settings")


class ScaleConfig(Section):
    """Metric scale and gravity from the parabolic flight (hopsim/perception/scale.py)."""

    fit_min_time_s: float = param(
        0.05, unit="s", doc="frames before this time after release (spring still pushing) are not fitted", ge=0
    )
    max_frame_offset_m: float = param(
        0.05, unit="m", gt=0,
        doc="a registered frame whose CoG (its pose, lever-corrected) lies farther than this from the fitted "
            "flight at its time stamp is dropped from the map: the t = 0 frame, outside the fit, once sat "
            "0.3 m off a clean 1 mm fit and put 4.9 % on the map's camera scale; the push itself moves "
            "the CoG < 2 cm from the fitted parabola's start",
    )
    max_fit_residual_frac: float = param(
        0.003, unit="-", doc="parabola fit RMS residual / path extent above which the fit is degenerate", gt=0
    )
    min_curvature_snr: float = param(
        200.0, unit="-", doc="|c| / std(c) below which the parabola's curvature (hence scale) is unreliable", gt=0
    )
    heading_reference: Literal["body", "velocity"] = param(
        "body",
        unit="name",
        doc="what the commanded heading fixes: the body axis at release (turn error only) or the launch velocity "
        "(plus the launch tilt's azimuth error, up to ~4 deg)",
    )


class DenseConfig(Section):
    """Dense reconstruction (hopsim/perception/dense.py): CPU plane sweep, consistency, TSDF fusion, normals."""

    width: int = param(320, unit="px", doc="image width the plane sweep runs at (frames are downscaled)", ge=32)
    planes: int = param(48, unit="-", doc="fronto-parallel planes, uniform in inverse depth", ge=4)
    sweep: Literal["fronto", "ground", "both"] = param(
        "both", unit="name",
        doc="sweep planes: 'fronto' (constant depth), 'ground' (horizontal, at camera heights), 'both' (each "
            "pixel keeps the family that matches best; twice the sweep's cost). 'both' with stride 2: "
            "near-track slope agreement 89.5 -> 94.2 % at 0.96x the time (benchmarks/bench_vision_levers.py)")
    baseline_step: int = param(
        1, unit="frames", ge=1, doc="source views of frame i: i +- step, i +- 2 step (wider: less noise at range)")
    stride: int = param(
        2, unit="frames", ge=1,
        doc="compute a depth map for every Nth registered frame (and the last); its sweep still uses all frames")
    zncc_window: int = param(7, unit="px", doc="ZNCC window side (odd)", ge=3)
    min_zncc: float = param(0.6, unit="-", doc="best-two-views ZNCC below which a pixel is discarded", ge=-1, le=1)
    min_texture_std: float = param(3.0, unit="DN", doc="reference window std below which a pixel is untextured", ge=0)
    consistency_rel: float = param(0.03, unit="-", doc="cross-view depth agreement needed, fraction of depth", gt=0)
    consistency_min_agree: int = param(
        1, unit="maps", ge=1, le=4, doc="neighbouring depth maps (2 nearest each side) that must agree on a pixel")
    tsdf_voxel_m: float = param(0.04, unit="m", doc="TSDF voxel size", gt=0)
    tsdf_trunc_voxels: float = param(
        6.0, unit="voxels", gt=0,
        doc="TSDF truncation distance in voxels (6 with min weight 1: +9 % near-track completeness, -0.8 points "
            "slope agreement vs 4 and 2; benchmarks/bench_vision_levers.py)")
    tsdf_min_weight: float = param(1.0, unit="-", doc="TSDF weight needed to extract a surface point", ge=0)
    normal_estimator: Literal["kdtree", "grid"] = param(
        "kdtree", unit="name",
        doc="PCA normals of the dense cloud: 'kdtree' is Open3D's hybrid KD-tree search (perception.normal_radius_m, "
            "normal_max_nn); 'grid' the oracle's (cell moments over a ball of ~2.5 cells of normal_radius_m / 2): "
            "+1.7 points slope agreement on the same clouds in half the time, but one normal per 7.5 cm cell, "
            "and the normal planner reached the goal on fewer held-apart seeds with it (README)")
    normal_max_nn: int = param(
        60, unit="points", doc="neighbours a 'kdtree' normal uses at most (within normal_radius_m)", ge=3
    )
    normal_far_range_m: float = param(
        3.0, unit="m", gt=0,
        doc="points farther than this from every registered camera get 'kdtree' normals over normal_far_radius_m "
            "(stereo depth noise grows with range^2); 1e9 keeps perception.normal_radius_m everywhere")
    normal_far_radius_m: float = param(
        0.20, unit="m", gt=0,
        doc="PCA radius of the far points' normals (benchmarks/bench_normal_levers.py on 19 benchmark hops: "
            "near-track slope agreement 94.7 -> 96.0 %, steep recall 65.7 -> 63.8 %; 0.25 m: 96.5 % but "
            "steep recall 59.6 %, rocks flatten)")
    normal_far_max_nn: int = param(100, unit="points", ge=3, doc="neighbours a far normal uses at most")


class IcpConfig(Section):
    """ICP against the previous hop's map (hopsim/perception/icp.py): corrects the launch estimate."""

    enabled: bool = param(True, unit="bool", doc="correct the launch estimate by aligning to the previous hop")
    max_dist_m: float = param(0.3, unit="m", doc="initial ICP correspondence distance", gt=0)
    min_dist_m: float = param(0.08, unit="m", doc="final ICP correspondence distance (halved each round)", gt=0)
    lead_m: float = param(3.0, unit="m", doc="centre of the first ICP section, ahead of the launch point", ge=0)
    section_m: float = param(4.0, unit="m", doc="half-size of the section aligned (around the overlap)", gt=0)
    section_growth: float = param(1.0, unit="-", doc="section size factor per ICP round", ge=1)
    coarse_xy: bool = param(
        True, unit="bool", doc="start ICP from a colour (orthophoto NCC) alignment: smooth ground hides x, y"
    )
    coarse_min_ncc: float = param(0.3, unit="-", doc="orthophoto NCC peak below which it is ignored", ge=-1, le=1)
    xy_prior: float = param(
        0.05, unit="-", doc="weight (per point) holding ICP's x, y at the colour alignment; ~ squared slope", ge=0
    )
    yaw_search: bool = param(
        True, unit="bool", doc="search the yaw too when the colour alignment fails at the commanded heading"
    )
    yaw_search_below_ncc: float = param(
        0.45, unit="-", doc="colour NCC below which the yaw is searched (good alignments: 0.6-0.8)", ge=-1, le=1
    )
    yaw_step_deg: float = param(6.0, unit="deg", doc="coarse step of the yaw search", gt=0, le=90)
    min_fitness: float = param(0.3, unit="-", doc="overlap fraction below which an alignment fails", ge=0, le=1)
    max_rmse_m: float = param(
        0.033, unit="m", doc="inlier RMSE above which an alignment is rejected (good ones 0.023-0.030, warped 0.036)",
        gt=0,
    )
    max_cost_ratio: float = param(
        0.6, unit="-", gt=0, le=1,
        doc="a correction is applied only if it leaves at most this fraction of dead reckoning's truncated "
            "point-to-plane cost on the overlap (on the 337 ICP hops of runs/cmp-vision: 0.9 let 22 "
            "corrections worsen the launch estimate by > 5 cm, 0.6 lets 14 and keeps 210 of the 213 that "
            "improved it by > 5 cm)",
    )
    max_correction_m: float = param(
        4.0, unit="m", doc="corrections larger than this are rejected, and the colour search range (bounces: <= 3.6 m)",
        gt=0,
    )


class ChecksConfig(Section):
    """Bad-map checks (hopsim/perception/checks.py): a reconstruction that fails one is rejected."""

    enabled: bool = param(
        True, unit="bool", doc="reject a reconstruction that fails a check (false: only record the checks)"
    )
    max_reprojection_px: float = param(
        0.7, unit="px", doc="mean reprojection error above which a model is warped (good 0.25-0.35 px)", gt=0
    )
    max_gravity_vs_imu_deg: float = param(
        2.0, unit="deg", gt=0,
        doc="median angle between the fit's and the IMU's gravity in the cameras (good maps up to 1.24 deg on "
            "24 tuning hops; the IMU adds ~0.3 deg, so an accepted map is < 2.6 deg off)",
    )
    max_launch_dir_vs_imu_deg: float = param(
        2.5, unit="deg", gt=0,
        doc="angle between the fitted and the IMU's lift-off velocity direction, in the cameras (median) and "
            "in the world frame; catches smoothly distorted SfM trajectories that keep a clean parabola and "
            "correct camera attitudes, and maps turned in yaw (on 409 hops of runs/cmp-vision, world frame: "
            "good maps p90 0.67, p99 2.7 deg; the four maps with > 3 deg trajectory tilt 2.8-31 deg, a "
            "48 deg yaw error 59 deg)",
    )
    max_liftoff_speed_error: float = param(
        0.015, unit="-", doc="relative disagreement of the fitted and the IMU's lift-off speed (bounds the "
        "scale error)", gt=0,
    )

# The flat keys of the VisionConfig before issue 22 and where each lives now (perception.vision.<section>.<key>).
MOVED_VISION_KEYS: dict[str, str] = {
    "deterministic": "sfm.deterministic",
    "seed": "sfm.seed",
    "num_threads": "sfm.num_threads",
    "sift_first_octave": "sfm.sift_first_octave",
    "sift_max_features": "sfm.sift_max_features",
    "match_overlap": "sfm.match_overlap",
    "min_registered_fraction": "sfm.min_registered_fraction",
    "min_registered": "sfm.min_registered",
    "retry_relaxed": "sfm.retry_relaxed",
    "fit_min_time_s": "scale.fit_min_time_s",
    "max_frame_offset_m": "scale.max_frame_offset_m",
    "max_fit_residual_frac": "scale.max_fit_residual_frac",
    "min_curvature_snr": "scale.min_curvature_snr",
    "heading_reference": "scale.heading_reference",
    "dense_width": "dense.width",
    "dense_planes": "dense.planes",
    "dense_sweep": "dense.sweep",
    "dense_baseline_step": "dense.baseline_step",
    "dense_stride": "dense.stride",
    "zncc_window": "dense.zncc_window",
    "min_zncc": "dense.min_zncc",
    "min_texture_std": "dense.min_texture_std",
    "consistency_rel": "dense.consistency_rel",
    "consistency_min_agree": "dense.consistency_min_agree",
    "tsdf_voxel_m": "dense.tsdf_voxel_m",
    "tsdf_trunc_voxels": "dense.tsdf_trunc_voxels",
    "tsdf_min_weight": "dense.tsdf_min_weight",
    "normal_estimator": "dense.normal_estimator",
    "normal_max_nn": "dense.normal_max_nn",
    "normal_far_range_m": "dense.normal_far_range_m",
    "normal_far_radius_m": "dense.normal_far_radius_m",
    "normal_far_max_nn": "dense.normal_far_max_nn",
    "icp_enabled": "icp.enabled",
    "icp_max_dist_m": "icp.max_dist_m",
    "icp_min_dist_m": "icp.min_dist_m",
    "icp_lead_m": "icp.lead_m",
    "icp_section_m": "icp.section_m",
    "icp_section_growth": "icp.section_growth",
    "icp_coarse_xy": "icp.coarse_xy",
    "icp_coarse_min_ncc": "icp.coarse_min_ncc",
    "icp_xy_prior": "icp.xy_prior",
    "icp_yaw_search": "icp.yaw_search",
    "icp_yaw_search_below_ncc": "icp.yaw_search_below_ncc",
    "icp_yaw_step_deg": "icp.yaw_step_deg",
    "icp_min_fitness": "icp.min_fitness",
    "icp_max_rmse_m": "icp.max_rmse_m",
    "icp_max_cost_ratio": "icp.max_cost_ratio",
    "icp_max_correction_m": "icp.max_correction_m",
    "check_maps": "checks.enabled",
    "max_reprojection_px": "checks.max_reprojection_px",
    "max_gravity_vs_imu_deg": "checks.max_gravity_vs_imu_deg",
    "max_launch_dir_vs_imu_deg": "checks.max_launch_dir_vs_imu_deg",
    "max_liftoff_speed_error": "checks.max_liftoff_speed_error",
}


class VisionConfig(Section):
    """Monocular vision pipeline: SfM (pycolmap, CPU) -> parabola scale -> CPU plane sweep + TSDF -> ICP.

    One section per stage; each stage reads only its own.
    """

    sfm: SfmConfig = param(SfmConfig, unit="-", doc="Structure from Motion and its retries")
    scale: ScaleConfig = param(ScaleConfig, unit="-", doc="metric scale and gravity from the flight's parabola")
    dense: DenseConfig = param(DenseConfig, unit="-", doc="dense reconstruction: plane sweep, TSDF, normals")
    icp: IcpConfig = param(IcpConfig, unit="-", doc="ICP against the previous hop's map")
    checks: ChecksConfig = param(ChecksConfig, unit="-", doc="bad-map checks")
    rest_height_from_map: bool = param(
        True, unit="bool",
        doc="the rest estimate's height is the flight's own cloud under the landing point (median within the "
            "footprint) plus the standing CoG height, where the cloud saw that ground: the parabola's "
            "extrapolation past the last frame puts it -0.10..+0.23 m off (5-95 %), enough to block every "
            "flight path or mis-aim the launch (docs/usage.md); false (legacy, paper) keeps the extrapolation")

    @model_validator(mode="before")
    @classmethod
    def _moved_keys(cls, data: Any) -> Any:
        return refuse_moved_keys(data, MOVED_VISION_KEYS, "perception.vision.")


class PerceptionConfig(Section):
    """How the rover sees: ground-truth depth (oracle) or monocular vision (SfM + dense)."""

    mode: PerceptionMode = param(ORACLE, unit="name", doc="perception pipeline")
    normal_radius_m: float = param(
        0.15, unit="m", gt=0,
        doc="PCA neighbourhood for normals: the footprint scale (the shell's 0.125 m radius), so rocks of "
            "0.1-0.3 m show as steep; 0.5 m flattened them (registered flat-mask miss rate 0.50 vs 0.29)")
    voxel_m: float = param(0.05, unit="m", doc="voxel size the cloud is thinned to", gt=0)
    max_range_m: float = param(25.0, unit="m", doc="points farther than this from the camera are dropped", gt=0)
    oracle_stride: int = param(
        2, unit="px", ge=1, le=16,
        doc="the oracle back-projects every Nth pixel of the depth image in each direction (2 on the "
            "640 px depth image: 1 point per 1.6 cm at 1 m range; with camera.depth_width=320, 1 samples "
            "the same density)")
    vision: VisionConfig = param(VisionConfig, unit="-", doc="monocular vision pipeline settings")
