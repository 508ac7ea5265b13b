"""One hop: arm the launcher, release, fly (with camera frames), land, bounce, settle, classify.

Points and frames: every position in :class:`HopResult` is the whole-rover centre of mass (CoG,
``data.subtree_com`` of the rover) in the world frame, except ``trajectory`` which holds the body
frame origin (the nominal CoG, within a few mm of it) and orientation for videos.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from hopsim.robot.world import World, cog_from_cam
from hopsim.sim import outcomes
from hopsim.sim import readouts as ro
from hopsim.sim.calibration import world_calibration
from hopsim.sim.launch import NO_ERRORS, LaunchErrors, arm, push
from hopsim.sim.stance import TurnResult, place_rover, turn_to

__all__ = ["HopResult", "LaunchErrors", "TurnResult", "execute_hop", "launch_errors", "place_rover", "turn_to"]

TRAJECTORY_HZ = 20.0
MIN_BOUNCE_AIRTIME_S = 0.03  # shorter contact gaps are chatter, not bounces
GROUND_CHECK_S = 0.01  # after touchdown, outcome / settle checks run at this interval
FLIGHT_CHUNK = 10  # steps per call while high above the ground
CHECK_EVERY = 10  # steps between bounds / time checks in flight (NaN and MuJoCo warnings: every step)
# The rover notices a failed launch from its IMU: the velocity change it integrates from the
# accelerometer over the push is under this fraction of the commanded speed. (Simplification standing
# in for that integration: the CoG speed at lift-off, which is what it measures.) A failed launch
# leaves at a few cm/s; a hop that meets a rock or a cliff early, or lands high, did launch.
STUCK_SPEED_FRACTION = 0.5


@dataclass
class HopResult:
    """What happened in one hop (world frame; positions are the rover CoG)."""

    start_true: np.ndarray  # (3,) CoG at rest before the hop
    heading_actual_rad: float  # azimuth of the actual launch velocity, ccw from +x
    speed_commanded: float  # m/s
    speed_actual: float  # m/s, |CoG velocity| at lift-off
    launch_direction_actual: np.ndarray  # (3,) unit CoG velocity at lift-off
    launch_angle_actual_rad: float  # elevation of that velocity above the horizontal
    release_time_s: float  # absolute sim time of the release (frame times count from here)
    liftoff_time_s: float  # s after release when the foot left the ground
    flight_time_s: float  # s from lift-off to first touchdown
    liftoff_true: np.ndarray  # (3,) CoG at lift-off (start of the ballistic flight)
    touchdown_true: np.ndarray  # (3,) CoG at the first contact after lift-off
    rest_true: np.ndarray  # (3,) CoG at rest
    rest_tilt_deg: float  # body tilt from vertical at rest
    rest_slope_deg: float  # ground slope (no rocks) under the rest point
    n_bounces: int  # airborne phases after the first touchdown
    outcome: str  # one of hopsim.sim.outcomes.ALL_OUTCOMES
    compression_m: float  # spring compression used (errors included)
    cog_from_cam: np.ndarray = field(default_factory=lambda: np.eye(4))  # camera pose (OpenCV) in CoG frame
    trajectory: np.ndarray = field(default_factory=lambda: np.zeros((0, 8)))  # (K, 8) t, x, y, z, qw, qx, qy, qz
    launched: bool = True  # False: the IMU saw the push fail (under half the speed; outcome ``stuck``)
    rock_impact_speed_mps: float = 0.0  # fastest approach to a rock face in the whole hop (0: none)
    rock_impact_time_s: float = float("nan")  # when (s after release)
    resting_on_rock: bool = False  # a rock carries the rover at rest
    support_slope_deg: float = float("nan")  # slope of the surface the rover rests on, from its contact normals


def launch_errors(world: World, speed_error_mps: float, d_elevation_rad: float, d_azimuth_rad: float) -> LaunchErrors:
    """LaunchErrors from a speed error (m/s, turned into a compression error with the calibration's
    mean slope, so it does not depend on the hop) and the errors of the launch elevation and of the
    horizontal launch direction (rad; definitions in ``hopsim.sim.launch``)."""
    compression = speed_error_mps / world_calibration(world).mean_slope
    return LaunchErrors(float(compression), float(d_elevation_rad), float(d_azimuth_rad))


class _RockContacts:
    """Per-step scan for the rover striking a rock face (contact normal more than α from vertical).

    The approach speed is the rover's velocity at the contact point, before the step's contact
    impulse, along the contact normal. A rock face hit faster than ``physics.rock_impact_speed_mps`` is
    a collision, in flight or while bouncing; touching a rock top (normal within α of vertical) is a
    landing surface like any other and is judged by the rest rules.
    """

    def __init__(self, world: World, max_slope_deg: float) -> None:
        self.world = world
        self.is_rock = np.zeros(world.model.ngeom, bool)
        self.is_rock[list(world.ids.rock_geoms)] = True
        self.cos_face = float(np.cos(np.deg2rad(max_slope_deg)))
        self.worst_speed, self.worst_time = 0.0, float("nan")
        self._dof = world.ids.free_dof
        self.v_prev = np.zeros(6)

    def before_step(self) -> None:
        d = self.world.data
        self.v_prev[:] = d.qvel[self._dof : self._dof + 6]

    def after_step(self, t_rel: float) -> None:
        d = self.world.data
        n = d.ncon
        if n == 0 or not self.is_rock.any():
            return
        g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
        hit = np.flatnonzero(self.is_rock[g1] | self.is_rock[g2])
        if hit.size == 0:
            return
        ids = self.world.ids
        normals = d.contact.frame[hit, :3]
        face = np.abs(normals[:, 2]) < self.cos_face
        if not face.any():
            return
        R = d.xmat[ids.rover_body].reshape(3, 3)
        origin = d.xpos[ids.rover_body]
        w = R @ self.v_prev[3:6]  # the free joint's angular velocity is body-local
        p = d.contact.pos[hit[face]]
        v_point = self.v_prev[:3] + np.cross(w, p - origin)
        speed = float(np.max(np.abs(np.sum(v_point * normals[face], axis=1))))
        if speed > self.worst_speed:
            self.worst_speed, self.worst_time = speed, t_rel


def _support(world: World) -> tuple[bool, float]:
    """(a rock carries the rover, slope of the supporting surface from the mean contact normal)."""
    d, ids = world.data, world.ids
    n = int(d.ncon)
    if n == 0:
        return False, float("nan")
    g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
    on_rock = any(int(a) in ids.rock_geoms or int(b) in ids.rock_geoms for a, b in zip(g1, g2, strict=True))
    normal = d.contact.frame[:n, :3] * np.sign(d.contact.frame[:n, 2:3] + 1e-12)  # orient all upwards
    m = normal.mean(axis=0)
    return on_rock, float(np.degrees(np.arccos(np.clip(m[2] / np.linalg.norm(m), -1.0, 1.0))))


def execute_hop(
    world: World,
    speed_mps: float,
    errors: LaunchErrors = NO_ERRORS,
    *,
    frame_interval_s: float,
    on_frame: Callable[[int, float], None] | None = None,
    max_slope_deg: float,
    ground_slope_deg: Callable[[np.ndarray], float] | None = None,
) -> HopResult:
    """Hop at ``speed_mps`` along the rover's launch axis from where it rests now.

    ``on_frame(index, t)`` is called after ``mj_forward`` at t = 0, Δ, 2Δ ... since release until
    the first touchdown (frames are on the physics time grid; frames due during the ~11 ms push
    other than t = 0 are skipped).

    Judging (``hopsim.sim.outcomes``): ``ground_slope_deg(rest_xyz)`` is the evaluation's slope of the
    bare ground under the rover at rest (ground truth: the caller passes it, this module never reads
    the terrain's truth); without it, or when a rock carries the rover, the slope is that of the
    surface it rests on, from its contact normals.
    """
    m, d, ids = world.model, world.data, world.ids
    p = world.physics
    dt = m.opt.timestep
    cal = world_calibration(world)
    warnings0 = ro.warning_count(world)
    mujoco.mj_forward(m, d)
    start = ro.cog_position(world)
    compression = max(0.0, cal.compression_for_speed(speed_mps) + errors.compression_m)
    reach = arm(world, compression, errors, cal.trim_for_compression(compression))
    mujoco.mj_forward(m, d)
    cam_in_cog = cog_from_cam(world)
    t_rel = d.time
    if on_frame is not None:
        on_frame(0, 0.0)
    n_frames = 1
    lo = push(world, compression, reach)

    q0 = ids.free_qpos
    traj_every = max(1, round(1.0 / (TRAJECTORY_HZ * dt)))
    traj: list[np.ndarray] = []
    chunk = max(1, round(GROUND_CHECK_S / dt))
    need_still = int(np.ceil(p.settle_time_s / (chunk * dt)))
    n_limit = int(np.ceil(p.hop_time_limit_s / dt))
    touchdown, t_touch = None, float("nan")
    physics_error = out_of_bounds = time_limit = False
    rocks = _RockContacts(world, max_slope_deg)
    bounces = still = 0
    airborne_s = 0.0
    qpos, qvel = d.qpos, d.qvel  # views: cheap per-step access
    q0v = ids.free_dof
    step = 0

    def record() -> None:
        traj.append(np.concatenate([[d.time - t_rel], qpos[q0 : q0 + 7]]))

    # flight: single steps near the ground (touchdown precision = one step); high above it, chunks
    # with collision detection off (nothing can touch there, so the trajectory is the same)
    no_contact = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    flags = m.opt.disableflags
    while d.ncon == 0 or step == 0:
        t = d.time - t_rel
        if on_frame is not None and t >= n_frames * frame_interval_s - 0.5 * dt:
            mujoco.mj_forward(m, d)
            on_frame(n_frames, float(t))
            n_frames += 1
        n = FLIGHT_CHUNK
        if on_frame is not None:
            n = min(n, max(1, round((n_frames * frame_interval_s - t) / dt)))
        speed = float(np.linalg.norm(qvel[q0v : q0v + 3]))
        if n > 1 and ro.clear_of_ground(world, qpos[q0 : q0 + 3], speed * n * dt):
            m.opt.disableflags = flags | no_contact
            mujoco.mj_step(m, d, nstep=n)
            m.opt.disableflags = flags
        else:
            n = 1
            rocks.before_step()
            mujoco.mj_step(m, d)
            rocks.after_step(d.time - dt - t_rel)
        step += n
        if step % traj_every < n:
            record()
        # every step (~5 µs): MuJoCo resets mjData after a non-finite qacc/qvel and counts a warning,
        # so a finite state alone does not prove a healthy one; stop at the first of either
        if not ro.state_is_finite(world) or ro.warning_count(world) > warnings0:
            physics_error = True
            break
        if step % CHECK_EVERY < n:
            if not ro.in_bounds(world, qpos[q0 : q0 + 3]):
                out_of_bounds = True
                break
            if step > n_limit:
                time_limit = True
                break
        if n == 1 and d.ncon > 0:  # contacts and subtree_com both describe the pre-step state
            touchdown = d.subtree_com[ids.rover_body].copy()
            t_touch = d.time - dt - t_rel
            break
    # ground: bounces and settling, checked every GROUND_CHECK_S; rock contacts every step
    while touchdown is not None and not (physics_error or out_of_bounds or time_limit):
        for _ in range(chunk):
            rocks.before_step()
            mujoco.mj_step(m, d)
            rocks.after_step(d.time - dt - t_rel)
            step += 1
            if step % traj_every == 0:
                record()
        if not ro.state_is_finite(world) or ro.warning_count(world) > warnings0:
            physics_error = True
        elif not ro.in_bounds(world, qpos[q0 : q0 + 3]):
            out_of_bounds = True
        elif step > n_limit:
            time_limit = True
        if d.ncon == 0:
            airborne_s += chunk * dt
        else:
            if airborne_s >= MIN_BOUNCE_AIRTIME_S:
                bounces += 1
            airborne_s = 0.0
        still = still + 1 if ro.settle_speed(world) < p.settle_speed_mps else 0
        if still >= need_still:
            break
    if ro.warning_count(world) > warnings0:
        physics_error = True

    mujoco.mj_forward(m, d)
    rest = ro.cog_position(world)
    if touchdown is None:
        touchdown = rest.copy()
    finite = ro.state_is_finite(world)
    tilt = ro.tilt_deg(world) if finite else float("nan")
    on_rock, support = _support(world) if finite else (False, float("nan"))
    slope = support
    if finite and not out_of_bounds and not on_rock and ground_slope_deg is not None:
        slope = float(ground_slope_deg(rest))
    flight_time = float(t_touch - lo.time_s)
    launched = bool(lo.ok and float(np.linalg.norm(lo.velocity)) >= STUCK_SPEED_FRACTION * speed_mps)
    outcome = outcomes.classify(
        physics_error=physics_error, out_of_bounds=out_of_bounds, time_limit=time_limit, stuck=not launched,
        collision=rocks.worst_speed > p.rock_impact_speed_mps,
        rest_tilt_deg=tilt, max_tip_deg=world.rover.max_tip_deg, rest_slope_deg=slope, max_slope_deg=max_slope_deg,
    )
    v = lo.velocity
    speed = float(np.linalg.norm(v))
    return HopResult(
        start_true=start,
        heading_actual_rad=float(np.arctan2(v[1], v[0])),
        speed_commanded=float(speed_mps),
        speed_actual=speed,
        launch_direction_actual=v / speed if speed > 0 else np.zeros(3),
        launch_angle_actual_rad=float(np.arctan2(v[2], np.hypot(v[0], v[1]))),
        release_time_s=float(t_rel),
        liftoff_time_s=float(lo.time_s),
        flight_time_s=flight_time,
        liftoff_true=lo.cog,
        touchdown_true=touchdown,
        rest_true=rest,
        rest_tilt_deg=tilt,
        rest_slope_deg=slope,
        n_bounces=bounces,
        outcome=outcome,
        compression_m=float(compression),
        cog_from_cam=cam_in_cog,
        trajectory=np.array(traj) if traj else np.zeros((0, 8)),
        launched=launched,
        rock_impact_speed_mps=rocks.worst_speed,
        rock_impact_time_s=rocks.worst_time,
        resting_on_rock=on_rock,
        support_slope_deg=support,
    )
