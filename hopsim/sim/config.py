"""Physics and hop-execution parameters (owned by hopsim/sim)."""

from __future__ import annotations

from hopsim.configbase import Section, param


class PhysicsConfig(Section):
    """Integrator and landing/settling thresholds."""

    timestep_s: float = param(0.002, unit="s", doc="physics timestep", gt=0, le=0.002)
    settle_speed_mps: float = param(0.02, unit="m/s", doc="speed below which the rover counts as still", gt=0)
    settle_time_s: float = param(0.5, unit="s", doc="time it must stay still to count as settled", gt=0)
    hop_time_limit_s: float = param(30.0, unit="s", doc="limit for one hop from release to rest", gt=0)
    turn_tolerance_deg: float = param(2.0, unit="deg", doc="heading error at which turning stops", gt=0)
    aim_tolerance_deg: float = param(
        0.3, unit="deg", gt=0, le=5,
        doc="the rover re-turns until its sensed launch azimuth is this close to the target's (rough ground "
            "changes the tilt as it turns)")
    rock_impact_speed_mps: float = param(
        0.5, unit="m/s", ge=0,
        doc="a rover contact with a rock face (normal more than α from vertical) approached faster than this, "
            "at any time in flight or while bouncing, is a collision")
    max_launch_retries: int = param(
        2, unit="-", ge=0, le=10,
        doc="launch attempts after one the IMU saw fail (push under half the speed) before the hop ends as `stuck`")


class NoiseConfig(Section):
    """Injected execution and sensor errors (1-σ, Gaussian); the planner's error ellipse uses the same
    values (definitions in ``hopsim.sim.launch``)."""

    launch_angle_deg: float = param(
        2.0, unit="deg", ge=0, le=30,
        doc="Δθ: error of each launch angle, the elevation and the horizontal launch direction")
    launch_speed_mps: float = param(0.05, unit="m/s", doc="Δv: launch-speed error from spring compression", ge=0)
    position_m: float = param(
        0.1, unit="m", ge=0, doc="Δs: error per horizontal axis of the position estimate relative to its map, "
                                 "added at each landing")
    imu_tilt_deg: float = param(
        0.2, unit="deg", ge=0, le=10,
        doc="error per axis of the attitude the accelerometer senses at rest (MEMS bias of ~3 mg)")
    imu_speed_frac: float = param(
        0.003, unit="-", ge=0, le=0.2,
        doc="relative error of the lift-off speed from integrating the accelerometer through the push "
            "(MEMS scale-factor error); vision checks the parabola's scale against it")
    gyro_bias_deg_per_h: float = param(
        10.0, unit="deg/h", ge=0, doc="1-σ of the gyro's constant yaw-rate bias, drawn once per mission (MEMS grade)")
    gyro_arw_deg_per_sqrt_h: float = param(
        0.3, unit="deg/sqrt(h)", ge=0, doc="angle random walk of the integrated gyro yaw (MEMS grade)")
