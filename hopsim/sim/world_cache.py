"""Disk cache of compiled worlds (MuJoCo binary models), keyed by terrain key, configs and code version.

A batch runs each mission in its own process, so an in-memory cache would serve nothing; on disk the
second planner on a seed, a resumed or repeated batch, the regression suite and ``hopsim dispersion``
load the compiled model (~10 ms) instead of compiling it (~0.2-0.3 s per mission). Only worlds without
a real ground texture are stored (oracle missions without artefacts): a textured world is ~50 MB
bigger and its texture is rebuilt anyway.

Location: ``$HOPSIM_CACHE/world`` or ``<repo>/.cache/hopsim/world`` (next to the terrain cache).
``HOPSIM_WORLD_CACHE_MB`` bounds its size (default 1024; 0 turns the cache off); the least recently
used entries are removed first. Entries are written atomically (hopsim.atomic).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from pathlib import Path

import mujoco
import numpy as np

from hopsim.atomic import atomic_file
from hopsim.terrain.cache import cache_dir as terrain_cache_dir
from hopsim.terrain.types import Terrain
from hopsim.version import code_version

DEFAULT_BUDGET_MB = 1024
MAX_TEXTURE_BYTES = 1 << 20  # a textured world (the 4096^2 albedo is 50 MB) is not stored


def cache_dir() -> Path:
    return terrain_cache_dir().parent / "world"


def budget_bytes() -> int:
    """The cache's size bound from ``HOPSIM_WORLD_CACHE_MB`` (0: no cache)."""
    raw = os.environ.get("HOPSIM_WORLD_CACHE_MB", str(DEFAULT_BUDGET_MB))
    try:
        return max(0, int(float(raw) * (1 << 20)))
    except ValueError:
        raise ValueError(f"HOPSIM_WORLD_CACHE_MB must be a number of megabytes, got {raw!r}") from None


def world_key(terrain: Terrain, configs: dict[str, object]) -> str | None:
    """The cache key of a world, or None when it is not cached (no terrain key, a textured terrain,
    or the cache turned off). ``configs``: every input of build_world besides the terrain, as JSON."""
    if not terrain.cache_key or terrain.texture.nbytes > MAX_TEXTURE_BYTES or budget_bytes() == 0:
        return None
    payload = {
        "terrain": terrain.cache_key,
        "texture": hashlib.sha256(terrain.texture.tobytes()).hexdigest(),
        "configs": configs,
        "code": code_version(),  # hopsim's source and models: any change to how a world is built
        "mujoco": mujoco.__version__,
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:32]


def load(key: str) -> mujoco.MjModel | None:
    """The cached model for ``key``, or None if absent or unreadable."""
    path = cache_dir() / f"{key}.mjb"
    if not path.is_file():
        return None
    try:
        model = mujoco.MjModel.from_binary_path(str(path))
    except (OSError, ValueError):
        return None
    with contextlib.suppress(OSError):  # removed by another process's prune meanwhile
        os.utime(path)  # least recently used goes first when the cache is pruned
    return model


def store(key: str, model: mujoco.MjModel) -> None:
    """Save ``model`` under ``key`` (atomic replace), then prune the cache to its budget."""
    buffer = np.zeros(mujoco.mj_sizeModel(model), np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    with atomic_file(cache_dir() / f"{key}.mjb") as f:
        f.write(buffer.tobytes())
    prune(budget_bytes())


def prune(budget: int) -> None:
    """Remove the least recently used entries until the cache holds at most ``budget`` bytes."""
    entries = []
    for path in cache_dir().glob("*.mjb"):
        try:
            st = path.stat()
        except OSError:
            continue  # removed by another process meanwhile
        entries.append((st.st_mtime, st.st_size, path))
    total = sum(size for _, size, _ in entries)
    for _, size, path in sorted(entries):
        if total <= budget:
            break
        path.unlink(missing_ok=True)
        total -= size
