"""Minimal hfield for worlds built before hopsim.terrain.mjcf exists (no rocks, no texture).

Used only when ``hopsim.terrain.mjcf.add_terrain_to_spec`` cannot be imported; same names and
signature so build_world switches transparently.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hopsim.robot import constants as names
from hopsim.terrain.types import Terrain


def add_terrain_to_spec(spec: mujoco.MjSpec, terrain: Terrain, *, friction: float, solref: tuple[float, float]) -> None:
    """Add ``terrain.heights`` as an hfield geom; MuJoCo hfield row 0 is the -y edge like ``heights``."""
    h = np.asarray(terrain.heights, dtype=float)
    lo, hi = float(h.min()), float(h.max())
    span = max(hi - lo, 1e-3)
    base = 1.0  # thickness below the lowest point, m
    half = terrain.size_m / 2
    spec.add_hfield(
        name=names.TERRAIN_HFIELD,
        size=[half, half, span, base],
        nrow=h.shape[0],
        ncol=h.shape[1],
        userdata=((h - lo) / span).ravel().tolist(),
    )
    spec.worldbody.add_geom(
        name=names.TERRAIN_GEOM,
        type=mujoco.mjtGeom.mjGEOM_HFIELD,
        hfieldname=names.TERRAIN_HFIELD,
        pos=[0.0, 0.0, lo],
        friction=[friction, 0.005, 0.0001],
        solref=list(solref),
        rgba=[0.55, 0.53, 0.5, 1.0],
    )
    for i, rock in enumerate(terrain.rocks):
        name = f"{names.ROCK_GEOM_PREFIX}{i}"
        spec.add_mesh(name=name, uservert=np.asarray(rock.vertices, float).ravel().tolist(),
                      userface=np.asarray(rock.faces, int).ravel().tolist())
        spec.worldbody.add_geom(
            name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name,
            friction=[friction, 0.005, 0.0001], solref=list(solref), rgba=[*rock.rgb, 1.0],
        )
