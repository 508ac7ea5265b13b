"""Put a Terrain into an mjSpec: hfield + albedo texture, and one convex mesh geom per rock."""

from __future__ import annotations

import mujoco
import numpy as np

from hopsim import mjcf_names as constants
from hopsim import mjlog
from hopsim.numerics import matmul
from hopsim.terrain.noise import STREAM_ROCK_TEXTURE, stream
from hopsim.terrain.texture import rock_texture
from hopsim.terrain.types import Terrain

mjlog.install()  # MuJoCo warnings to logging, not stdout and ./MUJOCO_LOG.TXT

HFIELD_BASE_M = 1.0  # depth of the hfield's solid base below its lowest point (collision prisms)
ROCK_TEXTURE_PX = 256
ROCK_TEXTURE_SCALE_M = 0.5  # one rock-texture tile spans this many metres of rock surface
_MIN_ELEVATION_M = 1e-6  # MuJoCo needs a positive elevation range even for flat ground


def _add_texture(spec: mujoco.MjSpec, name: str, img: np.ndarray) -> None:
    h, w, c = img.shape
    tex = spec.add_texture(name=name, type=mujoco.mjtTexture.mjTEXTURE_2D, width=w, height=h, nchannel=c)
    tex.data = np.ascontiguousarray(img, dtype=np.uint8).tobytes()


def _add_material(spec: mujoco.MjSpec, name: str, texture: str, rgba: list[float], repeat: list[float]) -> None:
    mat = spec.add_material(name=name, rgba=rgba, specular=0.05, shininess=0.05, reflectance=0.0)
    mat.texrepeat = repeat
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = texture


def _rock_texcoords(local: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Planar texture coordinates along two random axes, so every rock shows grain at some scale."""
    axes = rng.standard_normal((2, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return matmul(local, axes.T) / ROCK_TEXTURE_SCALE_M + rng.random(2)


def add_terrain_to_spec(
    spec: mujoco.MjSpec, terrain: Terrain, *, friction: float, solref: tuple[float, float]
) -> None:
    """Add the ground (hfield ``TERRAIN_HFIELD`` / geom ``TERRAIN_GEOM``) and rocks (``ROCK_GEOM_PREFIX``+i).

    MuJoCo rescales hfield data to [0, 1] × elevation_z; we pass data already normalised, set
    elevation_z to the height range and put the geom at z = heights.min(), so world heights equal
    ``terrain.heights`` (up to float32 rounding). Texture row 0 is +y, which is how MuJoCo projects
    a 2D texture onto an hfield (its rows run opposite to the elevation rows).
    """
    h = terrain.heights
    zmin, zmax = float(h.min()), float(h.max())
    span = zmax - zmin
    elevation = span if span > _MIN_ELEVATION_M else _MIN_ELEVATION_M
    data = (h - zmin) / span if span > 0 else np.zeros_like(h)
    half = terrain.size_m / 2
    spec.add_hfield(
        name=constants.TERRAIN_HFIELD, size=[half, half, elevation, HFIELD_BASE_M],
        nrow=terrain.n, ncol=terrain.n, userdata=data.ravel().tolist(),
    )
    _add_texture(spec, "terrain_albedo", terrain.texture)
    _add_material(spec, "terrain_mat", "terrain_albedo", [1.0, 1.0, 1.0, 1.0], [1.0, 1.0])
    geom_friction = [float(friction), 0.005, 0.0001]
    spec.worldbody.add_geom(
        name=constants.TERRAIN_GEOM, type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=constants.TERRAIN_HFIELD,
        pos=[0.0, 0.0, zmin], material="terrain_mat", friction=geom_friction, solref=list(solref),
    )
    if not terrain.rocks:
        return
    rng = stream(terrain.seed, STREAM_ROCK_TEXTURE)
    _add_texture(spec, "rock_grain", rock_texture(ROCK_TEXTURE_PX, rng))
    # One shared material, tinted per geom: MuJoCo's render context holds at most 1000 materials, and
    # a geom rgba that differs from the default overrides the material colour (the texture stays).
    _add_material(spec, "rock_mat", "rock_grain", [1.0, 1.0, 1.0, 1.0], [1.0, 1.0])
    for i, rock in enumerate(terrain.rocks):
        name = f"{constants.ROCK_GEOM_PREFIX}{i}"
        local = rock.vertices - rock.center  # mesh near its own origin: better float32 precision
        mesh = spec.add_mesh(name=f"{name}_mesh")
        mesh.uservert = local.ravel().tolist()
        mesh.userface = np.asarray(rock.faces, dtype=np.int32).ravel().tolist()
        mesh.usertexcoord = _rock_texcoords(local, rng).ravel().tolist()
        spec.worldbody.add_geom(
            name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{name}_mesh", pos=rock.center.tolist(),
            material="rock_mat", rgba=[*rock.rgb, 1.0], friction=geom_friction, solref=list(solref),
        )
