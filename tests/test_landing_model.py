"""The landing model end to end: noise definition, lift-off, attitude-aware aim, outcome rules,
rolling resistance, the rover's attitude estimate and the launch geometry on tilted ground.

Each test builds the small world it needs (hopsim.testing.worlds plus box rocks made here).
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from hopsim import mjcf_names as names
from hopsim.evaluation.judge import ground_slope_judge
from hopsim.mission.noise import NoiseStreams
from hopsim.physics.ballistics import hop_distance_derivatives, launch_speed
from hopsim.physics.launch_geometry import LaunchAttitude, azimuth_elevation, launch_direction
from hopsim.render.config import CameraConfig
from hopsim.robot.config import RoverConfig
from hopsim.sim import outcomes
from hopsim.sim import readouts as ro
from hopsim.sim.aim import aim_and_turn
from hopsim.sim.calibration import world_calibration
from hopsim.sim.config import NoiseConfig, PhysicsConfig
from hopsim.sim.hop import HopResult, LaunchErrors, execute_hop, launch_errors, place_rover, turn_to
from hopsim.sim.launch import NO_ERRORS
from hopsim.sim.sensing import AttitudeEstimator, rotation_from_up_and_heading
from hopsim.sim.stance import settle
from hopsim.sim.world import World, build_world
from hopsim.terrain.types import Rock, Terrain
from hopsim.testing.worlds import _TEXTURE, plane_terrain, with_rocks

G = 1.62
THETA = np.deg2rad(45.0)
ALPHA = 20.0  # max_slope_deg of the default planner

pytestmark = pytest.mark.usefixtures("isolated_cache")  # calibration measured afresh, not read from .cache


def _world(terrain: Terrain, rocks: tuple[Rock, ...] = (), physics: PhysicsConfig | None = None) -> World:
    return build_world(with_rocks(terrain, list(rocks)), RoverConfig(), CameraConfig(), physics or PhysicsConfig(), G)


def _hop(world: World, v: float, errors: LaunchErrors = NO_ERRORS, max_slope_deg: float = ALPHA,
         ground_slope_deg=None) -> HopResult:
    return execute_hop(world, v, errors, frame_interval_s=0.15, max_slope_deg=max_slope_deg,
                       ground_slope_deg=ground_slope_deg)


def _box_rock(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> Rock:
    """A box-shaped convex rock (flat top, vertical faces) between corners ``lo`` and ``hi``."""
    lo_, hi_ = np.asarray(lo, float), np.asarray(hi, float)
    v = np.array([[x, y, z] for x in (lo_[0], hi_[0]) for y in (lo_[1], hi_[1]) for z in (lo_[2], hi_[2])])
    return Rock(center=v.mean(axis=0), radius=float(np.linalg.norm(hi_ - lo_) / 2), vertices=v,
                faces=ConvexHull(v).simplices.astype(np.int32), rgb=(0.5, 0.45, 0.4))


def _ramp(x0: float, slope_deg: float, size_m: float = 20.0, n: int = 385) -> Terrain:
    """Flat ground for x < x0, then a plane rising (slope > 0) or falling (< 0) toward +x.

    n = 385 (5.2 cm cells) keeps the resting foot pads off the heightfield's triangle edges.
    """
    xs = np.linspace(-size_m / 2, size_m / 2, n)
    X, _ = np.meshgrid(xs, xs)
    return Terrain(np.where(x0 < X, (X - x0) * np.tan(np.deg2rad(slope_deg)), 0.0), size_m, _TEXTURE)


def _belly_bump(height_m: float, sigma_m: float = 0.05, size_m: float = 12.0, n: int = 481) -> Terrain:
    """Flat ground with a smooth bump of ``height_m`` at the origin (under the shell of a rover at (0, 0))."""
    base = plane_terrain(size_m, n)
    X, Y = np.meshgrid(base.coords, base.coords)
    return Terrain(base.heights + height_m * np.exp(-(X**2 + Y**2) / (2 * sigma_m**2)), size_m, _TEXTURE)


def _rest_on_bump(world: World, height_m: float, heading: float = 0.0) -> None:
    """Place the rover at (0, 0) and let it settle onto the bump under its belly."""
    place_rover(world, 0.0, 0.0, heading)
    world.data.qpos[world.ids.free_qpos + 2] += height_m  # place_rover aims its supports, not the shell
    mujoco.mj_forward(world.model, world.data)
    assert settle(world, 5.0)


def _touching(world: World) -> set[str]:
    m, d = world.model, world.data
    mujoco.mj_forward(m, d)
    got = set()
    for i in range(d.ncon):
        for g in (d.contact.geom1[i], d.contact.geom2[i]):
            got.add(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(g)))
    return got


def _td_time(r: HopResult) -> float:
    return r.liftoff_time_s + r.flight_time_s


# ---------------------------------------------------------------- a. noise definition


def test_launch_direction_noise_is_per_angle_without_cos_inflation() -> None:
    """Δθ is the σ of the horizontal launch direction itself (not σ/cosΘ = 1.41σ at 45°), and of the
    elevation: the mission's draw, turned into LaunchErrors, reproduced by the simulated launch."""
    world = _world(plane_terrain(size_m=30.0, n=121))
    noise = NoiseConfig(launch_speed_mps=0.0, position_m=0.0)  # Δv = 0: launch-angle noise only
    sigma = np.deg2rad(noise.launch_angle_deg)
    streams = NoiseStreams(11, noise)
    inj_az, inj_el, az, el = [], [], [], []
    for _ in range(40):
        place_rover(world, -8.0, 0.0, 0.0)
        heading = ro.heading_rad(world)
        n = streams.draw()
        r = _hop(world, 2.0, launch_errors(world, n.speed_error_mps, n.elevation_error_rad, n.azimuth_error_rad))
        inj_az.append(n.azimuth_error_rad)
        inj_el.append(n.elevation_error_rad)
        az.append(ro.wrap_angle(r.heading_actual_rad - heading))
        el.append(r.launch_angle_actual_rad - THETA)
    inj_az, inj_el, az, el = map(np.asarray, (inj_az, inj_el, az, el))
    # measured over 40 hops: std(az)/σ = 1.097 (the draws' own sample std/σ = 1.097), slope 1.0004
    assert np.std(az) / sigma == pytest.approx(1.0, abs=0.25)
    assert np.std(el) / sigma == pytest.approx(1.0, abs=0.25)
    # the simulator reproduces each injected angle one to one (a 1/cosΘ factor would give 1.41)
    assert np.polyfit(inj_az, az, 1)[0] == pytest.approx(1.0, abs=0.05)
    assert np.polyfit(inj_el, el, 1)[0] == pytest.approx(1.0, abs=0.05)
    assert np.degrees(np.std(az - inj_az)) < 0.1 and np.degrees(np.std(el - inj_el)) < 0.1


# ---------------------------------------------------------------- b. lift-off from the shell


@functools.cache
def _hills_1001():
    from hopsim.config import load_scenario
    from hopsim.terrain.generators import generate_terrain

    cfg = load_scenario("rolling-hills", ["seed=1001"])
    return cfg, generate_terrain(cfg.terrain, cfg.seed)


@pytest.mark.parametrize("heading", [
    pytest.param(-0.3, marks=pytest.mark.xfail(strict=True, reason=(
        "known limitation, measured 1.595 m/s of 2.5 (64 %): the foot reaches the ground but the shell "
        "keeps dragging on the bump during the push"))),
    -0.05, 0.15, 0.3])
def test_liftoff_from_the_shell_rolling_hills(heading: float) -> None:
    """rolling-hills seed 1001 puts the rover at (0, 0) on its shell; it must still launch.

    Measured (2.5 m/s commanded): heading 0: 2.372 m/s (95 %); -0.05 rad: 1.725 (69 %); +0.15 rad:
    1.408 (56 %); ±0.3 rad: ~0.91 (36 %, stuck). With the old lift-off test (any sub-step with no
    contact) every heading but 0 gave 0.0 m/s.
    """
    cfg, terrain = _hills_1001()
    world = build_world(terrain, cfg.rover, cfg.camera, cfg.physics, cfg.gravity_mps2)
    place_rover(world, 0.0, 0.0, heading)
    assert names.SHELL_GEOM in _touching(world), "premise: the rover rests on its shell"
    v = 2.5
    r = _hop(world, v)
    assert r.launched and r.outcome != outcomes.STUCK
    assert r.speed_actual >= 0.85 * v, f"lift-off speed {r.speed_actual:.3f} m/s of {v}"


def test_liftoff_from_the_shell_on_a_belly_bump() -> None:
    """A 5.4 mm bump under the belly: the rover rests on its shell, the pads ~0.5 mm above the ground.

    Measured: 1.861 m/s of 2.5 (74 %), landed; the old lift-off test gave 0.0 m/s (stuck). A 5.0 mm
    bump (pads touching, shell clear) gives 2.501 m/s.
    """
    world = _world(_belly_bump(0.0054, sigma_m=0.03))
    _rest_on_bump(world, 0.0054)
    touching = _touching(world)
    assert names.SHELL_GEOM in touching, "premise: the rover rests on its shell"
    v = 2.5
    r = _hop(world, v)
    assert r.launched and r.outcome != outcomes.STUCK
    assert r.speed_actual >= 0.85 * v, f"lift-off speed {r.speed_actual:.3f} m/s of {v}, touching {touching}"


# ---------------------------------------------------------------- c. attitude-aware launch on inclines


def _incline(slope_deg: float) -> World:
    """A fresh world per test: a reused one carries its history (wheel angle, solver warm start) into
    the stick-slip of the next turn."""
    return _world(plane_terrain(size_m=30.0, n=241, slope_deg=slope_deg))


@pytest.mark.parametrize("distance", [2.0, 4.5, 7.0])
@pytest.mark.parametrize("direction", ["cross", "uphill", "downhill"])
@pytest.mark.parametrize("slope_deg", [10.0, 18.0])
def test_attitude_aware_aim_on_an_incline(slope_deg: float, direction: str, distance: float) -> None:
    """Noise off: the rover senses its tilt, turns to the heading whose launch points at the target and
    picks the speed for the elevation it will actually have; the touchdown lands on the range.

    The plane rises toward +x (fall line along x): uphill = azimuth 0, downhill = π, cross = π/2.
    Lateral bound: the turn stops within tol/4 of the commanded heading, and on an 18° slope the launch
    azimuth moves up to ~1.5x the heading: d·sin(1.5·tol/4) + 2 cm.
    """
    world = _incline(slope_deg)
    beta = {"cross": np.pi / 2, "uphill": 0.0, "downhill": np.pi}[direction]
    u = np.array([np.cos(beta), np.sin(beta)])
    place_rover(world, *(-0.5 * distance * u), beta + 0.6)  # off the target heading: the aim must turn
    est = AttitudeEstimator.start(world, np.random.default_rng(0), 0.0, 0.0, 0.0, ro.heading_rad(world))
    position = ro.cog_position(world)  # noise off: the estimate is the truth
    target_xy = position[:2] + distance * u
    target = np.array([*target_xy, np.tan(np.deg2rad(slope_deg)) * target_xy[0]])
    aim = aim_and_turn(world, est, position, target, world.standing_cog_height, world_calibration(world).max_speed)
    assert aim.reachable
    r = _hop(world, aim.speed_mps, max_slope_deg=30.0)
    assert r.launched
    travelled = r.touchdown_true[:2] - r.start_true[:2]
    lateral = float(travelled @ np.array([-u[1], u[0]]))
    assert abs(np.linalg.norm(travelled) / distance - 1) < 0.03
    tol = np.deg2rad(world.physics.turn_tolerance_deg)
    bound = distance * np.sin(1.5 * tol / 4) + 0.02
    az_err = np.degrees(ro.wrap_angle(r.heading_actual_rad - beta))
    assert abs(lateral) <= bound, (f"lateral miss {100 * lateral:+.1f} cm > {100 * bound:.1f} cm; launch azimuth "
                                   f"error {az_err:+.2f}°, turn error {aim.turn.heading_error_deg:+.2f}°")


@pytest.mark.parametrize("direction", ["uphill", "downhill"])
def test_landing_slope_stretches_the_along_range_error(direction: str) -> None:
    """An elevation error of ±δ moves the touchdown by ∂d/∂Θ·δ on level ground but by
    tanγ/(tanγ + s)·∂d/∂Θ·δ on ground of slope s along range (planning.ellipse.landing_slope_factor):
    15° down the fall line the stretch is ~1.3, up it ~0.8. Measured in MuJoCo, central difference."""
    slope_deg, distance, delta = 15.0, 4.5, np.radians(2.0)
    beta = {"uphill": 0.0, "downhill": np.pi}[direction]
    u = np.array([np.cos(beta), np.sin(beta)])
    along = []
    for sign in (1.0, -1.0):
        world = _incline(slope_deg)
        place_rover(world, *(-0.5 * distance * u), beta)
        est = AttitudeEstimator.start(world, np.random.default_rng(0), 0.0, 0.0, 0.0, ro.heading_rad(world))
        position = ro.cog_position(world)
        target_xy = position[:2] + distance * u
        target = np.array([*target_xy, np.tan(np.deg2rad(slope_deg)) * target_xy[0]])
        aim = aim_and_turn(world, est, position, target, world.standing_cog_height,
                           world_calibration(world).max_speed)
        r = _hop(world, aim.speed_mps, LaunchErrors(0.0, sign * delta, 0.0), max_slope_deg=30.0)
        assert r.launched
        along.append(float((r.touchdown_true[:2] - r.start_true[:2]) @ u))
    measured = (along[0] - along[1]) / 2
    h = float(aim.position_est[2]) - world.standing_cog_height - float(target[2])
    d_theta, _ = hop_distance_derivatives(aim.speed_mps, aim.launch_elevation_rad, G, h)
    s = np.tan(np.deg2rad(slope_deg)) * (1.0 if direction == "uphill" else -1.0)  # dz/dr along the hop
    tan_descent = np.tan(aim.launch_elevation_rad) + 2 * h / distance
    factor = tan_descent / (tan_descent + s)
    assert (factor > 1.2) if direction == "downhill" else (factor < 0.85)
    level = float(d_theta) * delta
    assert measured == pytest.approx(factor * level, rel=0.08), (
        f"measured {measured:.3f} m, slope model {factor * level:.3f} m, level-ground Eq. (2) {level:.3f} m")


# ---------------------------------------------------------------- d. outcome rules


def test_collision_with_a_rock_face_in_flight() -> None:
    """A 2 m high wall 2 m ahead: the rising flight strikes its vertical face."""
    world = _world(plane_terrain(20.0, 81), (_box_rock((-4.2, -1.0, -0.1), (-3.9, 1.0, 2.0)),))
    place_rover(world, -6.0, 0.0, 0.0)
    v = float(launch_speed(5.0, THETA, G, 0.0))
    r = _hop(world, v)
    assert r.outcome == outcomes.COLLISION
    assert r.rock_impact_speed_mps > world.physics.rock_impact_speed_mps  # measured 2.01 m/s
    assert r.rock_impact_time_s == pytest.approx(_td_time(r), abs=0.01)  # at the first contact
    assert _td_time(r) < 0.5 * 2 * v * np.sin(THETA) / G  # well before the ballistic touchdown
    assert r.touchdown_true[0] < -3.9 and r.touchdown_true[2] > 0.5


def test_collision_while_bouncing() -> None:
    """Land on a 30° down-ramp, short of a box rock: the rover tumbles down and strikes its face."""
    terrain = _ramp(-3.0, -30.0)
    v = float(launch_speed(5.0, THETA, G, 0.0))
    free = _world(terrain)
    place_rover(free, -6.0, 0.0, 0.0)
    ref = _hop(free, v, max_slope_deg=35.0)
    assert ref.rock_impact_speed_mps == 0.0
    x_face = ref.touchdown_true[0] + 1.0  # a wall across the ramp, 1 m below the touchdown
    z_face = (x_face + 3.0) * np.tan(np.deg2rad(-30.0))
    world = _world(terrain, (_box_rock((x_face, -3.0, z_face - 1.0), (x_face + 0.5, 3.0, z_face + 0.8)),))
    place_rover(world, -6.0, 0.0, 0.0)
    r = _hop(world, v, max_slope_deg=35.0)
    np.testing.assert_allclose(r.touchdown_true, ref.touchdown_true, atol=1e-6)  # same flight, ground first
    assert r.outcome == outcomes.COLLISION
    # measured 1.43 m/s, 0.65 s after touchdown (0.85-2.3 m/s, 0.4-1.5 s over 25-30° ramps, 0.6-1.5 m gaps)
    assert r.rock_impact_speed_mps > world.physics.rock_impact_speed_mps
    assert r.rock_impact_time_s > _td_time(r) + 0.2


def test_touchdown_on_a_flat_rock_top_is_judged_by_the_rest_rules() -> None:
    """A wide, low, flat-topped rock under a 2 m hop: a landing, not a collision; the rock's top (not
    the judge's bare ground under it) is the resting surface."""
    top = 0.2
    xl = -6.0 + 2.0
    world = _world(plane_terrain(20.0, 81), (_box_rock((xl - 1.2, -1.2, -0.1), (xl + 1.2, 1.2, top)),))
    place_rover(world, -6.0, 0.0, 0.0)
    asked: list[np.ndarray] = []

    def judge(xyz: np.ndarray) -> float:  # a bare-ground judge that would fail the landing
        asked.append(np.asarray(xyz))
        return 45.0

    r = _hop(world, float(launch_speed(2.0, THETA, G, -top)), ground_slope_deg=judge)
    assert r.outcome == outcomes.LANDED
    assert r.resting_on_rock and not asked
    assert r.rock_impact_speed_mps <= world.physics.rock_impact_speed_mps  # measured 0 (top contacts only)
    assert r.support_slope_deg == pytest.approx(0.0, abs=0.5) and r.rest_slope_deg == r.support_slope_deg
    assert r.rest_true[2] == pytest.approx(top + world.standing_cog_height, abs=0.01)
    assert r.rest_tilt_deg < 1.0


def test_tipped_outranks_the_unsafe_slope_up_a_31_degree_plane() -> None:
    """Hopping up a 31° plane at 2.1–2.6 m/s the rover lands, falls back on its shell and rests on its
    side (rest tilt 81–84°), and tipped outranks the unsafe 31° slope. Which speed tips is chaotic near
    the edge: a last-bit change of the numerics (issue 28) turned the 2.0 m/s hop's rest from its side
    to its feet, so the test takes a sweep of fresh worlds and checks the precedence on each."""
    tipped_on_unsafe = 0
    for speed in (2.1, 2.3, 2.4, 2.5, 2.6):
        world = _incline(31.0)
        place_rover(world, 0.0, -3.0, 0.0)
        r = _hop(world, speed)
        assert r.launched
        if r.outcome == outcomes.OUT_OF_BOUNDS:
            continue
        if r.rest_tilt_deg > world.rover.max_tip_deg:
            assert r.outcome == outcomes.TIPPED, (speed, r.outcome)
            tipped_on_unsafe += bool(r.rest_slope_deg > ALPHA)
        else:
            assert r.outcome == outcomes.UNSAFE_LANDING, (speed, r.outcome, r.rest_slope_deg)
    assert tipped_on_unsafe >= 3


def test_unsafe_landing_on_a_plane_steeper_than_alpha() -> None:
    """Up a 15° plane the rover lands on its feet; α = 12° makes that unsafe, α = 18° safe. The judge's
    slope of the bare ground and the contact normals agree on a plane."""
    terrain = plane_terrain(30.0, 121, slope_deg=15.0)
    world = _world(terrain)
    judge = ground_slope_judge(terrain, world.footprint_radius_m)
    for alpha, expected in ((12.0, outcomes.UNSAFE_LANDING), (18.0, outcomes.LANDED)):
        place_rover(world, 0.0, -3.0, 0.0)
        r = _hop(world, 2.0, max_slope_deg=alpha, ground_slope_deg=judge)
        assert r.outcome == expected
        assert r.rest_slope_deg == pytest.approx(15.0, abs=0.5)
        assert r.support_slope_deg == pytest.approx(15.0, abs=0.5)
        assert r.rest_tilt_deg == pytest.approx(15.0, abs=1.0) and not r.resting_on_rock


@pytest.mark.parametrize(("limit_s", "in_flight"), [(0.5, True), (2.7, False)])
def test_time_limit(limit_s: float, in_flight: bool) -> None:
    """The hop must be at rest within physics.hop_time_limit_s: caught in flight (0.5 s) and while
    settling (2.7 s: the 5 m hop touches down at 2.5 s, settling needs another 0.5 s still)."""
    world = _world(plane_terrain(20.0, 81), physics=PhysicsConfig(hop_time_limit_s=limit_s))
    place_rover(world, -5.0, 0.0, 0.0)
    r = _hop(world, float(launch_speed(5.0, THETA, G, 0.0)))
    assert r.outcome == outcomes.TIME_LIMIT
    assert np.isnan(r.flight_time_s) == in_flight


def test_stuck_when_the_feet_hang_in_the_air(monkeypatch: pytest.MonkeyPatch) -> None:
    """A 2 cm bump under the belly lifts the foot pads ~1.5 cm off the ground. The foot reaches down up
    to REACH_MAX_M before firing (hopsim.sim.launch.reach_ground; 2 cm: such a rover launches, see
    test_liftoff_from_the_shell_on_a_belly_bump); limited here to 5 mm, the stroke is spent in the
    air, the push the IMU integrates delivers under half the speed and the launch is ``stuck``
    (measured 0.19 m/s of 2.5)."""
    import hopsim.sim.launch as launch

    monkeypatch.setattr(launch, "REACH_MAX_M", 0.005)
    world = _world(_belly_bump(0.02))
    _rest_on_bump(world, 0.02)
    assert _touching(world) == {names.SHELL_GEOM, "terrain_geom"}, "premise: only the shell touches"
    v = 2.5
    r = _hop(world, v)
    assert r.outcome == outcomes.STUCK and not r.launched
    assert r.speed_actual < 0.2 * v
    assert not r.flight_time_s >= 0.5 * 2 * v * np.sin(THETA) / G  # NaN or short


# ---------------------------------------------------------------- e. rolling resistance


@pytest.mark.parametrize("heading", [np.pi / 2, -np.pi / 2, 0.0, np.pi], ids=["across+", "across-", "up", "down"])
def test_rover_stays_put_on_a_15_degree_plane(heading: float) -> None:
    world = _incline(15.0)
    place_rover(world, 0.0, 0.0, heading)
    p0 = ro.cog_position(world)
    mujoco.mj_step(world.model, world.data, nstep=round(10.0 / world.model.opt.timestep))
    mujoco.mj_forward(world.model, world.data)
    moved = float(np.linalg.norm(ro.cog_position(world) - p0))
    assert moved < 0.02, f"moved {100 * moved:.2f} cm in 10 s"  # measured < 0.001 cm


def _flat() -> World:
    return _world(plane_terrain(size_m=30.0, n=121))


@pytest.mark.parametrize("distance", [2.0, 3.25, 4.5, 5.75, 7.0])
def test_hop_comes_to_rest_near_its_touchdown(distance: float) -> None:
    world = _flat()
    place_rover(world, -8.0, 0.0, 0.0)
    r = _hop(world, float(launch_speed(distance, THETA, G, 0.0)))
    assert r.outcome == outcomes.LANDED
    roll = float(np.linalg.norm((r.rest_true - r.touchdown_true)[:2]))
    assert roll < 0.5, f"rolled {roll:.2f} m after touchdown"  # measured 0.6-1.7 cm


# ---------------------------------------------------------------- f. attitude estimator


def _rotation_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1.0, 1.0))))


def test_noise_free_attitude_at_rest_is_the_body_rotation() -> None:
    world = _incline(12.0)
    place_rover(world, 0.0, 0.0, 0.7)
    est = AttitudeEstimator.start(world, np.random.default_rng(0), 0.0, 0.0, 0.0, ro.heading_rad(world))

    def check() -> None:
        R_true = world.data.xmat[world.ids.rover_body].reshape(3, 3)
        assert _rotation_angle_deg(est.attitude_at_rest(world), R_true) < 0.01
        assert abs(est.yaw_error_rad(world)) < 1e-6

    check()
    for heading in (2.0, -1.0):  # the integrated yaw follows the turns
        turn_to(world, heading, yaw=lambda: est.update(world))
        check()
    _hop(world, 2.0, max_slope_deg=30.0)  # and a flight with its bounces
    est.update(world)
    check()


def test_a_vision_yaw_fix_removes_the_heading_error() -> None:
    """ICP turns a map anchored on a wrong heading by minus that error: applying its yaw to the
    estimator (mission loop) leaves the heading the next turn uses right."""
    world = _incline(0.0)
    place_rover(world, 0.0, 0.0, 0.3)
    est = AttitudeEstimator.start(world, np.random.default_rng(0), 0.0, 0.0, 0.0, ro.heading_rad(world) - 0.05)
    assert est.yaw_error_rad(world) == pytest.approx(-0.05)
    est.correct_yaw(0.05)  # what ICP finds for a map anchored 0.05 rad short
    assert est.yaw_error_rad(world) == pytest.approx(0.0, abs=1e-12)
    assert est.correct_yaw(2 * np.pi) == pytest.approx(ro.heading_rad(world))  # wrapped


def test_yaw_error_grows_like_bias_and_random_walk() -> None:
    """yaw error(T) ~ N(0, (σ_b T)² + ARW² T) over seeds (rover at rest; the clock is advanced)."""
    world = _flat()
    place_rover(world, 0.0, 0.0, 0.3)
    bias_dph, arw_dpsh = 36.0, 60.0  # deg/h, deg/√h: large, so that seconds of sim time show them
    times = np.array([10.0, 40.0, 160.0])
    cases = {"bias": (bias_dph, 0.0), "arw": (0.0, arw_dpsh), "both": (bias_dph, arw_dpsh)}
    t0 = float(world.data.time)
    try:
        for name, (b, a) in cases.items():
            errs = []
            for seed in range(300):
                world.data.time = t0
                est = AttitudeEstimator.start(world, np.random.default_rng(seed), 0.0, b, a, ro.heading_rad(world))
                row, t_prev = [], 0.0
                for T in times:
                    for j in range(10):  # 10 updates per interval
                        world.data.time = t0 + t_prev + (T - t_prev) * (j + 1) / 10
                        est.update(world)
                    t_prev = T
                    row.append(np.degrees(est.yaw_error_rad(world)))
                errs.append(row)
            e = np.asarray(errs)
            model = np.sqrt((b / 3600.0 * times) ** 2 + (a / 60.0) ** 2 * times)  # deg
            ratio = e.std(axis=0) / model
            assert np.all((ratio > 0.8) & (ratio < 1.25)), f"{name}: std/model = {ratio.round(3)}"
            if name == "bias":  # a constant rate: the error grows exactly linearly
                np.testing.assert_allclose(e[:, 1] / e[:, 0], 4.0, rtol=1e-6)
    finally:
        world.data.time = t0


# ---------------------------------------------------------------- g. launch geometry


def test_level_ground_launches_at_theta_toward_every_azimuth() -> None:
    att = LaunchAttitude.level(THETA)
    beta = np.linspace(-np.pi, np.pi, 73)
    np.testing.assert_allclose(att.elevation_for_azimuth(beta), THETA, atol=1e-9)
    for b in beta:
        assert ro.wrap_angle(att.heading_for_azimuth(b) - b) == pytest.approx(0.0, abs=1e-6)


def _plane_normal(slope_deg: float) -> np.ndarray:
    s = np.deg2rad(slope_deg)
    return np.array([-np.sin(s), 0.0, np.cos(s)])  # plane_terrain rises toward +x


def test_uphill_and_downhill_elevations_on_a_10_degree_plane() -> None:
    att = LaunchAttitude.from_up(_plane_normal(10.0), THETA)
    assert np.degrees(att.elevation_for_azimuth(0.0)) == pytest.approx(55.0, abs=0.01)
    assert np.degrees(att.elevation_for_azimuth(np.pi)) == pytest.approx(35.0, abs=0.01)
    assert att.tilt_rad == pytest.approx(np.deg2rad(10.0))


def _rover_rotation(up_world: np.ndarray, heading: float) -> np.ndarray:
    """world_from_body of a rover on the plane with normal ``up_world`` whose heading (the azimuth of
    the horizontal projection of body x: ``readouts.heading_rad``, what the gyro yaw and turn_to use)
    is ``heading``."""
    n = up_world / np.linalg.norm(up_world)
    x = np.array([np.cos(heading), np.sin(heading), -(np.cos(heading) * n[0] + np.sin(heading) * n[1]) / n[2]])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(n, x), n])


@pytest.mark.parametrize("slope_deg", [10.0, 18.0])
def test_heading_for_azimuth_inverts_the_launch_geometry(slope_deg: float) -> None:
    """Turning to heading_for_azimuth(β) must launch toward β: the rotation the rover has at that
    heading (built as the estimator builds it, rotation_from_up_and_heading) points the launch axis
    at azimuth β and at elevation_for_azimuth(β)."""
    n = _plane_normal(slope_deg)
    att = LaunchAttitude.from_up(n, THETA)
    for beta in np.deg2rad(np.arange(-180.0, 180.0, 15.0)):
        h = att.heading_for_azimuth(beta)
        R = _rover_rotation(n, h)
        # the same rotation as the rover's own estimate from its sensed up axis and yaw
        np.testing.assert_allclose(rotation_from_up_and_heading(R.T @ np.array([0.0, 0.0, 1.0]), h), R, atol=1e-12)
        assert ro.wrap_angle(np.arctan2(R[1, 0], R[0, 0]) - h) == pytest.approx(0.0, abs=1e-12)
        az, el = azimuth_elevation(launch_direction(R, THETA))
        err = abs(np.degrees(ro.wrap_angle(az - beta)))
        assert err < 0.05, (f"β = {np.degrees(beta):.0f}°: heading {np.degrees(h):.2f}° launches toward "
                            f"{np.degrees(az):.3f}° (elevation {np.degrees(el):.3f}°, table "
                            f"{np.degrees(att.elevation_for_azimuth(beta)):.3f}°)")
        assert np.degrees(el) == pytest.approx(np.degrees(att.elevation_for_azimuth(beta)), abs=0.05)
