"""Invariants over every shipped scenario: the world compiles, stands, hops and steps with no warnings."""

from __future__ import annotations

import numpy as np
import pytest

from hopsim.config import SCENARIO_DIR, load_scenario
from hopsim.physics.ballistics import launch_speed
from hopsim.sim import readouts
from hopsim.sim.hop import execute_hop, place_rover, turn_to
from hopsim.sim.world import build_world
from hopsim.terrain.generators import generate_terrain

SCENARIOS = sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


@pytest.mark.parametrize("name", SCENARIOS)
def test_world_compiles_stands_and_hops_without_warnings(name: str) -> None:
    cfg = load_scenario(name, ["terrain.texture_px=256"])
    terrain = generate_terrain(cfg.terrain, cfg.seed)
    world = build_world(terrain, cfg.rover, cfg.camera, cfg.physics, cfg.gravity_mps2)
    place_rover(world, cfg.start.x_m, cfg.start.y_m, np.deg2rad(cfg.start.heading_deg))
    assert readouts.tilt_deg(world) < 20.0  # standing on its feet at the start
    heading = float(np.arctan2(cfg.goal.y_m - cfg.start.y_m, cfg.goal.x_m - cfg.start.x_m))
    assert abs(turn_to(world, heading).heading_error_deg) <= cfg.physics.turn_tolerance_deg
    v = float(launch_speed(3.0, np.deg2rad(cfg.rover.launch_angle_deg), cfg.gravity_mps2, 0.0))
    frames: list[float] = []
    hop = execute_hop(world, v, frame_interval_s=cfg.camera.frame_interval_s,
                      on_frame=lambda i, t: frames.append(t), max_slope_deg=cfg.planner.max_slope_deg)
    assert readouts.warning_count(world) == 0
    assert np.all(np.isfinite(world.data.qpos))
    assert hop.speed_actual == pytest.approx(v, rel=0.02)
    assert frames and frames[0] == 0.0 and np.allclose(np.diff(frames), cfg.camera.frame_interval_s, atol=1e-6)
