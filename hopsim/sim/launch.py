"""The spring launcher: injected errors, arming (tilt + preload), release and re-latch.

The spring is preloaded by moving its rest position (``model.qpos_spring`` = springref) to the
compression while the latch equality holds the foot at q = 0, so the stance does not change with the
compression. Releasing deactivates the latch; the foot pushes on the ground until it lifts off.

The noise model (one definition; ``hopsim.sim.config.NoiseConfig`` holds the σ's, the mission draws
them in ``hopsim.mission.noise``, the planner's ellipse in ``hopsim.planning.ellipse`` uses the same):
  * Δθ (``noise.launch_angle_deg``) is the 1-σ error of EACH of the two angles of the launch
    direction: the elevation above the horizontal (along-range error through ∂f/∂Θ, Eq. 2) and the
    horizontal launch direction (azimuth; cross-range error d·sinΔθ, Eq. 3). Both are angles the
    paper's equations use directly, so the azimuth error is a rotation about the vertical and is NOT
    divided by cosΘ (an earlier sampler did that: its cross-range dispersion was 1/cos45° = √2 wider
    than the ellipse).
  * Δv (``noise.launch_speed_mps``) is the 1-σ launch-speed error, realised as a spring-compression
    error through the calibration's mean slope (so it does not depend on the hop, as the paper says).
  * Δs (``noise.position_m``) is the 1-σ error, per horizontal axis, of the position estimate relative
    to the map it plans on, added at each landing.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hopsim.robot.geometry import launch_layout
from hopsim.sim.world import World, apply_layout

ARM_HOLD_S = 0.1  # let the latch take the preload before releasing (same in calibration and hops)
PUSH_TIMEOUT_S = 0.3  # the foot must leave the ground within this time after release
REACH_STEP_M = 0.0005  # foot extension steps when it hangs in the air (see reach_ground)
REACH_MAX_M = 0.02
REACH_SETTLE_STEPS = 5


@dataclass(frozen=True)
class LaunchErrors:
    """Execution errors injected into one launch (drawn by the caller from seeded streams).

    ``compression_m`` is added to the spring compression. The launch direction is turned by
    ``d_elevation_rad`` (about the body's lateral axis, up positive) and ``d_azimuth_rad`` (about the
    body's up axis, counter-clockwise): on level ground these are exactly the elevation and horizontal
    direction errors of the module docstring.
    """

    compression_m: float = 0.0
    d_elevation_rad: float = 0.0
    d_azimuth_rad: float = 0.0


NO_ERRORS = LaunchErrors()


def arm(world: World, compression_m: float, errors: LaunchErrors, trim_m: float = 0.0) -> float:
    """Tilt the axis by the errors (and the pitch trim), latch the foot on the ground and preload the
    spring; returns the foot's extension to the ground (:func:`reach_ground`)."""
    m, d, ids = world.model, world.data, world.ids
    layout = launch_layout(
        world.fixed, world.theta_rad, world.masses, errors.d_elevation_rad, errors.d_azimuth_rad, trim_m
    )
    apply_layout(world, layout)
    d.eq_active[ids.latch_eq] = 1
    d.ctrl[ids.wheel_actuator] = d.qpos[ids.wheel_qpos]
    reach = reach_ground(world)
    m.qpos_spring[ids.spring_qpos] = reach + float(np.clip(compression_m, 0.0, 2.0 * world.rover.max_compression_m))
    for _ in range(round(ARM_HOLD_S / m.opt.timestep)):
        mujoco.mj_step(m, d)
    return reach


def _foot_touches(world: World) -> bool:
    d, ids = world.data, world.ids
    n = int(d.ncon)
    return any(int(g) in ids.foot_geoms for g in (*d.contact.geom1[:n], *d.contact.geom2[:n]))


def reach_ground(world: World) -> float:
    """Lower the latched foot until a pad bears on the ground; returns that extension (m, usually 0).

    A rover resting on its shell (a bump under the belly) has its pads a fraction of a millimetre in
    the air: released there, the foot's free stroke slams into the ground and the launch lost up to
    two thirds of its speed. A real hopper presses its foot down before it fires; so does this one,
    by moving the latch's set point in REACH_STEP_M steps (the shell lifts off the bump as it does).
    """
    m, d, ids = world.model, world.data, world.ids
    reach = 0.0
    while not _foot_touches(world) and reach < REACH_MAX_M:
        reach += REACH_STEP_M
        m.eq_data[ids.latch_eq, 0] = reach
        for _ in range(REACH_SETTLE_STEPS):
            mujoco.mj_step(m, d)
    return reach


def release(world: World) -> None:
    world.data.eq_active[world.ids.latch_eq] = 0


def relatch(world: World) -> None:
    """Re-engage the latch after lift-off; it pulls the foot back to q = 0 (internal force only)."""
    world.model.eq_data[world.ids.latch_eq, 0] = 0.0
    world.data.eq_active[world.ids.latch_eq] = 1


PUSH_DT_S = 5e-5  # sub-step during the push: the light foot on the stiff spring needs it (no spin)


@dataclass(frozen=True)
class Liftoff:
    """State when the last contact broke after release."""

    ok: bool  # False if the foot never left the ground within PUSH_TIMEOUT_S
    time_s: float  # since release
    cog: np.ndarray  # (3,) CoG at lift-off
    velocity: np.ndarray  # (3,) CoG velocity at lift-off


def push(world: World, compression_m: float, reach_m: float = 0.0) -> Liftoff:
    """Run the push from release to lift-off in sub-steps, then re-latch the foot.

    Runs whole main time steps (groups of sub-steps) so frame times stay on the main grid. When the
    spring reaches its free length the foot is unloaded: its spikes stop gripping and the latch pulls
    it back in, so it does not drag on the ground while leaving it.
    """
    m, d, ids = world.model, world.data, world.ids
    dt = m.opt.timestep
    n_sub = max(1, round(dt / PUSH_DT_S))
    saved_friction = m.geom_friction[:, 0].copy()
    # The wheel leaves the ground at once in rigid physics, but MuJoCo's convex contact model lets a
    # sliding contact build up normal force to supply friction: 0.25 ms of that at the wheel pitches
    # the rover by ~0.1 rad/s. No grip at the wheel during the push removes the artifact.
    m.geom_friction[ids.wheel_geom, 0] = 0.0
    t0 = d.time
    release(world)
    unloaded = False
    result = None
    m.opt.timestep = dt / n_sub
    try:
        for _ in range(int(PUSH_TIMEOUT_S / dt)):
            for _ in range(n_sub):
                mujoco.mj_step(m, d)
                if not unloaded and d.qpos[ids.spring_qpos] >= reach_m + compression_m:
                    m.geom_friction[list(ids.foot_geoms), 0] = 0.0
                    relatch(world)
                    m.qpos_spring[ids.spring_qpos] = 0.0
                    unloaded = True
                # Lift-off needs the spring unloaded: before that, a contact count of zero for one
                # sub-step is the shell or a pad breaking contact while the foot still pushes (a
                # rover resting on its shell lost the whole push to this test, |v| = 0.02 m/s).
                if result is None and unloaded and d.ncon == 0:  # contacts of the pre-step state
                    a = ids.cog_vel_adr
                    result = Liftoff(True, d.time - m.opt.timestep - t0, d.subtree_com[ids.rover_body].copy(),
                                     d.sensordata[a : a + 3].copy())
            if result is not None:
                break
    finally:
        m.opt.timestep = dt
        m.geom_friction[:, 0] = saved_friction
        relatch(world)
        m.qpos_spring[ids.spring_qpos] = 0.0
    if result is None:
        a = ids.cog_vel_adr
        return Liftoff(False, d.time - t0, d.subtree_com[ids.rover_body].copy(), d.sensordata[a : a + 3].copy())
    return result
