"""Is this reconstruction good enough to plan on? Checks from the rover's own data, never the truth.

A warped, mis-scaled or mis-levelled SfM model still yields a parabola and a cloud; planned on, it
sends the rover onto slopes it believes flat. Each check compares the reconstruction with something
it was not fitted to:

- ``gravity_vs_imu_deg``: the gravity direction the parabola fit puts in each camera against the
  IMU's (the accelerometer's tilt at rest, carried to the frame by the gyro). Median over frames.
- ``liftoff_speed_error``: the fitted parabola's speed at lift-off against the accelerometer's
  integration of the push (relative). The speed scales with the map, so this bounds the scale error.
- ``launch_dir_vs_imu_deg``: the fitted parabola's velocity direction at lift-off against the IMU's
  (the push's integral), both in each camera's frame, median over frames. A smoothly distorted SfM
  trajectory keeps a clean parabola and good camera attitudes but launches in the wrong direction.
- ``launch_dir_world_vs_imu_deg``: the same two directions in the map's world frame. It also catches
  a map turned in yaw as a whole (its camera attitudes consistently off; seen at 6.7 deg on a
  rolling-hills launch), which the per-camera comparison cannot see.
- ``reprojection_px``: COLMAP's mean reprojection error; good hop models have 0.25-0.35 px, warped
  ones 1.1-1.3 px (hopsim/perception/sfm.py).

The limits live in ``ChecksConfig`` (perception.vision.checks: ``max_gravity_vs_imu_deg``,
``max_launch_dir_vs_imu_deg`` for both launch-direction checks, ``max_liftoff_speed_error``,
``max_reprojection_px``); a failed check makes the pipeline retry with other SfM settings, then end the
hop as ``perception_failed``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hopsim.numerics import dot, matmul, norm
from hopsim.perception.config import ChecksConfig
from hopsim.perception.scale import ScaleResult
from hopsim.render.frames import FlightInertial


@dataclass(frozen=True)
class MapCheck:
    """One check of a reconstruction: its value against its limit (NaN value: could not be checked)."""

    name: str
    value: float
    limit: float

    @property
    def passed(self) -> bool:
        return not (self.value > self.limit)  # NaN (no data for the check) passes: nothing contradicts

    def describe(self) -> str:
        return f"{self.name} {self.value:.3g} > {self.limit:.3g}"


def _median_angle_in_cameras_deg(fit: ScaleResult, world_from_cam_sfm: dict[str, np.ndarray], world_dir: np.ndarray,
                                 imu_in_camera: dict[str, np.ndarray]) -> float:
    """Median angle between a fitted world direction, turned into each registered camera, and the IMU's
    direction in that camera, deg (NaN when the IMU has none of those cameras)."""
    assert fit.R_world_from_sfm is not None
    angles = []
    for name, T in world_from_cam_sfm.items():
        imu_dir = imu_in_camera.get(name)
        if imu_dir is None:
            continue
        fit_dir = matmul(matmul(fit.R_world_from_sfm, T[:3, :3]).T, world_dir)
        angles.append(np.degrees(np.arccos(np.clip(float(dot(fit_dir, imu_dir)), -1.0, 1.0))))
    return float(np.median(angles)) if angles else float("nan")


def gravity_vs_imu_deg(fit: ScaleResult, world_from_cam_sfm: dict[str, np.ndarray], inertial: FlightInertial) -> float:
    """Median angle between the fit's and the IMU's up direction in the registered cameras, deg."""
    return _median_angle_in_cameras_deg(fit, world_from_cam_sfm, np.array([0.0, 0.0, 1.0]), inertial.up_in_camera)


def _fit_liftoff_velocity(fit: ScaleResult, inertial: FlightInertial, gravity_mps2: float) -> np.ndarray:
    """The fitted parabola's CoG velocity at the IMU's lift-off time (map world frame), m/s."""
    assert fit.v0_world is not None
    t = inertial.liftoff_time_s if np.isfinite(inertial.liftoff_time_s) else 0.0
    return fit.v0_world + np.array([0.0, 0.0, -gravity_mps2]) * t


def launch_dir_vs_imu_deg(fit: ScaleResult, world_from_cam_sfm: dict[str, np.ndarray], inertial: FlightInertial,
                          gravity_mps2: float) -> float:
    """Median angle between the fit's and the IMU's lift-off velocity direction in the registered cameras, deg."""
    v = _fit_liftoff_velocity(fit, inertial, gravity_mps2)
    speed = norm(v)
    if speed == 0.0:
        return float("nan")
    return _median_angle_in_cameras_deg(fit, world_from_cam_sfm, v / speed, inertial.liftoff_dir_in_camera)


def launch_dir_world_vs_imu_deg(fit: ScaleResult, inertial: FlightInertial, gravity_mps2: float) -> float:
    """Angle between the fit's lift-off velocity (map world frame) and the IMU's (rover's world frame), deg."""
    if inertial.liftoff_dir_world is None:
        return float("nan")
    v = _fit_liftoff_velocity(fit, inertial, gravity_mps2)
    speed = norm(v)
    if speed == 0.0:
        return float("nan")
    return float(np.degrees(np.arccos(np.clip(float(dot(v, inertial.liftoff_dir_world)) / speed, -1.0, 1.0))))


def liftoff_speed_error(fit: ScaleResult, inertial: FlightInertial, gravity_mps2: float) -> float:
    """|fitted speed at lift-off / IMU lift-off speed - 1|; NaN when the IMU gave no speed."""
    if not (np.isfinite(inertial.liftoff_speed_mps) and inertial.liftoff_speed_mps > 0):
        return float("nan")
    v = _fit_liftoff_velocity(fit, inertial, gravity_mps2)
    return float(abs(norm(v) / inertial.liftoff_speed_mps - 1.0))


def reconstruction_checks(
    fit: ScaleResult,
    world_from_cam_sfm: dict[str, np.ndarray],
    mean_reprojection_px: float,
    inertial: FlightInertial | None,
    gravity_mps2: float,
    cfg: ChecksConfig,
) -> list[MapCheck]:
    """All checks of one fitted reconstruction (the IMU checks only when the flight was sensed)."""
    checks = [MapCheck("reprojection_px", float(mean_reprojection_px), cfg.max_reprojection_px)]
    if inertial is not None:
        checks.append(MapCheck("gravity_vs_imu_deg", gravity_vs_imu_deg(fit, world_from_cam_sfm, inertial),
                               cfg.max_gravity_vs_imu_deg))
        checks.append(MapCheck("launch_dir_vs_imu_deg",
                               launch_dir_vs_imu_deg(fit, world_from_cam_sfm, inertial, gravity_mps2),
                               cfg.max_launch_dir_vs_imu_deg))
        checks.append(MapCheck("launch_dir_world_vs_imu_deg", launch_dir_world_vs_imu_deg(fit, inertial, gravity_mps2),
                               cfg.max_launch_dir_vs_imu_deg))
        checks.append(MapCheck("liftoff_speed_error", liftoff_speed_error(fit, inertial, gravity_mps2),
                               cfg.max_liftoff_speed_error))
    return checks


def failed_checks_reason(checks: list[MapCheck]) -> str:
    """'' when all pass, else a one-line reason naming every failed check."""
    bad = [c.describe() for c in checks if not c.passed]
    return "bad map: " + "; ".join(bad) if bad else ""
