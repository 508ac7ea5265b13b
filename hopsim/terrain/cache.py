"""Disk cache of generated terrains, keyed by (generator, parameters, seed, generator version).

Location: ``$HOPSIM_CACHE/terrain`` or ``<repo>/.cache/hopsim/terrain``. Writers save to a unique
temp file in the same folder and replace it into place (hopsim.atomic), so concurrent writers of the same
key are safe (last one wins with identical content) and readers never see a partial file.
"""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from pathlib import Path

import numpy as np

from hopsim.atomic import atomic_file
from hopsim.paths import CHECKOUT_ROOT
from hopsim.terrain.config import TerrainConfig
from hopsim.terrain.types import Rock, Terrain

# Bump whenever generated output changes for the same config and seed (invalidates old entries).
GENERATOR_VERSION = 2


def cache_dir() -> Path:
    root = os.environ.get("HOPSIM_CACHE")
    base = Path(root) if root else CHECKOUT_ROOT / ".cache" / "hopsim"
    return base / "terrain"


def cache_key(cfg: TerrainConfig, seed: int) -> str:
    terrain = cfg.model_dump(mode="json")
    payload = {"version": GENERATOR_VERSION, "terrain": terrain, "seed": int(seed)}
    if cfg.generator == "dem":  # the grid's content, not only its name: a re-import invalidates the entry
        from hopsim.terrain import dem

        payload["dem_grid"] = dem.grid_digest(dem.resolve_grid_path(cfg.dem.path))
    else:  # keys of the other generators stay what they were before the dem section existed
        terrain.pop("dem", None)
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:32]


def _path(key: str) -> Path:
    return cache_dir() / f"{key}.npz"


def store(terrain: Terrain) -> Path:
    """Write ``terrain`` under its cache key (atomic replace)."""
    rocks = terrain.rocks
    arrays = {
        "heights": terrain.heights,
        "size_m": np.float64(terrain.size_m),
        "seed": np.int64(terrain.seed),
        "rock_center": np.array([r.center for r in rocks], np.float64).reshape(-1, 3),
        "rock_radius": np.array([r.radius for r in rocks], np.float64),
        "rock_rgb": np.array([r.rgb for r in rocks], np.float64).reshape(-1, 3),
        "rock_nv": np.array([len(r.vertices) for r in rocks], np.int64),
        "rock_nf": np.array([len(r.faces) for r in rocks], np.int64),
        "rock_vertices": np.concatenate([r.vertices for r in rocks]) if rocks else np.zeros((0, 3)),
        "rock_faces": np.concatenate([r.faces for r in rocks]) if rocks else np.zeros((0, 3), np.int32),
    }
    path = _path(terrain.cache_key)
    with atomic_file(path) as f:
        np.savez(f, **arrays)  # heights and rocks only: the texture is rebuilt on load (generators.py)
    return path


def load(key: str) -> Terrain | None:
    """The cached terrain for ``key``, or None if absent or unreadable."""
    path = _path(key)
    if not path.is_file():
        return None
    try:
        with np.load(path) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError):
        return None
    nv, nf = data["rock_nv"], data["rock_nf"]
    v_split = np.split(data["rock_vertices"], np.cumsum(nv)[:-1]) if len(nv) else []
    f_split = np.split(data["rock_faces"], np.cumsum(nf)[:-1]) if len(nf) else []
    rocks = tuple(
        Rock(
            center=data["rock_center"][i],
            radius=float(data["rock_radius"][i]),
            vertices=v_split[i],
            faces=f_split[i],
            rgb=tuple(float(c) for c in data["rock_rgb"][i]),  # type: ignore[arg-type]
        )
        for i in range(len(nv))
    )
    return Terrain(
        heights=data["heights"], size_m=float(data["size_m"]), texture=np.zeros((1, 1, 3), np.uint8), rocks=rocks,
        seed=int(data["seed"]), cache_key=key,
    )
