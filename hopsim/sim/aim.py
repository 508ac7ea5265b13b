"""Attitude-aware aiming: from a landing target to the wheel heading and the launch speed.

The launch axis is fixed in the body, so on tilted ground it does not point at Θ above the heading.
The rover senses its attitude at rest (:class:`hopsim.sim.sensing.AttitudeEstimator`), turns to the
heading whose launch azimuth points at the target (:class:`hopsim.physics.launch_geometry.LaunchAttitude`),
senses again after the turn and picks the speed that reaches the target at the elevation the launch
will actually have (Eq. 1 inverted with that elevation, not the nominal Θ). Only the rover's own
estimates enter: the target and its position estimate, the IMU attitude and the gyro-integrated yaw.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hopsim.numerics import dot, matmul
from hopsim.physics.ballistics import launch_speed
from hopsim.physics.launch_geometry import LaunchAttitude, azimuth_elevation, launch_direction
from hopsim.sim.calibration import world_calibration
from hopsim.sim.sensing import AttitudeEstimator
from hopsim.sim.stance import TurnResult, turn_to
from hopsim.sim.world import World

AIM_CORRECTIONS = 4  # re-turns after the first turn before the rover launches with what it has


@dataclass(frozen=True)
class Aim:
    """What the rover commands for one launch, in its own estimated terms."""

    heading_rad: float  # body heading after the turn (estimated yaw)
    launch_azimuth_rad: float  # azimuth the launch axis points to after the turn (sensed attitude)
    launch_elevation_rad: float  # elevation of the launch axis after the turn (sensed attitude)
    speed_mps: float  # commanded launch speed
    reachable: bool  # False: the target needs more than the spring's top speed (speed is clipped)
    turn: TurnResult
    position_est: np.ndarray  # (3,) CoG estimate after the turn (it pivots about the foot)
    world_from_body_sensed: np.ndarray  # (3, 3) the last sensed attitude at rest (IMU)


def sensed_launch_attitude(world: World, estimator: AttitudeEstimator) -> LaunchAttitude:
    """The launch geometry for the attitude the rover senses now (level if it lies on its side)."""
    return _launch_attitude(estimator.attitude_at_rest(world), world.theta_rad, LaunchAttitude.level(world.theta_rad))


def _launch_attitude(world_from_body: np.ndarray, theta_rad: float, fallback: LaunchAttitude) -> LaunchAttitude:
    try:
        return LaunchAttitude.from_up(world_from_body[:, 2], theta_rad)
    except ValueError:  # tilted too far to aim by turning: the fallback geometry is its best guess
        return fallback


def aim_and_turn(world: World, estimator: AttitudeEstimator, position_est: np.ndarray, target: np.ndarray,
                 standing_cog_height_m: float, max_speed_mps: float,
                 attitude: LaunchAttitude | None = None) -> Aim:
    """Turn so the launch points at ``target`` (world, ground point) and choose the speed.

    ``position_est`` is the CoG estimate; ``attitude`` the launch geometry sensed before planning
    (sensed afresh if None).
    """
    att = attitude or sensed_launch_attitude(world, estimator)
    # The wheel pivots the rover about its foot, so the CoG moves a few cm as it turns: dead-reckon it
    # from the foot's place (fixed on the ground) and the sensed attitude before and after.
    foot_from_cog = world.layout.contact - world.layout.cog  # body frame
    foot = np.asarray(position_est, float) + matmul(estimator.attitude_at_rest(world), foot_from_cog)
    delta = np.asarray(target[:2], float) - np.asarray(position_est[:2], float)
    distance, azimuth = float(np.hypot(*delta)), float(np.arctan2(delta[1], delta[0]))
    tol = np.deg2rad(world.physics.aim_tolerance_deg)
    turn = turn_to(world, att.heading_for_azimuth(azimuth), yaw=lambda: estimator.update(world))
    # Closed loop on the sensed launch azimuth: on rough ground the tilt changes as the rover turns
    # (the three supports find other ground), so the first turn can leave the launch degrees off the
    # target although the heading is right; re-sense, re-solve and turn again (fine tolerance).
    for _ in range(AIM_CORRECTIONS):
        R = estimator.attitude_at_rest(world)
        az, el = azimuth_elevation(launch_direction(R, world.theta_rad))
        miss = (azimuth - az + np.pi) % (2 * np.pi) - np.pi
        if abs(miss) <= tol:
            break
        att = _launch_attitude(R, world.theta_rad, att)
        turn = turn_to(world, att.heading_for_azimuth(azimuth), yaw=lambda: estimator.update(world),
                       tolerance_deg=world.physics.aim_tolerance_deg)
    else:
        R = estimator.attitude_at_rest(world)
        az, el = azimuth_elevation(launch_direction(R, world.theta_rad))
    position_est = foot - matmul(R, foot_from_cog)
    h = float(position_est[2]) - standing_cog_height_m - float(target[2])
    # any residual azimuth error cannot be removed without turning again; the along-range distance
    # to the target is what the speed can still serve
    delta = np.asarray(target[:2], float) - position_est[:2]
    distance, azimuth = float(np.hypot(*delta)), float(np.arctan2(delta[1], delta[0]))
    along = distance * max(np.cos(az - azimuth), 0.5)
    v = float(launch_speed(along, el, world.gravity_mps2, h))
    cal = world_calibration(world)
    u = np.array([np.cos(az), np.sin(az)])
    for _ in range(2):  # the flight starts where the push leaves the CoG (calibration), not at rest
        if not np.isfinite(v):
            break
        off = matmul(R, cal.liftoff_offset_body(cal.compression_for_speed(v)))
        v = float(launch_speed(along - float(dot(off[:2], u)), el, world.gravity_mps2, h + float(off[2])))
    reachable = bool(np.isfinite(v) and v <= max_speed_mps)
    if not np.isfinite(v):  # below the ascending branch's reach: hop as far as the flat range allows
        v = float(launch_speed(distance, el, world.gravity_mps2, 0.0))
    return Aim(float(turn.heading_final_rad), az, el, float(min(v, max_speed_mps)), reachable, turn, position_est,
               np.asarray(R, float).copy())
