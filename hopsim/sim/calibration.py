"""Compression → launch-speed curve, measured by the simulator on flat ground and cached on disk.

Cache: ``$HOPSIM_CACHE`` (or ``.cache/hopsim/``) / ``launch_calibration_<hash>.json``, keyed by the
rover and physics configs, gravity and the hopper.xml contents; written atomically.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from hopsim.atomic import atomic_file
from hopsim.numerics import dot, line_fit_slope, matmul, norm
from hopsim.render.config import CameraConfig
from hopsim.robot.config import RoverConfig
from hopsim.sim.config import PhysicsConfig
from hopsim.sim.world import HOPPER_XML, World, build_world
from hopsim.terrain.types import Terrain

CALIBRATION_VERSION = 7  # bump when the launch procedure changes
# A spring hopper of this size tops out near 5.5 m/s at any gravity in 0.1..30 m/s² (measured); a
# table beyond these bounds means the launch went wrong (the rover never settled, the push slipped)
# and it must fail the mission's config, not be cached and flown.
MAX_PHYSICAL_SPEED_MPS = 50.0
MIN_TOP_SPEED_MPS = 0.5
MAX_ELEVATION_ERROR_DEG = 20.0  # top-compression launch elevation vs the nominal 45°
N_POINTS = 17
_FIELDS = ("compressions", "speeds", "elevations_deg", "trims_m", "liftoff_x_m", "liftoff_z_m")


@dataclass(frozen=True)
class Calibration:
    """Monotone table of spring compression (m) vs CoG speed at lift-off (m/s) on flat ground."""

    compressions: np.ndarray
    speeds: np.ndarray
    elevations_deg: np.ndarray  # measured launch elevation at each point (diagnostic)
    trims_m: np.ndarray  # CoG lift above the thrust axis that cancels the measured pitch rate
    liftoff_x_m: np.ndarray  # CoG displacement from rest to lift-off, body x (the push extends the leg)
    liftoff_z_m: np.ndarray  # same, body z: the ballistic flight starts there, not at the resting CoG

    def liftoff_offset_body(self, compression_m: float) -> np.ndarray:
        """(3,) CoG displacement from rest to lift-off in the body frame at this compression, m."""
        return np.array([float(np.interp(compression_m, self.compressions, self.liftoff_x_m)), 0.0,
                         float(np.interp(compression_m, self.compressions, self.liftoff_z_m))])

    def trim_for_compression(self, compression_m: float) -> float:
        return float(np.interp(compression_m, self.compressions, self.trims_m))

    def compression_for_speed(self, speed_mps: float) -> float:
        """Compression giving ``speed_mps`` (linear interpolation; extrapolated along the end slope)."""
        c, v = self.compressions, self.speeds
        if speed_mps <= v[0]:
            return float(max(0.0, c[0] + (speed_mps - v[0]) / self.slope(v[0])))
        if speed_mps >= v[-1]:
            return float(c[-1] + (speed_mps - v[-1]) / self.slope(v[-1]))
        return float(np.interp(speed_mps, v, c))

    def speed_for_compression(self, compression_m: float) -> float:
        return float(np.interp(compression_m, self.compressions, self.speeds))

    def slope(self, speed_mps: float) -> float:
        """dv/dc (1/s) of the curve at ``speed_mps``."""
        i = int(np.clip(np.searchsorted(self.speeds, speed_mps) - 1, 0, len(self.speeds) - 2))
        return float((self.speeds[i + 1] - self.speeds[i]) / (self.compressions[i + 1] - self.compressions[i]))

    @property
    def mean_slope(self) -> float:
        """dv/dc (1/s) of a straight-line fit over the whole table (the curve is nearly linear)."""
        return line_fit_slope(self.compressions, self.speeds)

    @property
    def max_speed(self) -> float:
        return float(self.speeds[-1])


def compression_std_for_speed_std(calibration: Calibration, speed_std_mps: float, speed_mps: float) -> float:
    """Compression error std (m) that gives a launch-speed error std of ``speed_std_mps``."""
    return float(speed_std_mps / calibration.slope(speed_mps))


def cache_dir() -> Path:
    return Path(os.environ.get("HOPSIM_CACHE", ".cache/hopsim"))


def calibration_key(rover: RoverConfig, physics: PhysicsConfig, gravity_mps2: float) -> str:
    payload = json.dumps(
        {
            "v": CALIBRATION_VERSION,
            "rover": rover.model_dump(mode="json"),
            "physics": physics.model_dump(mode="json"),
            "g": gravity_mps2,
            "xml": hashlib.sha256(HOPPER_XML.read_bytes()).hexdigest(),
        },
        sort_keys=True,
    )
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


def _flat_terrain(size_m: float = 10.0, n: int = 33) -> Terrain:
    return Terrain(heights=np.zeros((n, n)), size_m=size_m, texture=np.full((4, 4, 3), 128, np.uint8))


def measure_calibration(rover: RoverConfig, physics: PhysicsConfig, gravity_mps2: float) -> Calibration:
    """Launch on flat ground at N_POINTS compressions and record the lift-off speed."""
    from hopsim.sim.launch import NO_ERRORS, arm, push
    from hopsim.sim.readouts import body_angular_velocity, body_rotation
    from hopsim.sim.stance import place_rover

    world = build_world(_flat_terrain(), rover, CameraConfig(), physics, gravity_mps2)
    cs = np.linspace(0.05, 1.0, N_POINTS) * rover.max_compression_m
    speeds, elev, trims, offsets = [], [], [], []

    def launch(c: float, trim: float) -> tuple[np.ndarray, float, np.ndarray]:
        place_rover(world, 0.0, 0.0, 0.0)
        rest = world.cog_position()
        lo = push(world, c, arm(world, c, NO_ERRORS, trim))
        return lo.velocity, float(matmul(body_rotation(world).T, body_angular_velocity(world))[1]), lo.cog - rest

    for c in cs:
        place_rover(world, 0.0, 0.0, 0.0)
        i_pitch = _pitch_inertia(world)
        v, w0, _ = launch(float(c), 0.0)
        speed = norm(v)
        speeds.append(speed)
        elev.append(float(np.degrees(np.arctan2(v[2], np.hypot(v[0], v[1])))))
        # first guess from the angular impulse J·trim = I ω, then one secant step on the measured rate
        t1 = w0 * i_pitch / (rover.body_mass_kg * max(speed, 1e-3))
        _, w1, _ = launch(float(c), t1)
        trims.append(t1 * w0 / (w0 - w1) if abs(w0 - w1) > 1e-9 else t1)
        offsets.append(launch(float(c), trims[-1])[2])  # heading 0 on flat ground: world = body axes
    sp = np.maximum.accumulate(np.array(speeds))  # guard monotonicity for the inverse
    off = np.array(offsets)
    return Calibration(cs, sp, np.array(elev), np.array(trims), off[:, 0], off[:, 2])


def _pitch_inertia(world: World) -> float:
    """Whole-rover moment of inertia about the body y axis through the CoG (kg m²)."""
    m, d = world.model, world.data
    mujoco.mj_forward(m, d)
    com = d.subtree_com[world.ids.rover_body]
    axis = d.xmat[world.ids.rover_body].reshape(3, 3)[:, 1]
    total = 0.0
    for b in range(1, m.nbody):
        if m.body_rootid[b] != world.ids.rover_body:
            continue
        R = d.ximat[b].reshape(3, 3)
        a_local = matmul(R.T, axis)
        r = d.xipos[b] - com
        r_perp = r - dot(r, axis) * axis
        total += float(dot(a_local, m.body_inertia[b] * a_local)) + m.body_mass[b] * float(dot(r_perp, r_perp))
    return total


def _load(path: Path) -> Calibration | None:
    try:
        raw = json.loads(path.read_text())
        return Calibration(*(np.array(raw[k]) for k in _FIELDS))
    except (OSError, ValueError, KeyError):
        return None


def _save(path: Path, cal: Calibration) -> None:
    text = json.dumps({k: getattr(cal, k).tolist() for k in _FIELDS})
    with atomic_file(path, "w") as f:  # concurrent readers see the old file or the new one
        f.write(text)


def check_physical(cal: Calibration, gravity_mps2: float) -> str | None:
    """Why the table is not physical, or None."""
    top = float(np.max(cal.speeds)) if len(cal.speeds) else float("nan")
    fields = (cal.compressions, cal.speeds, cal.elevations_deg, cal.trims_m, cal.liftoff_x_m, cal.liftoff_z_m)
    if not all(np.isfinite(a).all() for a in fields):
        return "non-finite values"
    if not MIN_TOP_SPEED_MPS <= top <= MAX_PHYSICAL_SPEED_MPS:
        return f"top speed {top:.4g} m/s outside {MIN_TOP_SPEED_MPS:g}..{MAX_PHYSICAL_SPEED_MPS:g}"
    if abs(float(cal.elevations_deg[-1]) - 45.0) > MAX_ELEVATION_ERROR_DEG:
        return f"full-compression launch elevation {float(cal.elevations_deg[-1]):.1f} deg, not ~45"
    return None


def get_calibration(rover: RoverConfig, physics: PhysicsConfig, gravity_mps2: float) -> Calibration:
    """Cached calibration for this rover/physics/gravity (measured once, ~0.2 s); a non-physical
    table is a one-line UserError naming gravity_mps2 and is never cached."""
    from hopsim.errors import UserError

    path = cache_dir() / f"launch_calibration_{calibration_key(rover, physics, gravity_mps2)}.json"
    cal = _load(path)
    if cal is None or check_physical(cal, gravity_mps2) is not None:
        cal = measure_calibration(rover, physics, gravity_mps2)
        why = check_physical(cal, gravity_mps2)
        if why is not None:
            raise UserError(f"gravity_mps2 {gravity_mps2:g} (with rover.*, physics.*): the launch calibration "
                            f"is not physical ({why})")
        _save(path, cal)
    return cal


def world_calibration(world: World) -> Calibration:
    """The world's calibration, loaded once per world."""
    if world.calibration is None:
        world.calibration = get_calibration(world.rover, world.physics, world.gravity_mps2)
    return world.calibration  # type: ignore[return-value]
