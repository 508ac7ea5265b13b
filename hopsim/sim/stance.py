"""Rover on the ground: placing it, letting it settle and turning it with the wheel."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from hopsim import mjcf_names as names
from hopsim.numerics import norm, plane_through_3_points, transform_points
from hopsim.sim import readouts as ro
from hopsim.sim.world import World

PLACE_GAP_M = 0.002  # drop height of the supports when placing
PLACE_MAX_S = 5.0  # settle limit when placing
SETTLE_CHECK_S = 0.01  # the still test runs at this interval
TURN_RATE_MAX = 1.5  # rad/s, body yaw rate at large errors
TURN_RATE_MIN = 0.3  # rad/s
TURN_GAIN = 3.0  # 1/s, yaw-rate command per rad of heading error
TURN_MAX_S = 20.0  # sim-time budget of one turn_to call
CONTROL_STEPS = 4  # wheel controller period in physics steps
# Wheel rolling sideways at the front pivots the rover about its foot: positive wheel spin
# (about body +x) drives the wheel towards body -y, i.e. a clockwise (negative) yaw.
WHEEL_YAW_SIGN = -1.0


def _yaw_quat(heading: float, normal: np.ndarray) -> np.ndarray:
    """Orientation with body z along ``normal`` and body x as close as possible to ``heading``."""
    z = normal / norm(normal)
    # body x: azimuth ``heading`` (of its horizontal projection, as readouts.heading_rad) in the plane ⟂ z
    x = np.array([np.cos(heading), np.sin(heading), -(np.cos(heading) * z[0] + np.sin(heading) * z[1]) / z[2]])
    x /= norm(x)
    y = np.cross(z, x)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.column_stack([x, y, z]).ravel())
    return q


def reset_joints(world: World) -> None:
    """Foot latched at q = 0, wheel servo holding the current angle, zero velocities."""
    m, d, ids = world.model, world.data, world.ids
    d.qvel[:] = 0.0
    d.qpos[ids.spring_qpos] = 0.0
    d.eq_active[ids.latch_eq] = 1
    m.eq_data[ids.latch_eq, 0] = 0.0  # latch set point back at q = 0 (hopsim.sim.launch.reach_ground)
    d.ctrl[ids.wheel_actuator] = d.qpos[ids.wheel_qpos]
    d.qacc_warmstart[:] = 0.0
    m.qpos_spring[ids.spring_qpos] = 0.0


def place_rover(world: World, x: float, y: float, heading_rad: float) -> None:
    """Stand the rover on the ground at (x, y) facing ``heading_rad`` and let it settle."""
    m, d, ids = world.model, world.data, world.ids
    q0 = ids.free_qpos
    # move it out of the way so the ground rays cannot hit it
    d.qpos[q0 : q0 + 3] = [0.0, 0.0, float(world.terrain.heights.max()) + 100.0]
    mujoco.mj_kinematics(m, d)
    fwd = np.array([np.cos(heading_rad), np.sin(heading_rad)])
    left = np.array([-fwd[1], fwd[0]])
    span = names.FOOT_PAD_HALF_SPAN_M
    fx, wx, gz = world.layout.contact[0], world.fixed.wheel_pos[0], world.fixed.ground_z
    supports = np.array([[fx, span, gz], [fx, -span, gz], [wx, 0.0, gz]])  # body frame, on the ground
    pts = [fwd * sx + left * sy for sx, sy, _ in supports]
    xyz = np.array([[x + p[0], y + p[1], ro.surface_height_ray(world, x + p[0], y + p[1])] for p in pts])
    if not np.isfinite(xyz[:, 2]).all():
        xyz[:, 2] = ro.terrain_height(world.terrain, x, y)
    gx, gy, _ = plane_through_3_points(xyz - [x, y, 0.0])  # the ground plane under the three supports
    if not (np.isfinite(gx) and np.isfinite(gy)):
        gx, gy = 0.0, 0.0
    quat = _yaw_quat(heading_rad, np.array([-gx, -gy, 1.0]))
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, quat)
    offsets = transform_points(supports, R.reshape(3, 3))
    # lift so that the lowest support clears the ground by PLACE_GAP_M
    z = float(np.max(xyz[:, 2] - offsets[:, 2])) + PLACE_GAP_M
    d.qpos[q0 : q0 + 3] = [x, y, z]
    d.qpos[q0 + 3 : q0 + 7] = quat
    reset_joints(world)
    mujoco.mj_forward(m, d)
    settle(world, PLACE_MAX_S)


def settle(world: World, max_time_s: float) -> bool:
    """Step until the rover has been still for ``physics.settle_time_s``; False on timeout."""
    m, d = world.model, world.data
    p = world.physics
    chunk = max(1, round(SETTLE_CHECK_S / m.opt.timestep))
    need = int(np.ceil(p.settle_time_s / (chunk * m.opt.timestep)))
    still = 0
    for _ in range(int(max_time_s / (chunk * m.opt.timestep))):
        mujoco.mj_step(m, d, nstep=chunk)
        still = still + 1 if ro.settle_speed(world) < p.settle_speed_mps else 0
        if still >= need:
            return True
    return False


@dataclass(frozen=True)
class TurnResult:
    """Outcome of a wheel turn."""

    heading_start_rad: float
    heading_final_rad: float
    heading_error_deg: float  # final - commanded, wrapped, deg
    duration_s: float  # sim time spent turning and settling
    success: bool  # |error| <= turn_tolerance_deg


def turn_to(world: World, heading_rad: float, yaw: Callable[[], float] | None = None,
            tolerance_deg: float | None = None) -> TurnResult:
    """Turn on the spot with the wheel (P control of the yaw rate), then let the rover settle.

    ``yaw()`` is the rover's own heading estimate (the mission passes its gyro-integrated
    :class:`hopsim.sim.sensing.AttitudeEstimator`); the default, the true body yaw, is for calibration
    and tests only. The result's headings and error are in the same (estimated) terms.
    ``tolerance_deg`` (default ``physics.turn_tolerance_deg``): the turn stops within a quarter of it.
    """
    m, d, ids = world.model, world.data, world.ids
    heading_now = yaw or (lambda: ro.heading_rad(world))
    tol = np.deg2rad(world.physics.turn_tolerance_deg if tolerance_deg is None else tolerance_deg)
    t0 = d.time
    h0 = heading_now()
    lever = float(world.fixed.wheel_pos[0] - world.layout.contact[0])
    wheel_per_yaw = WHEEL_YAW_SIGN * lever / world.fixed.wheel_radius  # wheel rad per body rad
    dt = m.opt.timestep
    for _attempt in range(4):
        err = ro.wrap_angle(heading_rad - heading_now())
        if abs(err) <= 0.5 * tol:
            break
        for _ in range(int(TURN_MAX_S / (CONTROL_STEPS * dt))):
            err = ro.wrap_angle(heading_rad - heading_now())
            if abs(err) <= 0.25 * tol or d.time - t0 > TURN_MAX_S:
                break
            # a floor on the rate: at creeping speeds the foot's static friction stalls the pivot
            rate = float(np.sign(err) * np.clip(TURN_GAIN * abs(err), TURN_RATE_MIN, TURN_RATE_MAX))
            # move the servo set point; keep it near the wheel so a slipping wheel does not wind up
            target = d.ctrl[ids.wheel_actuator] + wheel_per_yaw * rate * CONTROL_STEPS * dt
            wheel = d.qpos[ids.wheel_qpos]
            d.ctrl[ids.wheel_actuator] = float(np.clip(target, wheel - 0.5, wheel + 0.5))
            mujoco.mj_step(m, d, nstep=CONTROL_STEPS)
        d.ctrl[ids.wheel_actuator] = d.qpos[ids.wheel_qpos]
        settle(world, 5.0)
        if d.time - t0 > TURN_MAX_S:  # stuck (e.g. wedged against a rock): give up, report the error
            break
    err = ro.wrap_angle(heading_now() - heading_rad)
    return TurnResult(h0, heading_now(), float(np.degrees(err)), float(d.time - t0), abs(err) <= tol)
