"""Hop outcomes are detected: collision, unsafe slope, tipping, out of bounds, time limit."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from hopsim.physics.ballistics import launch_speed
from hopsim.render.config import CameraConfig
from hopsim.robot.config import RoverConfig
from hopsim.sim import outcomes
from hopsim.sim.config import PhysicsConfig
from hopsim.sim.hop import execute_hop, place_rover
from hopsim.sim.world import build_world
from hopsim.testing.worlds import make_rock, plane_terrain, with_rocks

G = 1.62
THETA = np.deg2rad(45.0)


pytestmark = pytest.mark.usefixtures("isolated_cache")  # calibration measured afresh, not read from .cache


def _hop(world, v: float, max_slope_deg: float = 20.0):
    return execute_hop(world, v, frame_interval_s=0.15, on_frame=None, max_slope_deg=max_slope_deg)


def test_collision_with_a_rock_in_the_path() -> None:
    # the rock stands on the ballistic landing point (x = -1): the descending flight strikes its
    # face (a rock centred further back, at x = -1.5, is overflown and landed on from the top,
    # which is judged by the rest rules, not as a collision)
    terrain = with_rocks(plane_terrain(size_m=20.0, n=81), [make_rock((-0.8, 0.0), 0.5)])
    world = build_world(terrain, RoverConfig(), CameraConfig(), PhysicsConfig(), G)
    place_rover(world, -6.0, 0.0, 0.0)
    r = _hop(world, float(launch_speed(5.0, THETA, G, 0.0)))
    assert r.outcome == outcomes.COLLISION
    assert r.touchdown_true[0] < -1.0  # stopped by the rock before the ballistic landing point
    assert r.rock_impact_speed_mps > world.physics.rock_impact_speed_mps
    # struck at the first contact, i.e. in flight
    assert r.rock_impact_time_s == pytest.approx(r.liftoff_time_s + r.flight_time_s, abs=0.01)


def test_clear_path_lands() -> None:
    terrain = with_rocks(plane_terrain(size_m=20.0, n=81), [make_rock((-1.5, 3.0), 0.5)])
    world = build_world(terrain, RoverConfig(), CameraConfig(), PhysicsConfig(), G)
    place_rover(world, -6.0, 0.0, 0.0)
    assert _hop(world, float(launch_speed(5.0, THETA, G, 0.0))).outcome == outcomes.LANDED


def _slope_hop(slope_deg: float, heading: float, max_slope_deg: float):
    world = build_world(plane_terrain(size_m=30.0, n=121, slope_deg=slope_deg), RoverConfig(), CameraConfig(),
                        PhysicsConfig(), G)
    place_rover(world, 0.0, -3.0, heading)
    return world, _hop(world, 2.0, max_slope_deg=max_slope_deg)


def test_unsafe_slope_on_tilted_ground() -> None:
    # up the slope: lands on its feet (tilt = slope), but on 20°. (Across a 20° slope the rover now
    # rolls onto its side after landing, rest tilt ~70°: tipped, so that no longer tests this rule.)
    _, r = _slope_hop(20.0, 0.0, 15.0)
    assert r.outcome == outcomes.UNSAFE_LANDING
    assert r.rest_slope_deg == pytest.approx(20.0, abs=1.0)
    assert r.rest_tilt_deg == pytest.approx(20.0, abs=2.0)
    _, r = _slope_hop(20.0, 0.0, 25.0)
    assert r.outcome == outcomes.LANDED


def test_tipping_on_steep_ground() -> None:
    # uphill on 31°: falls back on its shell (with the shell's rolling resistance it now stays on its
    # feet on 25°, rest tilt 25°; it tips from ~30° up: rest tilt 81° at 31°)
    world, r = _slope_hop(31.0, 0.0, 15.0)
    assert r.rest_tilt_deg > world.rover.max_tip_deg
    assert r.outcome == outcomes.TIPPED


def test_tipped_is_detected() -> None:
    world = build_world(plane_terrain(size_m=20.0, n=81), RoverConfig(), CameraConfig(), PhysicsConfig(), G)
    place_rover(world, 0.0, 0.0, 0.0)
    d, q0 = world.data, world.ids.free_qpos
    d.qpos[q0 + 2] += 0.2
    d.qpos[q0 + 3 : q0 + 7] = [0.0, 1.0, 0.0, 0.0]  # upside down
    mujoco.mj_forward(world.model, d)
    r = _hop(world, 0.3)
    assert r.rest_tilt_deg > 120 and r.outcome == outcomes.TIPPED


def test_out_of_bounds_near_the_edge() -> None:
    world = build_world(plane_terrain(size_m=12.0, n=49), RoverConfig(), CameraConfig(), PhysicsConfig(), G)
    place_rover(world, 3.5, 0.0, 0.0)
    assert _hop(world, float(launch_speed(7.0, THETA, G, 0.0))).outcome == outcomes.OUT_OF_BOUNDS


def test_time_limit() -> None:
    world = build_world(plane_terrain(size_m=20.0, n=81), RoverConfig(), CameraConfig(),
                        PhysicsConfig(hop_time_limit_s=1.0), G)
    place_rover(world, -5.0, 0.0, 0.0)
    assert _hop(world, float(launch_speed(5.0, THETA, G, 0.0))).outcome == outcomes.TIME_LIMIT


def test_classify_precedence() -> None:
    base = dict(physics_error=False, out_of_bounds=False, time_limit=False, collision=False,
                rest_tilt_deg=0.0, max_tip_deg=60.0, rest_slope_deg=5.0, max_slope_deg=20.0)
    assert outcomes.classify(**base) == outcomes.LANDED
    assert outcomes.classify(**{**base, "rest_slope_deg": 25.0}) == outcomes.UNSAFE_LANDING
    assert outcomes.classify(**{**base, "rest_slope_deg": 25.0, "rest_tilt_deg": 90.0}) == outcomes.TIPPED
    assert outcomes.classify(**{**base, "collision": True, "rest_tilt_deg": 90.0}) == outcomes.COLLISION
    assert outcomes.classify(**{**base, "physics_error": True, "out_of_bounds": True}) == outcomes.PHYSICS_ERROR
    # a failed launch is stuck before the slope rule, after the in-flight failures; a tipped rover is tipped
    assert outcomes.classify(**{**base, "stuck": True, "rest_slope_deg": 25.0}) == outcomes.STUCK
    assert outcomes.classify(**{**base, "stuck": True, "rest_tilt_deg": 90.0}) == outcomes.TIPPED
    assert outcomes.classify(**{**base, "stuck": True, "collision": True}) == outcomes.COLLISION
    assert outcomes.classify(**{**base, "time_limit": True, "collision": True}) == outcomes.TIME_LIMIT
    assert set(outcomes.ALL_OUTCOMES) == {"landed", "collision", "tipped", "unsafe_landing", "out_of_bounds",
                                         "physics_error", "time_limit", "stuck"}
