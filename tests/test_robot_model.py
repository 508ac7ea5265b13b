"""The hopper model: compiles cleanly, masses/geometry, camera placement, contact restitution, IMU."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from hopsim import mjcf_names as names
from hopsim.render.config import CameraConfig
from hopsim.robot.config import RoverConfig
from hopsim.robot.geometry import launch_layout
from hopsim.sim import readouts as ro
from hopsim.sim.config import PhysicsConfig
from hopsim.sim.stance import place_rover
from hopsim.sim.world import (
    _measured_restitution,
    build_world,
    camera_pose_world,
    cog_from_cam,
    contact_damping,
    contact_solref,
)
from hopsim.testing.worlds import plane_terrain

G = 1.62


@pytest.fixture(scope="module")
def world():
    w = build_world(plane_terrain(size_m=10.0, n=41), RoverConfig(), CameraConfig(), PhysicsConfig(), G)
    place_rover(w, 0.3, -0.2, 0.4)
    return w


def test_compiles_and_steps_without_warnings(world) -> None:
    mujoco.mj_step(world.model, world.data, nstep=1000)
    assert ro.warning_count(world) == 0
    assert ro.state_is_finite(world)
    assert world.model.opt.timestep <= 0.002


def test_mass_size_and_cog_on_thrust_axis(world) -> None:
    m = world.model
    rover_bodies = [b for b in range(m.nbody) if m.body_rootid[b] == world.ids.rover_body]
    assert sum(m.body_mass[b] for b in rover_bodies) == pytest.approx(1.5)
    radius = m.geom_size[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, names.SHELL_GEOM)][0]
    assert 0.2 <= 2 * radius <= 0.3
    # whole-rover CoG lies on the line through the foot contact point along the launch direction
    lay = launch_layout(world.fixed, world.theta_rad, world.masses)
    r = lay.cog - lay.contact
    assert np.linalg.norm(r - np.dot(r, lay.direction) * lay.direction) < 1e-9
    assert np.degrees(np.arcsin(lay.direction[2])) == pytest.approx(45.0)
    mujoco.mj_forward(m, world.data)
    R = ro.body_rotation(world)
    cog_body = R.T @ (ro.cog_position(world) - world.data.xpos[world.ids.rover_body])
    assert np.linalg.norm(cog_body - world.layout.cog) < 1e-6


def test_standing_pose(world) -> None:
    assert ro.tilt_deg(world) < 0.5
    assert ro.cog_position(world)[2] == pytest.approx(world.standing_cog_height, abs=2e-3)


def test_camera_looks_forward_down_and_sees_no_rover_part(world) -> None:
    m, d = world.model, world.data
    mujoco.mj_forward(m, d)
    T = camera_pose_world(world)
    fwd = T[:3, 2]
    assert np.degrees(np.arcsin(-fwd[2])) == pytest.approx(30.0, abs=0.5)  # pitched down
    assert T[:3, 1][2] < 0  # image y points down
    cam = world.camera
    tan_y = np.tan(np.deg2rad(cam.fovy_deg) / 2)
    tan_x = tan_y * cam.width / cam.height
    world_from_cam = np.linalg.inv(T)
    # the spring fully extended is the worst case for the foot
    d.qpos[world.ids.spring_qpos] = 2 * world.rover.max_compression_m
    mujoco.mj_forward(m, d)
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    for g in range(m.ngeom):
        if m.body_rootid[m.geom_bodyid[g]] != world.ids.rover_body:
            continue
        c, h = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
        pts = d.geom_xpos[g] + (c + signs * h) @ d.geom_xmat[g].reshape(3, 3).T
        pc = pts @ world_from_cam[:3, :3].T + world_from_cam[:3, 3]
        inside = (pc[:, 2] > 0) & (np.abs(pc[:, 0]) < tan_x * pc[:, 2]) & (np.abs(pc[:, 1]) < tan_y * pc[:, 2])
        assert not inside.any(), mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
    d.qpos[world.ids.spring_qpos] = 0.0
    mujoco.mj_forward(m, d)


def test_cog_from_cam_is_rigid(world) -> None:
    a = cog_from_cam(world)
    mujoco.mj_step(world.model, world.data, nstep=50)
    mujoco.mj_forward(world.model, world.data)
    assert np.allclose(a, cog_from_cam(world), atol=1e-6)
    assert a[0, 3] > 0.1  # camera at the front, x forward in the CoG frame


def test_render_settings(world) -> None:
    m = world.model
    assert m.vis.quality.shadowsize == 0
    assert m.vis.global_.offwidth >= world.camera.width and m.vis.global_.offheight >= world.camera.height
    assert m.vis.map.znear * m.stat.extent == pytest.approx(0.01)
    assert m.nlight >= 1


@pytest.mark.parametrize("e", [0.15, 0.3, 0.6])
def test_contact_restitution_direct_solref(e: float) -> None:
    rover = RoverConfig(restitution=e)
    k, b = contact_solref(rover, 0.002)
    assert k < 0 and b < 0  # direct format
    assert _measured_restitution(-k, -b, 0.002) == pytest.approx(e, abs=0.01)
    assert contact_damping(rover.contact_stiffness, 0.6, 0.002) < contact_damping(rover.contact_stiffness, 0.3, 0.002)


def test_imu_reads_gravity_at_rest(world) -> None:
    m, d = world.model, world.data
    mujoco.mj_step(m, d, nstep=20)
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, names.IMU_ACCEL_SENSOR)
    acc = d.sensordata[m.sensor_adr[sid] : m.sensor_adr[sid] + 3]
    assert np.linalg.norm(acc) == pytest.approx(G, rel=0.05)
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, names.IMU_GYRO_SENSOR)
    assert np.linalg.norm(d.sensordata[m.sensor_adr[gid] : m.sensor_adr[gid] + 3]) < 0.05


def test_segmentation_render_shows_no_rover(world) -> None:
    renderer = mujoco.Renderer(world.model, 120, 160)  # conftest has checked for a GL backend
    renderer.enable_segmentation_rendering()
    d = world.data
    d.qpos[world.ids.spring_qpos] = 2 * world.rover.max_compression_m
    mujoco.mj_forward(world.model, d)
    renderer.update_scene(d, camera=names.CAMERA)
    seg = renderer.render()
    renderer.close()
    d.qpos[world.ids.spring_qpos] = 0.0
    mujoco.mj_forward(world.model, d)
    ids = set(np.unique(seg[..., 0][seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM]).tolist())
    rover = {g for g in range(world.model.ngeom) if world.model.body_rootid[world.model.geom_bodyid[g]]
             == world.ids.rover_body}
    assert world.ids.terrain_geom in ids
    assert not ids & rover
