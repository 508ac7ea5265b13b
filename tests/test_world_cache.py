"""The compiled-world cache (hopsim.sim.world_cache): a hit is the same model to the last byte, any input
change misses, textured worlds are not stored, and the cache stays within its budget."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from hopsim.render.config import CameraConfig
from hopsim.robot.config import RoverConfig
from hopsim.sim import world_cache
from hopsim.sim.config import PhysicsConfig
from hopsim.sim.world import build_world
from hopsim.terrain.config import TerrainConfig
from hopsim.terrain.generators import generate_terrain

G = 1.62


def _model_bytes(model: mujoco.MjModel) -> bytes:
    buf = np.zeros(mujoco.mj_sizeModel(model), np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return buf.tobytes()


def _build(terrain, rover: RoverConfig | None = None, **kw):
    return build_world(terrain, rover or RoverConfig(), CameraConfig(), PhysicsConfig(), G, **kw)


@pytest.fixture()
def cache_root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("HOPSIM_CACHE", str(tmp_path))
    monkeypatch.delenv("HOPSIM_WORLD_CACHE_MB", raising=False)
    return tmp_path / "world"


@pytest.fixture(scope="module")
def terrain_cfg() -> TerrainConfig:
    return TerrainConfig(generator="rolling", size_m=20.0, texture_px=256)


def test_a_hit_is_the_compiled_model_and_flies_alike(cache_root: Path, terrain_cfg, monkeypatch) -> None:
    terrain = generate_terrain(terrain_cfg, 3, with_texture=False)
    compiled = _build(terrain, cache=False)
    assert not cache_root.exists()  # cache=False neither reads nor writes
    miss = _build(terrain)
    assert len(list(cache_root.glob("*.mjb"))) == 1 and not list(cache_root.glob("*.tmp"))

    def no_compile(self):  # a hit must come from the cache
        raise AssertionError("a cache hit compiled the world")

    monkeypatch.setattr(mujoco.MjSpec, "compile", no_compile)
    hit = _build(terrain)
    monkeypatch.undo()
    assert _model_bytes(hit.model) == _model_bytes(compiled.model) == _model_bytes(miss.model)
    for world in (compiled, hit):
        world.data.qvel[:3] = (0.3, 0.1, 0.0)
        for _ in range(400):
            mujoco.mj_step(world.model, world.data)
    np.testing.assert_array_equal(hit.data.qpos, compiled.data.qpos)
    assert hit.ids == compiled.ids


def test_inputs_change_the_key_and_textures_are_not_stored(cache_root: Path, terrain_cfg) -> None:
    terrain = generate_terrain(terrain_cfg, 4, with_texture=False)
    _build(terrain)
    _build(terrain, RoverConfig(friction=0.5))  # another rover: another entry, not the first one's model
    other = _build(generate_terrain(terrain_cfg, 5, with_texture=False))
    assert len(list(cache_root.glob("*.mjb"))) == 3
    assert _model_bytes(other.model) == _model_bytes(
        _build(generate_terrain(terrain_cfg, 5, with_texture=False), cache=False).model)
    textured = generate_terrain(TerrainConfig(generator="rolling", size_m=20.0, texture_px=1024), 4)
    assert world_cache.world_key(textured, {}) is None  # 3 MB of albedo: compiled each time
    _build(textured)
    assert len(list(cache_root.glob("*.mjb"))) == 3


def test_the_cache_stays_within_its_budget(cache_root: Path, terrain_cfg, monkeypatch) -> None:
    for seed in (6, 7):
        _build(generate_terrain(terrain_cfg, seed, with_texture=False))
    sizes = sorted(p.stat().st_size for p in cache_root.glob("*.mjb"))
    monkeypatch.setenv("HOPSIM_WORLD_CACHE_MB", str((sizes[0] + sizes[1] // 2) / (1 << 20)))
    _build(generate_terrain(terrain_cfg, 8, with_texture=False))  # stores, then prunes the oldest
    assert len(list(cache_root.glob("*.mjb"))) == 1
    monkeypatch.setenv("HOPSIM_WORLD_CACHE_MB", "0")
    assert world_cache.world_key(generate_terrain(terrain_cfg, 9, with_texture=False), {}) is None
    monkeypatch.setenv("HOPSIM_WORLD_CACHE_MB", "lots")
    with pytest.raises(ValueError, match="HOPSIM_WORLD_CACHE_MB"):
        world_cache.budget_bytes()
