"""What the rover senses of its own attitude: the accelerometer at rest and an integrated gyro.

Nothing here gives the loop ground truth: roll and pitch come from the accelerometer's reading of
gravity (plus a seeded tilt error, ``noise.imu_tilt_deg``), yaw from integrating the gyro.

Simplification standing in for the gyro: the strapdown integration of the rate gyro is modelled as
the true yaw increment plus the integrated sensor error, a constant bias drawn once per mission
(``noise.gyro_bias_deg_per_h``) and angle random walk (``noise.gyro_arw_deg_per_sqrt_h``). That is
what integrating a gyro with those errors yields, without integrating every physics step in Python.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hopsim import mjcf_names as names
from hopsim.numerics import dot, matmul, norm
from hopsim.sim import readouts as ro
from hopsim.sim.world import World

_SECONDS_PER_HOUR = 3600.0


def accelerometer_up(world: World) -> np.ndarray:
    """Unit 'up' in the body frame from the accelerometer (at rest it reads the reaction to gravity)."""
    m, d = world.model, world.data
    mujoco.mj_forward(m, d)
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, names.IMU_ACCEL_SENSOR)
    a = d.sensordata[m.sensor_adr[sid] : m.sensor_adr[sid] + 3].astype(float)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, names.IMU_SITE)
    # the accelerometer reads in its site frame; express it in the rover body frame
    body_from_site = matmul(world.data.xmat[world.ids.rover_body].reshape(3, 3).T, d.site_xmat[site].reshape(3, 3))
    up = matmul(body_from_site, a)
    return up / norm(up)


def rotation_from_up_and_heading(up_body: np.ndarray, heading_rad: float) -> np.ndarray:
    """world_from_body with world up = ``up_body`` in the body and the body x axis at ``heading_rad``.

    The minimal rotation taking ``up_body`` to world z fixes roll and pitch; a rotation about world z
    then puts the horizontal projection of body x on the heading.
    """
    u = np.asarray(up_body, float) / norm(up_body)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(u, z)
    s, c = norm(axis), float(dot(u, z))
    if s < 1e-12:
        tilt = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    else:
        k = axis / s
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        tilt = np.eye(3) + s * K + (1 - c) * matmul(K, K)
    x = tilt[:, 0]
    psi = heading_rad - np.arctan2(x[1], x[0])
    cz, sz = np.cos(psi), np.sin(psi)
    return matmul(np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]]), tilt)


@dataclass
class AttitudeEstimator:
    """The rover's attitude knowledge over a mission: gyro-integrated yaw, accelerometer tilt at rest."""

    rng: np.random.Generator  # the mission's IMU noise stream
    tilt_sigma_rad: float
    arw_rad_per_sqrt_s: float
    bias_rad_per_s: float
    yaw_est_rad: float = 0.0
    _yaw_true_ref: float = 0.0  # true yaw at the last update (the sensor model's reference)
    _time_ref: float = 0.0

    @staticmethod
    def start(world: World, rng: np.random.Generator, imu_tilt_deg: float, gyro_bias_deg_per_h: float,
              gyro_arw_deg_per_sqrt_h: float, initial_heading_rad: float) -> AttitudeEstimator:
        """Begin with the mission's known start heading; draws the gyro bias once."""
        bias = float(rng.normal()) * np.deg2rad(gyro_bias_deg_per_h) / _SECONDS_PER_HOUR
        est = AttitudeEstimator(rng, float(np.deg2rad(imu_tilt_deg)),
                                float(np.deg2rad(gyro_arw_deg_per_sqrt_h)) / np.sqrt(_SECONDS_PER_HOUR), bias,
                                float(initial_heading_rad))
        est._yaw_true_ref, est._time_ref = ro.heading_rad(world), float(world.data.time)
        return est

    def update(self, world: World) -> float:
        """Integrate the gyro up to now; returns the yaw estimate (rad, ccw from +x)."""
        yaw, t = ro.heading_rad(world), float(world.data.time)
        dt = max(t - self._time_ref, 0.0)
        # always one draw per update, so the stream's use does not depend on the hop's duration
        walk = float(self.rng.normal()) * self.arw_rad_per_sqrt_s * np.sqrt(dt)
        self.yaw_est_rad = ro.wrap_angle(self.yaw_est_rad + ro.wrap_angle(yaw - self._yaw_true_ref)
                                         + self.bias_rad_per_s * dt + walk)
        self._yaw_true_ref, self._time_ref = yaw, t
        return self.yaw_est_rad

    def correct_yaw(self, delta_rad: float) -> float:
        """Apply an external yaw fix (vision: the yaw ICP turned the new map by to fit the previous
        one, i.e. the error of the heading the reconstruction was anchored on); returns the estimate."""
        self.yaw_est_rad = ro.wrap_angle(self.yaw_est_rad + float(delta_rad))
        return self.yaw_est_rad

    def yaw_error_rad(self, world: World) -> float:
        """Estimate minus truth (evaluation and the oracle's map frame only)."""
        return ro.wrap_angle(self.yaw_est_rad - ro.heading_rad(world))

    def attitude_at_rest(self, world: World) -> np.ndarray:
        """world_from_body as sensed now (accelerometer tilt with its error, integrated yaw)."""
        self.update(world)
        up = accelerometer_up(world)
        e = self.rng.normal(size=2) * self.tilt_sigma_rad  # small rotation about body x and y
        ex = np.array([[1, 0, 0], [0, np.cos(e[0]), -np.sin(e[0])], [0, np.sin(e[0]), np.cos(e[0])]])
        ey = np.array([[np.cos(e[1]), 0, np.sin(e[1])], [0, 1, 0], [-np.sin(e[1]), 0, np.cos(e[1])]])
        return rotation_from_up_and_heading(matmul(matmul(ex, ey), up), self.yaw_est_rad)
