"""The mission's execution step: aim (attitude-aware), turn, launch with the injected errors, fly
with the camera, land; retry a launch the IMU saw fail, within ``physics.max_launch_retries``."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hopsim.config import ScenarioConfig
from hopsim.mission.noise import HopNoise, NoiseStreams
from hopsim.planning.base import PlanResult
from hopsim.planning.launch_geometry import LaunchAttitude
from hopsim.render.camera import BodyCamera
from hopsim.render.frames import FrameSet, PinholeIntrinsics
from hopsim.robot.world import World
from hopsim.sim import outcomes
from hopsim.sim.aim import Aim, aim_and_turn
from hopsim.sim.hop import HopResult, execute_hop, launch_errors
from hopsim.sim.sensing import AttitudeEstimator


@dataclass
class Execution:
    """One executed hop (the attempt that flew, or the last failed one)."""

    aim: Aim
    hop: HopResult
    frames: FrameSet
    noise: HopNoise  # the injected errors of that attempt
    attempts: int  # launches tried (1 = no retry)
    yaw_estimate_at_launch_rad: float  # the rover's body-yaw estimate at release (vision's heading reference)
    yaw_error_at_launch_rad: float  # estimate - truth at release (evaluation, and the oracle's map frame)
    position_est_at_launch: np.ndarray  # (3,) the rover's CoG estimate at release (after the turns)


def execute_plan(world: World, camera: BodyCamera | None, plan: PlanResult, position_est: np.ndarray, noise: HopNoise,
                 streams: NoiseStreams, estimator: AttitudeEstimator, attitude: LaunchAttitude | None,
                 cfg: ScenarioConfig, max_speed_mps: float,
                 ground_slope_deg: Callable[[np.ndarray], float] | None) -> Execution:
    """Fly ``plan`` from where the rover rests; a failed launch is retried with fresh errors.
    ``camera`` None flies without frames (``hopsim dispersion``).

    The rover keeps its map and its position estimate across retries: it knows from the IMU that it
    did not fly, and re-aims from its sensed attitude (the failed push may have shifted it).
    """
    rng = streams.camera_rng()
    assert plan.target is not None
    for attempt in range(1 + cfg.physics.max_launch_retries):
        hop_noise = noise if attempt == 0 else streams.draw_retry()
        aim = aim_and_turn(world, estimator, position_est, plan.target, world.standing_cog_height, max_speed_mps,
                           attitude if attempt == 0 else None)
        position_est = aim.position_est
        frames = (camera.new_frameset(world.cog_from_cam) if camera is not None
                  else FrameSet(PinholeIntrinsics(1, 1, 1.0, 1.0, 0.5, 0.5)))

        def on_frame(index: int, t: float, frames: FrameSet = frames) -> None:
            assert camera is not None
            frames.frames.append(camera.capture(world.data, index, t, rng))

        yaw_est, yaw_err = estimator.update(world), estimator.yaw_error_rad(world)
        errors = launch_errors(world, hop_noise.speed_error_mps, hop_noise.elevation_error_rad,
                               hop_noise.azimuth_error_rad)
        hop = execute_hop(world, aim.speed_mps, errors, frame_interval_s=cfg.camera.frame_interval_s,
                          on_frame=on_frame if camera is not None else None, max_slope_deg=cfg.planner.max_slope_deg,
                          ground_slope_deg=ground_slope_deg)
        estimator.update(world)  # the gyro integrates through flight, bounces and settling
        frames.cog_from_cam = hop.cog_from_cam  # with this hop's trim and tilt applied (they move the CoG)
        if hop.outcome != outcomes.STUCK:
            break
    return Execution(aim, hop, frames, hop_noise, attempt + 1, yaw_est, yaw_err, position_est)
