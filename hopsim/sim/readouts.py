"""Physics readouts of the rover: CoG, velocity, attitude, contacts, ground under it.

Timing rule: after ``mj_step`` the contacts, sensors and ``subtree_com`` describe the state at the
*start* of that step (they are computed before integration) while qpos/qvel are already advanced.
Functions here read the derived quantities, so pair them consistently (or call mj_forward first).
"""

from __future__ import annotations

import mujoco
import numpy as np

from hopsim.numerics import matmul
from hopsim.sim.world import World
from hopsim.terrain.types import Terrain

ROVER_RADIUS_M = 0.15  # lever used to turn angular speed into a point speed for the settle test


def cog_position(world: World) -> np.ndarray:
    """Whole-rover centre of mass (foot and wheel included), world frame, m."""
    return world.data.subtree_com[world.ids.rover_body].copy()


def body_rotation(world: World) -> np.ndarray:
    """3×3 world_from_body rotation of the rover shell."""
    return world.data.xmat[world.ids.rover_body].reshape(3, 3).copy()


def body_angular_velocity(world: World) -> np.ndarray:
    """Angular velocity of the shell in the world frame, rad/s (free joint's qvel is body-local)."""
    dof = world.ids.free_dof
    return matmul(body_rotation(world), world.data.qvel[dof + 3 : dof + 6])


def tilt_deg(world: World) -> float:
    """Angle between the body's up axis and world up, deg."""
    zz = float(np.clip(world.data.xmat[world.ids.rover_body][8], -1.0, 1.0))
    return float(np.degrees(np.arccos(zz)))


def heading_rad(world: World) -> float:
    """Yaw of the body's forward axis, counter-clockwise from +x."""
    R = world.data.xmat[world.ids.rover_body]
    return float(np.arctan2(R[3], R[0]))


def wrap_angle(a: float) -> float:
    """Angle wrapped to (-π, π]."""
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def settle_speed(world: World) -> float:
    """max(|v_cog|, |ω|·ROVER_RADIUS): the rover is still when this is small."""
    dof = world.ids.free_dof
    v = world.data.qvel
    lin = float(np.sqrt(v[dof] ** 2 + v[dof + 1] ** 2 + v[dof + 2] ** 2))
    ang = float(np.sqrt(v[dof + 3] ** 2 + v[dof + 4] ** 2 + v[dof + 5] ** 2))
    return max(lin, ang * ROVER_RADIUS_M)


def state_is_finite(world: World) -> bool:
    d = world.data
    return bool(np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all())


# Warnings that mean the integration blew up (MuJoCo then resets mjData). Contact/constraint buffer
# overflows and the like are not counted: they drop contacts but do not end the hop.
_INSTABILITY_WARNINGS = tuple(int(w) for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                                               mujoco.mjtWarning.mjWARN_BADQPOS))


def warning_count(world: World) -> int:
    """MuJoCo's instability warnings (bad qacc / qvel / qpos) raised so far on this data."""
    return int(sum(world.data.warning[i].number for i in _INSTABILITY_WARNINGS))


def in_bounds(world: World, xyz: np.ndarray, margin_m: float = 0.3) -> bool:
    """Inside the terrain square (minus a margin) and not fallen below it."""
    half = world.terrain.size_m / 2 - margin_m
    return bool(abs(xyz[0]) <= half and abs(xyz[1]) <= half and xyz[2] > float(world.terrain.heights.min()) - 1.0)


def surface_height_ray(world: World, x: float, y: float) -> float:
    """Height of the first static surface (ground or rock) below (x, y), by ray cast; NaN if none.

    The rover must not be above (x, y) (place_rover moves it away first).
    """
    top = float(world.terrain.heights.max()) + 10.0
    gid = np.zeros(1, np.int32)
    dist = mujoco.mj_ray(world.model, world.data, np.array([x, y, top]), np.array([0.0, 0.0, -1.0]), None, 1, -1, gid)
    return top - dist if dist >= 0 else float("nan")


def terrain_height(terrain: Terrain, x: float, y: float) -> float:
    """Bilinear ground height of the height grid (no rocks)."""
    c = terrain.coords
    n = terrain.n
    fx = np.clip((x - c[0]) / terrain.cell_m, 0, n - 1 - 1e-9)
    fy = np.clip((y - c[0]) / terrain.cell_m, 0, n - 1 - 1e-9)
    j, i = int(fx), int(fy)
    tx, ty = fx - j, fy - i
    h = terrain.heights
    return float(
        (1 - ty) * ((1 - tx) * h[i, j] + tx * h[i, j + 1]) + ty * ((1 - tx) * h[i + 1, j] + tx * h[i + 1, j + 1])
    )


ROVER_REACH_M = 0.3  # farthest rover point from the CoG (foot extended included), with margin


def clear_of_ground(world: World, xyz: np.ndarray, horizon_m: float) -> bool:
    """True if nothing static (ground or rock) can touch the rover within ``horizon_m`` of travel.

    A conservative bound from the height grid and the rock tops near (x, y); used to skip collision
    detection in mid-flight (no contact can occur there, so the dynamics are unchanged).
    """
    if not (np.isfinite(xyz).all() and np.isfinite(horizon_m)):
        return False  # a blown-up state: single-step, so the hop loop sees it at once
    t = world.terrain
    reach = ROVER_REACH_M + horizon_m
    z_low = float(xyz[2]) - reach
    c0, cell, n = -0.5 * t.size_m, t.cell_m, t.n
    j0 = max(int((xyz[0] - reach - c0) / cell), 0)
    j1 = min(int((xyz[0] + reach - c0) / cell) + 2, n)
    i0 = max(int((xyz[1] - reach - c0) / cell), 0)
    i1 = min(int((xyz[1] + reach - c0) / cell) + 2, n)
    if i0 >= i1 or j0 >= j1 or z_low <= float(t.heights[i0:i1, j0:j1].max()):
        return False
    rb = world.rock_bounds
    if len(rb):
        near = np.hypot(rb[:, 0] - xyz[0], rb[:, 1] - xyz[1]) < rb[:, 3] + reach
        if near.any() and z_low <= float(rb[near, 2].max()):
            return False
    return True
