"""Bad-map checks (hopsim/perception/checks.py), the annulus coverage metric and ICP's support figures.

The checks compare a reconstruction with the IMU; here the IMU readings are built from the synthetic
flight's true poses and then corrupted, so a check must pass on the truth and fail on a corruption.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from hopsim.perception.checks import (
    MapCheck,
    failed_checks_reason,
    gravity_vs_imu_deg,
    launch_dir_vs_imu_deg,
    launch_dir_world_vs_imu_deg,
    liftoff_speed_error,
)
from hopsim.perception.cloud import PointCloud
from hopsim.perception.config import ChecksConfig, IcpConfig, PerceptionConfig, VisionConfig
from hopsim.perception.icp import correct_position
from hopsim.perception.metrics import annulus_coverage
from hopsim.perception.scale import ScaleResult
from hopsim.perception.vision import perceive_vision
from hopsim.render.frames import FlightInertial
from hopsim.testing.vision_scenes import FlightSpec, make_terrain, render_flight

G = 1.62


def _tilt(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def _fit(R: np.ndarray, v0: np.ndarray) -> ScaleResult:
    return ScaleResult(True, "", 1.0, np.array([0, 0, -1.0]), R, np.zeros(3), np.zeros(3), np.asarray(v0, float))


def test_gravity_check_measures_the_tilt_between_fit_and_imu() -> None:
    cams = {f"f{i}": np.eye(4) for i in range(5)}
    for T, yaw in zip(cams.values(), np.linspace(0, 1, 5), strict=True):
        c, s = np.cos(yaw), np.sin(yaw)
        T[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ _tilt(30)
    imu = FlightInertial({n: T[:3, :3].T @ [0, 0, 1.0] for n, T in cams.items()})
    assert gravity_vs_imu_deg(_fit(np.eye(3), [1, 0, 1]), cams, imu) == pytest.approx(0.0, abs=1e-6)
    assert gravity_vs_imu_deg(_fit(_tilt(4.0), [1, 0, 1]), cams, imu) == pytest.approx(4.0, abs=1e-6)
    assert np.isnan(gravity_vs_imu_deg(_fit(np.eye(3), [1, 0, 1]), cams, FlightInertial()))


def test_launch_direction_check_measures_the_turn_between_fit_and_imu() -> None:
    cams = {f"f{i}": np.eye(4) for i in range(5)}
    for T, pitch in zip(cams.values(), np.linspace(0, 0.5, 5), strict=True):
        T[:3, :3] = _tilt(np.degrees(pitch))
    t_lo, v0 = 0.04, np.array([1.5, 0.3, 1.8])
    v_lo = v0 - np.array([0.0, 0.0, G * t_lo])  # the IMU's lift-off is after the fit's t = 0
    d = v_lo / np.linalg.norm(v_lo)
    imu = FlightInertial({}, t_lo, float(np.linalg.norm(v_lo)), {n: T[:3, :3].T @ d for n, T in cams.items()})
    assert launch_dir_vs_imu_deg(_fit(np.eye(3), v0), cams, imu, G) == pytest.approx(0.0, abs=1e-6)
    c, s = np.cos(np.radians(5.0)), np.sin(np.radians(5.0))
    yaw5 = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])  # a trajectory turned 5 deg in yaw
    turned = yaw5 @ v_lo
    expected = np.degrees(np.arccos(np.clip(turned @ v_lo / (v_lo @ v_lo), -1.0, 1.0)))  # < 5 deg: the launch is steep
    got = launch_dir_vs_imu_deg(_fit(np.eye(3), yaw5 @ v0), cams, imu, G)
    assert got == pytest.approx(expected, rel=1e-6)
    assert got > ChecksConfig().max_launch_dir_vs_imu_deg
    assert np.isnan(launch_dir_vs_imu_deg(_fit(np.eye(3), v0), cams, FlightInertial(), G))
    # In the world frame the same turn shows, and so does a map turned as a whole, cameras with it
    # (which the per-camera comparison cannot see).
    imu_world = dataclasses.replace(imu, liftoff_dir_world=d)
    assert launch_dir_world_vs_imu_deg(_fit(np.eye(3), v0), imu_world, G) == pytest.approx(0.0, abs=1e-6)
    assert launch_dir_world_vs_imu_deg(_fit(np.eye(3), yaw5 @ v0), imu_world, G) == pytest.approx(expected, rel=1e-6)
    turned_cams = {n: np.block([[yaw5 @ T[:3, :3], T[:3, 3:]], [T[3:]]]) for n, T in cams.items()}
    assert launch_dir_vs_imu_deg(_fit(np.eye(3), yaw5 @ v0), turned_cams, imu, G) == pytest.approx(0.0, abs=1e-6)
    assert np.isnan(launch_dir_world_vs_imu_deg(_fit(np.eye(3), v0), imu, G))  # no world direction sensed


def test_speed_check_compares_the_speed_at_liftoff() -> None:
    v0 = np.array([2.0, 0.0, 2.0])
    t_lo = 0.05
    speed_lo = float(np.linalg.norm(v0 - np.array([0, 0, G * t_lo])))
    imu = FlightInertial({}, t_lo, speed_lo)
    assert liftoff_speed_error(_fit(np.eye(3), v0), imu, G) == pytest.approx(0.0, abs=1e-12)
    assert liftoff_speed_error(_fit(np.eye(3), 1.03 * v0), imu, G) == pytest.approx(0.03, rel=0.05)
    assert np.isnan(liftoff_speed_error(_fit(np.eye(3), v0), FlightInertial(), G))


def test_failed_checks_name_themselves_and_nan_passes() -> None:
    checks = [MapCheck("a", 2.0, 1.0), MapCheck("b", 0.5, 1.0), MapCheck("c", float("nan"), 1.0)]
    assert failed_checks_reason(checks) == "bad map: a 2 > 1"
    assert failed_checks_reason(checks[1:]) == ""


def test_annulus_coverage_counts_the_observed_ring() -> None:
    rng = np.random.default_rng(0)
    pts = rng.uniform(-8, 8, (200_000, 2))
    assert annulus_coverage(pts, np.zeros(2), 2.0, 7.0) == pytest.approx(1.0, abs=1e-3)
    half = pts[pts[:, 0] > 0]  # the half-plane x > 0 covers half the ring (plus the 0.25 m reach)
    assert annulus_coverage(half, np.zeros(2), 2.0, 7.0) == pytest.approx(0.5 + 0.25 * 2 * 5 / (np.pi * 45), abs=0.02)
    assert annulus_coverage(np.zeros((0, 2)), np.zeros(2), 2.0, 7.0) == 0.0


def _rough_cloud(shift: np.ndarray, rng: np.random.Generator) -> PointCloud:
    xy = rng.uniform(-3, 3, (6000, 2))
    z = 0.15 * np.sin(2.1 * xy[:, 0]) * np.cos(1.7 * xy[:, 1]) + 0.1 * np.sin(3.3 * xy[:, 1])
    p = np.column_stack([xy, z])
    gx = 0.315 * np.cos(2.1 * xy[:, 0]) * np.cos(1.7 * xy[:, 1])
    gy = -0.255 * np.sin(2.1 * xy[:, 0]) * np.sin(1.7 * xy[:, 1]) + 0.33 * np.cos(3.3 * xy[:, 1])
    n = np.column_stack([-gx, -gy, np.ones(len(xy))])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return PointCloud(p + shift, n, np.full((len(p), 3), 0.5))


def test_icp_support_prefers_the_true_shift_over_dead_reckoning() -> None:
    rng = np.random.default_rng(1)
    prev = _rough_cloud(np.zeros(3), rng)
    cfg = IcpConfig(coarse_xy=False)
    moved = correct_position(prev, _rough_cloud(np.array([0.12, -0.08, 0.03]), rng), np.zeros(2), cfg)
    assert moved.applied
    assert moved.support["cost_ratio"] < 0.5  # the correction explains the data far better than none
    assert moved.support["sigma_x_m"] < 0.01 and moved.support["sigma_z_m"] < 0.01
    still = correct_position(prev, _rough_cloud(np.zeros(3), rng), np.zeros(2), cfg)
    assert still.support["cost_ratio"] == pytest.approx(1.0, abs=0.1)  # nothing to explain: no gain
    assert not still.applied and "dead reckoning" in still.reason  # so dead reckoning stands


@pytest.fixture(scope="module")
def flight():
    terrain = make_terrain(seed=0)
    spec = FlightSpec(width=320, height=240, speed_mps=2.6, heading_rad=0.2, frame_interval_s=0.18)
    frames, p0, _ = render_flight(terrain, spec, seed=0)
    # The IMU from the truth: up in every camera, the launch speed and direction (the synthetic flight
    # is ballistic from t = 0).
    a, h = np.radians(spec.launch_angle_deg), spec.heading_rad
    v_dir = np.array([np.cos(a) * np.cos(h), np.cos(a) * np.sin(h), np.sin(a)])
    frames.inertial = FlightInertial({f.name: f.world_from_cam[:3, :3].T @ [0, 0, 1.0] for f in frames.frames},
                                     0.0, spec.speed_mps,
                                     {f.name: f.world_from_cam[:3, :3].T @ v_dir for f in frames.frames}, v_dir)
    return spec, frames, p0


def _perceive(flight, tmp: Path, inertial: FlightInertial, *, retry_relaxed: bool, check_maps: bool = True):
    spec, frames, p0 = flight
    vision = VisionConfig(dense={"width": 160}, sfm={"sift_first_octave": -1, "retry_relaxed": retry_relaxed},
                          checks={"enabled": check_maps})
    cfg = PerceptionConfig(mode="vision", vision=vision)
    return perceive_vision(dataclasses.replace(frames, inertial=inertial), p0, spec.heading_rad, cfg, G, tmp)


def test_a_good_map_passes_and_a_contradicted_one_is_refused(flight, tmp_path: Path) -> None:
    _, frames, _ = flight
    good = _perceive(flight, tmp_path / "good", frames.inertial, retry_relaxed=False)
    assert good.status == "ok", good.reason
    assert good.metrics["check_gravity_vs_imu_deg"] < 0.5
    assert good.metrics["check_liftoff_speed_error"] < 0.01
    assert good.metrics["check_launch_dir_vs_imu_deg"] < 1.0
    assert good.metrics["check_launch_dir_world_vs_imu_deg"] < 1.0
    # An IMU that disagrees by 5 deg and 5 %: the same reconstruction now contradicts it.
    tilted = {n: _tilt(5.0) @ u for n, u in frames.inertial.up_in_camera.items()}
    turned = {n: _tilt(5.0) @ u for n, u in frames.inertial.liftoff_dir_in_camera.items()}
    bad_imu = FlightInertial(tilted, 0.0, frames.inertial.liftoff_speed_mps * 1.05, turned,
                             _tilt(5.0) @ frames.inertial.liftoff_dir_world)
    bad = _perceive(flight, tmp_path / "bad", bad_imu, retry_relaxed=False)
    assert bad.status == "failed"
    assert all(name in bad.reason for name in ("gravity_vs_imu_deg", "liftoff_speed_error", "launch_dir_vs_imu_deg",
                                               "launch_dir_world_vs_imu_deg"))
    assert bad.metrics["check_gravity_vs_imu_deg"] == pytest.approx(5.0, abs=0.6)
    assert bad.metrics["check_launch_dir_vs_imu_deg"] == pytest.approx(5.0, abs=1.0)
    # Checks off: recorded, not enforced.
    kept = _perceive(flight, tmp_path / "kept", bad_imu, retry_relaxed=False, check_maps=False)
    assert kept.status == "ok" and kept.metrics["check_liftoff_speed_error"] > 0.03
