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

from hopsim.numerics import matmul, norm
from hopsim.sim import outcomes
from hopsim.sim import readouts as ro
from hopsim.sim.calibration import world_calibration
from hopsim.sim.launch import NO_ERRORS, LaunchErrors, Liftoff, arm, push
from hopsim.sim.stance import TurnResult, place_rover, turn_to
from hopsim.sim.world import World, cog_from_cam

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
    rock_impact_geom: int = -1  # MuJoCo geom id of the rock face behind rock_impact_speed_mps (-1: none)
    # s after release when each ground phase began: the first touchdown, then each bounce's landing
    # (an impact's bounce index is how many of these precede it, minus one)
    ground_contact_times_s: tuple[float, ...] = ()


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
        self.worst_speed, self.worst_time, self.worst_geom = 0.0, float("nan"), -1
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
        w = matmul(R, self.v_prev[3:6])  # the free joint's angular velocity is body-local
        p = d.contact.pos[hit[face]]
        v_point = self.v_prev[:3] + np.cross(w, p - origin)
        speeds = np.abs(np.sum(v_point * normals[face], axis=1))
        j = int(np.argmax(speeds))
        if speeds[j] > self.worst_speed:
            k = hit[face][j]
            rock = int(g1[k]) if self.is_rock[g1[k]] else int(g2[k])
            self.worst_speed, self.worst_time, self.worst_geom = float(speeds[j]), t_rel, rock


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
    return on_rock, float(np.degrees(np.arccos(np.clip(m[2] / norm(m), -1.0, 1.0))))


@dataclass(frozen=True)
class _Launch:
    """The hop up to lift-off."""

    start: np.ndarray  # (3,) CoG at rest before the hop
    compression_m: float  # spring compression used (errors included)
    cam_in_cog: np.ndarray  # camera pose (OpenCV) in the CoG frame, with the foot latched
    t_rel: float  # absolute sim time of the release
    liftoff: Liftoff


@dataclass
class _Run:
    """What the flight and the ground phase share, from release on."""

    world: World
    t_rel: float  # absolute sim time of the release (trajectory and contact times count from here)
    warnings0: int  # MuJoCo instability warnings before the hop
    rocks: _RockContacts
    traj_every: int  # steps between trajectory samples
    n_limit: int  # steps allowed from release (physics.hop_time_limit_s)
    traj: list[np.ndarray] = field(default_factory=list)
    step: int = 0
    physics_error: bool = False
    out_of_bounds: bool = False
    time_limit: bool = False
    touchdown: np.ndarray | None = None  # (3,) CoG at the first contact after lift-off
    t_touch: float = float("nan")  # s after release
    bounces: int = 0
    contact_times: list[float] = field(default_factory=list)  # s after release: each ground phase's start

    @property
    def failed(self) -> bool:
        return self.physics_error or self.out_of_bounds or self.time_limit

    def record(self) -> None:
        d, q0 = self.world.data, self.world.ids.free_qpos
        self.traj.append(np.concatenate([[d.time - self.t_rel], d.qpos[q0 : q0 + 7]]))

    def contact_step(self) -> None:
        """One physics step with the rock-face scan around it."""
        m, d = self.world.model, self.world.data
        self.rocks.before_step()
        mujoco.mj_step(m, d)
        self.rocks.after_step(d.time - m.opt.timestep - self.t_rel)

    def check(self, bounds_due: bool) -> bool:
        """Flag the first failure, most severe first; True if the hop has failed.

        Every step (~5 µs): MuJoCo resets mjData after a non-finite qacc/qvel and counts a warning, so
        a finite state alone does not prove a healthy one. Bounds and time only when ``bounds_due``.
        """
        world = self.world
        if not ro.state_is_finite(world) or ro.warning_count(world) > self.warnings0:
            self.physics_error = True
        elif bounds_due and not ro.in_bounds(world, world.data.qpos[world.ids.free_qpos : world.ids.free_qpos + 3]):
            self.out_of_bounds = True
        elif bounds_due and self.step > self.n_limit:
            self.time_limit = True
        return self.failed


@dataclass(frozen=True)
class _Rest:
    """The rover at rest after the hop (NaN tilt and slopes for a non-finite state)."""

    position: np.ndarray  # (3,) CoG
    tilt_deg: float
    on_rock: bool
    support_slope_deg: float  # from the contact normals
    slope_deg: float  # what the outcome is judged on


def _launch(world: World, speed_mps: float, errors: LaunchErrors, on_frame: Callable[[int, float], None] | None,
            ) -> _Launch:
    """Arm the spring, take frame 0 at release, push until lift-off."""
    m, d = world.model, world.data
    cal = world_calibration(world)
    mujoco.mj_forward(m, d)
    start = ro.cog_position(world)
    compression = max(0.0, cal.compression_for_speed(speed_mps) + errors.compression_m)
    reach = arm(world, compression, errors, cal.trim_for_compression(compression))
    mujoco.mj_forward(m, d)
    cam_in_cog = cog_from_cam(world)
    t_rel = d.time
    if on_frame is not None:
        on_frame(0, 0.0)
    return _Launch(start, compression, cam_in_cog, t_rel, push(world, compression, reach))


def _fly(run: _Run, frame_interval_s: float, on_frame: Callable[[int, float], None] | None) -> None:
    """From lift-off to the first contact, or a failure; frames 1, 2 ... on the way.

    Single steps near the ground (touchdown precision = one step); high above it, chunks with
    collision detection off (nothing can touch there, so the trajectory is the same).
    """
    world = run.world
    m, d, ids = world.model, world.data, world.ids
    dt = m.opt.timestep
    q0, q0v = ids.free_qpos, ids.free_dof
    qpos, qvel = d.qpos, d.qvel  # views: cheap per-step access
    no_contact = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    flags = m.opt.disableflags
    n_frames = 1
    while d.ncon == 0 or run.step == 0:
        t = d.time - run.t_rel
        if on_frame is not None and t >= n_frames * frame_interval_s - 0.5 * dt:
            mujoco.mj_forward(m, d)
            on_frame(n_frames, float(t))
            n_frames += 1
        n = FLIGHT_CHUNK
        if on_frame is not None:
            n = min(n, max(1, round((n_frames * frame_interval_s - t) / dt)))
        speed = norm(qvel[q0v : q0v + 3])
        if n > 1 and ro.clear_of_ground(world, qpos[q0 : q0 + 3], speed * n * dt):
            m.opt.disableflags = flags | no_contact
            mujoco.mj_step(m, d, nstep=n)
            m.opt.disableflags = flags
        else:
            n = 1
            run.contact_step()
        run.step += n
        if run.step % run.traj_every < n:
            run.record()
        if run.check(bounds_due=run.step % CHECK_EVERY < n):
            return
        if n == 1 and d.ncon > 0:  # contacts and subtree_com both describe the pre-step state
            run.touchdown = d.subtree_com[ids.rover_body].copy()
            run.t_touch = d.time - dt - run.t_rel
            run.contact_times.append(run.t_touch)
            return


def _settle(run: _Run) -> None:
    """Bounces and settling after touchdown, checked every GROUND_CHECK_S; rock contacts every step."""
    world = run.world
    d, p, dt = world.data, world.physics, world.model.opt.timestep
    chunk = max(1, round(GROUND_CHECK_S / dt))
    need_still = int(np.ceil(p.settle_time_s / (chunk * dt)))
    still, airborne_s = 0, 0.0
    while run.touchdown is not None and not run.failed:
        for _ in range(chunk):
            run.contact_step()
            run.step += 1
            if run.step % run.traj_every == 0:
                run.record()
        run.check(bounds_due=True)
        if d.ncon == 0:
            airborne_s += chunk * dt
        else:
            if airborne_s >= MIN_BOUNCE_AIRTIME_S:
                run.bounces += 1
                run.contact_times.append(d.time - chunk * dt - run.t_rel)  # the chunk it landed in began here
            airborne_s = 0.0
        still = still + 1 if ro.settle_speed(world) < p.settle_speed_mps else 0
        if still >= need_still:
            break
    if ro.warning_count(world) > run.warnings0:
        run.physics_error = True


def _rest(world: World, out_of_bounds: bool, ground_slope_deg: Callable[[np.ndarray], float] | None) -> _Rest:
    """Where and how the rover rests; the caller's bare-ground slope unless a rock carries it."""
    mujoco.mj_forward(world.model, world.data)
    rest = ro.cog_position(world)
    finite = ro.state_is_finite(world)
    tilt = ro.tilt_deg(world) if finite else float("nan")
    on_rock, support = _support(world) if finite else (False, float("nan"))
    slope = support
    if finite and not out_of_bounds and not on_rock and ground_slope_deg is not None:
        slope = float(ground_slope_deg(rest))
    return _Rest(rest, tilt, on_rock, support, slope)


def _result(launch: _Launch, run: _Run, rest: _Rest, speed_mps: float, outcome: str, launched: bool) -> HopResult:
    lo = launch.liftoff
    v = lo.velocity
    speed = norm(v)
    return HopResult(
        start_true=launch.start,
        heading_actual_rad=float(np.arctan2(v[1], v[0])),
        speed_commanded=float(speed_mps),
        speed_actual=speed,
        launch_direction_actual=v / speed if speed > 0 else np.zeros(3),
        launch_angle_actual_rad=float(np.arctan2(v[2], np.hypot(v[0], v[1]))),
        release_time_s=float(launch.t_rel),
        liftoff_time_s=float(lo.time_s),
        flight_time_s=float(run.t_touch - lo.time_s),
        liftoff_true=lo.cog,
        touchdown_true=rest.position.copy() if run.touchdown is None else run.touchdown,
        rest_true=rest.position,
        rest_tilt_deg=rest.tilt_deg,
        rest_slope_deg=rest.slope_deg,
        n_bounces=run.bounces,
        outcome=outcome,
        compression_m=float(launch.compression_m),
        cog_from_cam=launch.cam_in_cog,
        trajectory=np.array(run.traj) if run.traj else np.zeros((0, 8)),
        launched=launched,
        rock_impact_speed_mps=run.rocks.worst_speed,
        rock_impact_time_s=run.rocks.worst_time,
        resting_on_rock=rest.on_rock,
        support_slope_deg=rest.support_slope_deg,
        rock_impact_geom=run.rocks.worst_geom,
        ground_contact_times_s=tuple(float(t) for t in run.contact_times),
    )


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
    p, dt = world.physics, world.model.opt.timestep
    warnings0 = ro.warning_count(world)
    launch = _launch(world, speed_mps, errors, on_frame)
    run = _Run(world, launch.t_rel, warnings0, _RockContacts(world, max_slope_deg),
               traj_every=max(1, round(1.0 / (TRAJECTORY_HZ * dt))), n_limit=int(np.ceil(p.hop_time_limit_s / dt)))
    _fly(run, frame_interval_s, on_frame)
    _settle(run)
    rest = _rest(world, run.out_of_bounds, ground_slope_deg)
    lo = launch.liftoff
    launched = bool(lo.ok and norm(lo.velocity) >= STUCK_SPEED_FRACTION * speed_mps)
    outcome = outcomes.classify(
        physics_error=run.physics_error, out_of_bounds=run.out_of_bounds, time_limit=run.time_limit,
        stuck=not launched, collision=run.rocks.worst_speed > p.rock_impact_speed_mps,
        rest_tilt_deg=rest.tilt_deg, max_tip_deg=world.rover.max_tip_deg, rest_slope_deg=rest.slope_deg,
        max_slope_deg=max_slope_deg,
    )
    return _result(launch, run, rest, speed_mps, outcome, launched)
