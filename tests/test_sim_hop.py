"""Hop execution: launch accuracy, range equation vs the simulated flight, turning, errors, frames."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from hopsim.physics.ballistics import hop_distance, launch_speed
from hopsim.render.config import CameraConfig
from hopsim.robot.config import RoverConfig
from hopsim.sim import readouts as ro
from hopsim.sim.calibration import cache_dir, compression_std_for_speed_std, get_calibration, world_calibration
from hopsim.sim.config import PhysicsConfig
from hopsim.sim.hop import HopResult, LaunchErrors, execute_hop, launch_errors, place_rover, turn_to
from hopsim.sim.launch import NO_ERRORS
from hopsim.sim.world import build_world, camera_pose_world
from hopsim.testing.worlds import plane_terrain, step_terrain

G = 1.62
THETA = np.deg2rad(45.0)


pytestmark = pytest.mark.usefixtures("isolated_cache")  # calibration measured afresh, not read from .cache


def _world(terrain):
    return build_world(terrain, RoverConfig(), CameraConfig(), PhysicsConfig(), G)


def _hop(world, v, errors: LaunchErrors = NO_ERRORS, on_frame=None) -> HopResult:
    return execute_hop(world, v, errors, frame_interval_s=0.15, on_frame=on_frame, max_slope_deg=20.0)


@pytest.fixture(scope="module")
def flat():
    return _world(plane_terrain(size_m=30.0, n=121))


@pytest.mark.parametrize("d", [2.0, 3.5, 5.0, 7.0])
def test_launch_accuracy_on_flat_ground(flat, d: float) -> None:
    place_rover(flat, -12.0, 0.5, 0.0)
    v = float(launch_speed(d, THETA, G, 0.0))
    r = _hop(flat, v)
    assert r.outcome == "landed"
    assert abs(r.speed_actual / v - 1) < 0.02
    nominal = np.array([np.cos(THETA), 0.0, np.sin(THETA)])
    assert np.degrees(np.arccos(np.clip(r.launch_direction_actual @ nominal, -1, 1))) < 1.0
    h = r.start_true[2] - r.touchdown_true[2]
    travelled = np.linalg.norm((r.touchdown_true - r.start_true)[:2])
    assert abs(travelled / float(hop_distance(v, THETA, G, h)) - 1) < 0.03
    # little spin in flight: the attitude stays within 2° until touchdown. Elliptic friction cones
    # (isotropic: the pyramidal default let the foot slip at some headings and lose up to 0.2 m/s)
    # leave a small roll rate from the two pads: measured 0.44° / 0.78° / 0.80° / 1.61° at
    # d = 2 / 3.5 / 5 / 7 m (pyramidal: 0.09° ... 0.30°)
    t_td = r.liftoff_time_s + r.flight_time_s
    q = r.trajectory[r.trajectory[:, 0] < t_td, 4:8]
    up_z = 1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2)
    assert np.degrees(np.arccos(np.clip(up_z.min(), -1.0, 1.0))) < 2.0
    # ground phases: the first begins at touchdown, then one per bounce; no rock on the plane
    assert r.ground_contact_times_s[0] == pytest.approx(t_td, abs=1e-9)
    assert len(r.ground_contact_times_s) == r.n_bounces + 1
    assert list(r.ground_contact_times_s) == sorted(r.ground_contact_times_s)
    assert r.rock_impact_geom == -1 and r.rock_impact_speed_mps == 0.0


@pytest.mark.parametrize("block_m", [-0.8, 0.0, 0.8])
def test_range_equation_with_height_difference(block_m: float) -> None:
    """h > 0 (landing on a lowered block), h = 0, h < 0 (raised block) against the simulator."""
    world = _world(step_terrain(step_x_m=-1.0, step_m=block_m, size_m=30.0, n=301))
    # off the 0.1 m grid's symmetry lines: at (-6.0, 0) each foot pad gets two coincident heightfield
    # contacts (one per triangle), which stiffens the push and cost 4.8 % of the speed; 0 of 80
    # random starts hit that, so it is a grid artefact, not the launch model
    place_rover(world, -5.97, 0.0, 0.0)
    d_target = 6.0
    v = float(launch_speed(d_target, THETA, G, -block_m))
    r = _hop(world, v)
    assert r.outcome == "landed"
    h = r.start_true[2] - r.touchdown_true[2]
    assert np.sign(round(h, 1)) == np.sign(-block_m)
    travelled = np.linalg.norm((r.touchdown_true - r.start_true)[:2])
    assert abs(travelled / float(hop_distance(v, THETA, G, h)) - 1) < 0.03
    # from the lift-off state the flight is ballistic to within a fraction of a percent
    h_lo = r.liftoff_true[2] - r.touchdown_true[2]
    d_lo = np.linalg.norm((r.touchdown_true - r.liftoff_true)[:2])
    assert abs(d_lo / float(hop_distance(r.speed_actual, r.launch_angle_actual_rad, G, h_lo)) - 1) < 0.005


def test_range_equation_on_tilted_terrain() -> None:
    world = _world(plane_terrain(size_m=30.0, n=121, slope_deg=6.0))
    place_rover(world, -6.0, 0.0, 0.0)  # facing uphill: the body and the launch direction tilt up
    r = _hop(world, 2.8)
    assert np.degrees(r.launch_angle_actual_rad) == pytest.approx(51.0, abs=1.0)
    h = r.liftoff_true[2] - r.touchdown_true[2]
    assert h < -0.2
    d = np.linalg.norm((r.touchdown_true - r.liftoff_true)[:2])
    assert abs(d / float(hop_distance(r.speed_actual, r.launch_angle_actual_rad, G, h)) - 1) < 0.01


def test_turn_reaches_heading(flat) -> None:
    place_rover(flat, 5.0, 5.0, 0.0)
    for target in (0.5, -2.0, 3.0, 1.0):
        res = turn_to(flat, target)
        assert res.success
        assert abs(np.degrees(ro.wrap_angle(ro.heading_rad(flat) - target))) <= 2.0


def test_determinism() -> None:
    results = []
    for _ in range(2):
        w = _world(plane_terrain(size_m=30.0, n=121))
        place_rover(w, -8.0, 1.0, 0.3)
        turn_to(w, 0.1)
        results.append(_hop(w, 2.5, LaunchErrors(0.0005, 0.01, -0.02)))
    a, b = results
    for key, val in vars(a).items():
        x, y = np.asarray(val), np.asarray(getattr(b, key))
        # NaN fields (e.g. rock_impact_time_s when no rock was touched) must be NaN in both runs
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), key


def test_calibration_is_cached_and_monotone(flat) -> None:
    cal = world_calibration(flat)
    assert np.all(np.diff(cal.speeds) > 0)
    files = list(cache_dir().glob("launch_calibration_*.json"))
    assert len(files) == 1 and set(json.loads(files[0].read_text())) >= {"compressions", "speeds"}
    again = get_calibration(flat.rover, flat.physics, G)
    assert np.array_equal(again.speeds, cal.speeds)
    v = 2.5
    assert cal.speed_for_compression(cal.compression_for_speed(v)) == pytest.approx(v, rel=1e-6)
    assert compression_std_for_speed_std(cal, 0.05, v) == pytest.approx(0.05 / cal.slope(v))


def test_speed_error_is_independent_of_distance(flat) -> None:
    dv = []
    for d in (2.0, 6.0):
        v = float(launch_speed(d, THETA, G, 0.0))
        place_rover(flat, -12.0, -2.0, 0.0)
        r = _hop(flat, v, launch_errors(flat, 0.1, 0.0, 0.0))
        dv.append(r.speed_actual - v)
    assert dv[0] == pytest.approx(0.1, abs=0.01) and dv[1] == pytest.approx(0.1, abs=0.01)


@pytest.mark.parametrize(("d_elev_deg", "d_azim_deg"), [(2.0, 0.0), (0.0, 2.0), (-2.1, -3.0)])
def test_launch_direction_errors(flat, d_elev_deg: float, d_azim_deg: float) -> None:
    """LaunchErrors turn the launch velocity by exactly d_elevation in elevation and d_azimuth in
    horizontal direction (on level ground, heading 0): no 1/cosΘ factor on the azimuth."""
    place_rover(flat, -12.0, 2.0, 0.0)
    heading = ro.heading_rad(flat)
    r = _hop(flat, 2.5, launch_errors(flat, 0.0, np.deg2rad(d_elev_deg), np.deg2rad(d_azim_deg)))
    assert np.degrees(r.launch_angle_actual_rad) == pytest.approx(45.0 + d_elev_deg, abs=0.3)
    assert np.degrees(ro.wrap_angle(r.heading_actual_rad - heading)) == pytest.approx(
        d_azim_deg, abs=0.3)
    # the total angular deviation is the one of the two angles combined on the sphere
    el, az = np.deg2rad(45.0 + d_elev_deg), np.deg2rad(d_azim_deg)
    expect = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    nominal = np.array([np.cos(THETA), 0.0, np.sin(THETA)])
    dev = np.degrees(np.arccos(np.clip(r.launch_direction_actual @ nominal, -1, 1)))
    assert dev == pytest.approx(np.degrees(np.arccos(np.clip(expect @ nominal, -1.0, 1.0))), abs=0.3)


def test_frames_are_current_and_on_the_grid(flat) -> None:
    place_rover(flat, -12.0, -4.0, 0.0)
    got: list[tuple[int, float, np.ndarray, np.ndarray]] = []

    def on_frame(i: int, t: float) -> None:
        world_from_cog = np.eye(4)
        world_from_cog[:3, :3], world_from_cog[:3, 3] = ro.body_rotation(flat), ro.cog_position(flat)
        got.append((i, t, world_from_cog, camera_pose_world(flat)))

    r = _hop(flat, 2.8, on_frame=on_frame)
    assert [g[0] for g in got] == list(range(len(got)))
    assert np.allclose([g[1] for g in got], 0.15 * np.arange(len(got)), atol=1e-9)
    assert got[-1][1] <= r.liftoff_time_s + r.flight_time_s + 1e-9
    v0 = r.launch_direction_actual * r.speed_actual
    for _, t, world_from_cog, pose in got[1:]:
        tau = t - r.liftoff_time_s
        # semi-implicit Euler adds -g·dt·t/2 (linear in t, so a parabola fit just absorbs it in v0)
        expect = r.liftoff_true + v0 * tau + 0.5 * np.array([0.0, 0.0, -G]) * (tau**2 + 0.002 * tau)
        assert np.linalg.norm(world_from_cog[:3, 3] - expect) < 1e-3  # a stale (pre-step) pose is ~7 mm off
        # the camera rides rigidly on the CoG frame (the retracted foot moves the CoG by < 1 mm)
        assert np.allclose(np.linalg.inv(world_from_cog) @ pose, r.cog_from_cam, atol=1e-3)
    assert mujoco.mj_name2id(flat.model, mujoco.mjtObj.mjOBJ_CAMERA, "body_cam") == flat.ids.camera


@pytest.mark.parametrize("heading_deg", [0.0, 90.0, 180.0])
def test_azimuth_error_on_tilted_ground_matches_the_planners_gain(heading_deg: float) -> None:
    """The launcher's azimuth error turns about the body's up axis: on a 15° plane the world azimuth moves
    by δ·cosΘ/cosθ (θ the launch's world elevation), the gain planner.ellipse.tilted_azimuth uses."""
    world = _world(plane_terrain(size_m=30.0, n=121, slope_deg=15.0))
    delta = np.deg2rad(3.0)
    az = {}
    for sign in (-1.0, 1.0):
        place_rover(world, 0.0, 0.0, np.deg2rad(heading_deg))
        r = _hop(world, 2.5, LaunchErrors(0.0, 0.0, sign * delta))
        az[sign] = r.heading_actual_rad
        theta = r.launch_angle_actual_rad
    measured = ((az[1.0] - az[-1.0] + np.pi) % (2 * np.pi) - np.pi) / (2 * delta)
    from hopsim.physics.launch_geometry import LaunchAttitude

    place_rover(world, 0.0, 0.0, np.deg2rad(heading_deg))
    att = LaunchAttitude.from_up(world.data.xmat[world.ids.rover_body].reshape(3, 3)[:, 2], THETA)
    mean_az = np.arctan2(np.sin(az[1.0]) + np.sin(az[-1.0]), np.cos(az[1.0]) + np.cos(az[-1.0]))
    predicted = float(att.azimuth_error_gain(mean_az))
    assert measured == pytest.approx(predicted, rel=0.03)
    assert predicted == pytest.approx(np.cos(THETA) / np.cos(theta), rel=0.06)  # the first-order form
    assert float(LaunchAttitude.level(THETA).azimuth_error_gain(0.3)) == pytest.approx(1.0, abs=1e-12)
