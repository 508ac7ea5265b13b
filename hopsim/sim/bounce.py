"""The bounce model, measured on the simulator (``hopsim.physics.bounce`` explains its use).

Monte Carlo landings: for each impact speed (that of a level 45° hop of 2, 4.5 and 7 m) and ground
slope (0-20°), the rover arrives level, in its launch attitude, at the ballistic impact velocity on a
rough inclined plane (the scenario's fractal roughness, no rocks), from 24 approach directions
relative to the fall line; it lands, bounces and settles under the mission's own physics. The
rest-minus-touchdown displacement is tabulated along and across the incoming direction (pooled, and
as drift along it and down the fall line plus a residual core and tail: ``fit_landing_cell``; a
slide still going after 15 s counts with the distance it had covered), and whether the rover came to
rest tipped (tilt over ``rover.max_tip_deg``) feeds the tipping model; two steeper slopes (24°,
28°), where tipping is common, anchor that fit without entering the tables. Cached like
the launch calibration: ``$HOPSIM_CACHE/bounce_model_<hash>.json``, keyed by the rover, physics,
gravity, hopper.xml and the roughness.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import mujoco
import numpy as np

from hopsim.atomic import atomic_file
from hopsim.physics.bounce import BounceModel, LandingCell, fit_landing_cell, fit_tip_logistic
from hopsim.render.config import CameraConfig
from hopsim.robot.config import RoverConfig
from hopsim.sim import readouts as ro
from hopsim.sim.calibration import cache_dir
from hopsim.sim.config import PhysicsConfig
from hopsim.sim.world import HOPPER_XML, build_world

BOUNCE_VERSION = 3  # 2: the tipping model (tip_logit); 3: directional drift, core and tail, slides
HOP_DISTANCES_M = (2.0, 4.5, 7.0)
SLOPES_DEG = (0.0, 7.0, 14.0, 20.0)
TIP_ONLY_SLOPES_DEG = (24.0, 28.0)  # landed on for the tipping fit only
N_DIRECTIONS = 24
SETTLE_LIMIT_S = 15.0
DOWNHILL = np.array([-1.0, 0.0])  # the incline rises toward +x


def bounce_key(rover: RoverConfig, physics: PhysicsConfig, gravity_mps2: float, roughness_m: float,
               roughness_wavelength_m: float) -> str:
    payload = json.dumps({
        "v": BOUNCE_VERSION, "rover": rover.model_dump(mode="json"), "physics": physics.model_dump(mode="json"),
        "g": gravity_mps2, "xml": hashlib.sha256(HOPPER_XML.read_bytes()).hexdigest(),
        "rough": [roughness_m, roughness_wavelength_m],
    }, sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


def _land(world, xy: np.ndarray, velocity: np.ndarray) -> np.ndarray | None:
    """Drop the rover level just above (x, y) with ``velocity``; (touchdown xy, rest xy, rest tilt in degrees,
    1 if it settled else 0: still sliding after SETTLE_LIMIT_S, where it had got to) or None (never touched
    down, or the state went non-finite)."""
    from hopsim.sim.stance import reset_joints

    m, d, ids = world.model, world.data, world.ids
    q0, v0 = ids.free_qpos, ids.free_dof
    yaw = float(np.arctan2(velocity[1], velocity[0]))
    d.qpos[q0 : q0 + 3] = [0.0, 0.0, float(world.terrain.heights.max()) + 50.0]
    mujoco.mj_kinematics(m, d)
    z = max(ro.surface_height_ray(world, float(xy[0]) + dx, float(xy[1]) + dy)
            for dx in (-0.15, 0.0, 0.15) for dy in (-0.15, 0.0, 0.15))
    d.qpos[q0 : q0 + 3] = [xy[0], xy[1], z + world.standing_cog_height + 0.02]
    d.qpos[q0 + 3 : q0 + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    reset_joints(world)
    d.qvel[v0 : v0 + 3] = velocity
    mujoco.mj_forward(m, d)
    p = world.physics
    dt = m.opt.timestep
    touchdown = None
    chunk = max(1, round(0.01 / dt))
    need = int(np.ceil(p.settle_time_s / (chunk * dt)))
    still = 0
    for _ in range(int(SETTLE_LIMIT_S / (chunk * dt))):
        for _ in range(chunk):
            mujoco.mj_step(m, d)
            if touchdown is None and d.ncon > 0:
                touchdown = d.subtree_com[ids.rover_body][:2].copy()
        if touchdown is not None:
            still = still + 1 if ro.settle_speed(world) < p.settle_speed_mps else 0
            if still >= need:
                return np.r_[touchdown, ro.cog_position(world)[:2], ro.tilt_deg(world), 1.0]
        if not ro.state_is_finite(world):
            return None
    return None if touchdown is None else np.r_[touchdown, ro.cog_position(world)[:2], ro.tilt_deg(world), 0.0]


def measure_bounce_model(rover: RoverConfig, physics: PhysicsConfig, gravity_mps2: float, roughness_m: float,
                         roughness_wavelength_m: float) -> BounceModel:
    from hopsim.terrain.config import TerrainConfig
    from hopsim.terrain.generators import generate_terrain

    theta = np.deg2rad(rover.launch_angle_deg)
    speeds = np.sqrt(gravity_mps2 * np.array(HOP_DISTANCES_M) / np.sin(2 * theta))
    cells: dict[tuple[int, int], LandingCell] = {}
    rng = np.random.default_rng(20261216)
    tip_slopes: list[float] = []
    tip_speeds: list[float] = []
    tipped: list[bool] = []
    for j, slope in enumerate(SLOPES_DEG + TIP_ONLY_SLOPES_DEG):
        tcfg = TerrainConfig.model_validate({
            "generator": "incline", "size_m": 30.0, "resolution": 129, "texture_px": 64,
            "roughness_m": roughness_m, "roughness_wavelength_m": roughness_wavelength_m,
            "incline": {"slope_deg": slope, "azimuth_deg": 0.0, "add_roughness": roughness_m > 0},
            "rocks": {"density": 0.0}})
        world = build_world(generate_terrain(tcfg, 0), rover, CameraConfig(), physics, gravity_mps2)
        for i, v in enumerate(speeds):
            incoming, displacement = [], []
            for k in range(N_DIRECTIONS):
                psi = 2 * np.pi * k / N_DIRECTIONS  # approach azimuth; the plane rises toward +x
                vel = v * np.array([np.cos(theta) * np.cos(psi), np.cos(theta) * np.sin(psi), -np.sin(theta)])
                res = _land(world, rng.uniform(-6.0, 6.0, 2), vel)
                # the tipping law is P(tipped | came to rest): a rover still sliding after SETTLE_LIMIT_S on
                # an endless plane would stop where real ground levels out; its slide so far enters the
                # displacement's tail instead, where the risk map weighs the ground it slides to
                if res is not None and res[5] > 0:
                    tip_slopes.append(slope)
                    tip_speeds.append(float(v))
                    tipped.append(bool(res[4] > rover.max_tip_deg))
                if res is not None:
                    incoming.append([np.cos(psi), np.sin(psi)])
                    displacement.append(res[2:4] - res[:2])
            if j < len(SLOPES_DEG):
                cells[i, j] = fit_landing_cell(np.reshape(incoming, (-1, 2)), np.reshape(displacement, (-1, 2)),
                                               DOWNHILL if slope > 0 else None)
    tables = {f: np.array([[getattr(cells[i, j], f) for j in range(len(SLOPES_DEG))] for i in range(len(speeds))])
              for f in LandingCell.__dataclass_fields__}
    tip_logit = fit_tip_logistic(np.array(tip_slopes), np.array(tip_speeds), np.array(tipped))
    return BounceModel(speeds, np.array(SLOPES_DEG), tip_logit=tip_logit, **tables)


def get_bounce_model(rover: RoverConfig, physics: PhysicsConfig, gravity_mps2: float, roughness_m: float,
                     roughness_wavelength_m: float) -> BounceModel:
    """Cached bounce model (measured once: 432 landings, ~30 s on one core)."""
    key = bounce_key(rover, physics, gravity_mps2, roughness_m, roughness_wavelength_m)
    path = Path(cache_dir()) / f"bounce_model_{key}.json"
    try:
        return BounceModel.from_dict(json.loads(path.read_text()))
    except (OSError, ValueError, KeyError):
        pass
    model = measure_bounce_model(rover, physics, gravity_mps2, roughness_m, roughness_wavelength_m)
    with atomic_file(path, "w") as f:
        f.write(json.dumps(model.to_dict()))
    return model
