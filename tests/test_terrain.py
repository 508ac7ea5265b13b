"""Terrain stage: determinism, cache, rock law, MuJoCo agreement, ground truth, scene geometry."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from pathlib import Path

import cv2
import mujoco
import numpy as np
import pytest

from hopsim import mjcf_names as constants
from hopsim.config import load_scenario
from hopsim.terrain import cache
from hopsim.terrain.config import RockConfig, TerrainConfig
from hopsim.terrain.generators import TERRAIN_GENERATORS, build_terrain, generate_terrain
from hopsim.terrain.groundtruth import (
    ground_height,
    ground_normal,
    rock_occupancy,
    rock_top_height,
    safety_map,
    surface_height,
    surface_normal,
)
from hopsim.terrain.mjcf import add_terrain_to_spec
from hopsim.terrain.noise import stream
from hopsim.terrain.rocks import expected_mean_radius, sample_radii
from hopsim.terrain.types import Terrain

cv2.setNumThreads(1)
GENERATORS = TERRAIN_GENERATORS.names()
SMALL_TEX = 256  # most tests do not look at the texture; keep them fast


def small_cfg(gen: str, **kw: object) -> TerrainConfig:
    return TerrainConfig(generator=gen, texture_px=SMALL_TEX, **kw)


@pytest.fixture(scope="module", params=GENERATORS)
def terrain(request: pytest.FixtureRequest) -> Terrain:
    return build_terrain(small_cfg(request.param), seed=5)


def compile_world(t: Terrain) -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    spec.visual.quality.shadowsize = 0
    spec.visual.map.znear = 0.001
    add_terrain_to_spec(spec, t, friction=0.9, solref=(-20000.0, -50.0))
    return spec.compile()


def test_registry_has_required_generators() -> None:
    assert {"flat", "flat_rocky", "rolling", "valley_plateau", "crater_field", "incline", "dem"} <= set(GENERATORS)


@pytest.mark.parametrize("gen", GENERATORS)
def test_deterministic_per_seed(gen: str) -> None:
    cfg = small_cfg(gen, rocks=RockConfig(density=0.02))  # fewer rocks: same code path, faster
    a, b, c = (build_terrain(cfg, s) for s in (11, 11, 12))
    assert np.array_equal(a.heights, b.heights) and np.array_equal(a.texture, b.texture)
    assert len(a.rocks) == len(b.rocks)
    assert all(np.array_equal(r.vertices, q.vertices) for r, q in zip(a.rocks, b.rocks, strict=True))
    assert a.cache_key == b.cache_key != c.cache_key
    if gen not in ("flat", "incline"):  # exact planes: identical heights for every seed
        assert not np.array_equal(a.heights, c.heights)
    assert not np.array_equal(a.texture, c.texture)
    assert len(a.rocks) != len(c.rocks) or not np.array_equal(a.rocks[0].vertices, c.rocks[0].vertices)


def test_streams_are_independent() -> None:
    """Changing the rock parameters must not change heights or texture (separate random streams)."""
    a = build_terrain(small_cfg("rolling"), 3)
    b = build_terrain(small_cfg("rolling", rocks=RockConfig(density=0.02)), 3)
    assert np.array_equal(a.heights, b.heights) and np.array_equal(a.texture, b.texture)


def test_cache_returns_identical_data(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HOPSIM_CACHE", str(tmp_path))
    cfg = small_cfg("crater_field")
    fresh = generate_terrain(cfg, 7)
    import hopsim.terrain.generators as gens

    real_build = gens.build_terrain

    def no_build(*args, **kwargs):  # a hit must come from the cache, not be generated again
        raise AssertionError("cache hit regenerated the terrain")

    monkeypatch.setattr(gens, "build_terrain", no_build)
    hit = generate_terrain(cfg, 7)
    monkeypatch.setattr(gens, "build_terrain", real_build)
    files = list((tmp_path / "terrain").glob("*.npz"))
    assert len(files) == 1 and files[0].stem == fresh.cache_key
    assert not list((tmp_path / "terrain").glob("*.tmp"))  # temp file was renamed into place
    assert np.array_equal(fresh.heights, hit.heights) and np.array_equal(fresh.texture, hit.texture)
    assert len(fresh.rocks) == len(hit.rocks) and hit.cache_key == fresh.cache_key
    for r, q in zip(fresh.rocks, hit.rocks, strict=True):
        assert np.array_equal(r.vertices, q.vertices) and np.array_equal(r.faces, q.faces)
        assert r.rgb == q.rgb and r.radius == q.radius and np.array_equal(r.center, q.center)
    files[0].write_bytes(b"garbage")  # a corrupt entry is regenerated, not fatal
    again = generate_terrain(cfg, 7)
    assert np.array_equal(again.heights, fresh.heights)
    assert cache.load(fresh.cache_key) is not None


def test_radii_follow_exponential_law() -> None:
    cfg = RockConfig(mean_radius_m=0.15, min_radius_m=0.05, max_radius_m=0.8)
    r = sample_radii(np.random.default_rng(0), 200_000, cfg)
    assert r.min() >= cfg.min_radius_m and r.max() <= cfg.max_radius_m
    assert abs(r.mean() - expected_mean_radius(cfg)) < 0.005 * expected_mean_radius(cfg)
    # exponential tail: P(r > lo + k·mu) ≈ e^-k (truncation at 0.8 m is negligible here)
    for k in (1.0, 2.0):
        assert abs(np.mean(r > cfg.min_radius_m + k * cfg.mean_radius_m) - np.exp(-k)) < 0.01


def test_rock_field_density_and_sizes() -> None:
    cfg = small_cfg("flat", size_m=40.0, rocks=RockConfig(density=0.3))
    t = build_terrain(cfg, 2)
    area = (cfg.size_m - 2 * cfg.rocks.max_radius_m) ** 2
    n = len(t.rocks)
    assert abs(n - 0.3 * area) < 5 * np.sqrt(0.3 * area)  # Poisson count (minus the start clearing)
    radii = np.array([r.radius for r in t.rocks])
    assert abs(radii.mean() - expected_mean_radius(cfg.rocks)) < 4 * radii.std() / np.sqrt(n)


def test_rocks_partly_buried_and_clear_of_start(terrain: Terrain) -> None:
    assert terrain.rocks
    for rock in terrain.rocks:
        v = rock.vertices
        rel = v[:, 2] - ground_height(terrain, v[:, 0], v[:, 1])
        assert rel.min() < -1e-3, "rock floats"
        assert rel.max() > 1e-3, "rock fully buried"
        assert np.min(np.hypot(v[:, 0], v[:, 1])) >= 1.0
    assert not rock_occupancy(terrain, np.array([0.0]), np.array([0.0]))[0]


def test_mj_ray_matches_ground_truth(terrain: Terrain) -> None:
    m = compile_world(terrain)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-25, 25, (400, 2))
    # plus points aimed at rock tops, so both branches are exercised
    rocks = terrain.rocks[:: max(1, len(terrain.rocks) // 60)]
    pts = np.vstack([pts, [r.center[:2] for r in rocks]])
    z0 = terrain.heights.max() + 5.0
    hit = np.empty(len(pts))
    gid = np.zeros(1, np.int32)
    for i, (x, y) in enumerate(pts):
        dist = mujoco.mj_ray(m, d, np.array([x, y, z0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, gid)
        hit[i] = z0 - dist
    on_rock = np.isfinite(rock_top_height(terrain, pts[:, 0], pts[:, 1]))
    truth = surface_height(terrain, pts[:, 0], pts[:, 1])
    ground = ground_height(terrain, pts[:, 0], pts[:, 1])
    assert np.max(np.abs(hit[~on_rock] - ground[~on_rock])) < 1e-3
    assert on_rock.sum() >= 10
    assert np.max(np.abs(hit[on_rock] - truth[on_rock])) < 1e-3


def test_hfield_world_heights_exact(terrain: Terrain) -> None:
    """MuJoCo's stored hfield (normalised data × elevation + geom z) reproduces Terrain.heights."""
    m = compile_world(terrain)
    hid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_HFIELD, constants.TERRAIN_HFIELD)
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, constants.TERRAIN_GEOM)
    world = m.hfield_data.reshape(terrain.n, terrain.n) * m.hfield_size[hid, 2] + m.geom_pos[gid, 2]
    assert np.max(np.abs(world - terrain.heights)) < 1e-5
    assert m.ngeom == 1 + len(terrain.rocks)
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{constants.ROCK_GEOM_PREFIX}0") >= 0
    assert np.allclose(m.geom_friction[:, 0], 0.9) and np.allclose(m.geom_solref, [-20000.0, -50.0])


def test_compiles_and_steps_without_warnings(terrain: Terrain) -> None:
    spec = mujoco.MjSpec()
    add_terrain_to_spec(spec, terrain, friction=0.9, solref=(0.02, 1.0))
    z = float(ground_height(terrain, np.array(0.0), np.array(0.0)))
    body = spec.worldbody.add_body(pos=[0.0, 0.0, z + 0.3])
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1, 0, 0], mass=1.0)
    m = spec.compile()
    d = mujoco.MjData(m)
    for _ in range(500):
        mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning)
    # resting on the ground where it is now (on a slope, e.g. incline, it rolls downhill)
    x, y = np.array(d.qpos[0]), np.array(d.qpos[1])
    rest = float(ground_height(terrain, x, y)) + 0.1 / float(ground_normal(terrain, x, y, 0.2)[2])
    assert abs(d.qpos[2] - rest) < 0.05


def tilted(a: float, b: float) -> Terrain:
    xs = np.linspace(-10, 10, 81)
    X, Y = np.meshgrid(xs, xs)
    return Terrain(heights=a * X + b * Y + 1.0, size_m=20.0, texture=np.zeros((4, 4, 3), np.uint8))


def test_normals_of_tilted_plane_exact() -> None:
    a, b = 0.3, -0.2
    t = tilted(a, b)
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-8, 8, (2, 500))
    n = ground_normal(t, x, y, 0.25)
    exact = np.array([-a, -b, 1.0]) / np.linalg.norm([-a, -b, 1.0])
    assert np.max(np.abs(n - exact)) < 1e-12
    assert np.max(np.abs(ground_height(t, x, y) - (a * x + b * y + 1.0))) < 1e-12
    slope = np.degrees(np.arctan(np.hypot(a, b)))  # 19.8°
    sm = safety_map(t, (0.0, 0.0), 5.0, 200, slope - 0.01, 0.25)
    assert np.max(np.abs(sm.slope_deg - slope)) < 1e-9
    assert not sm.safe.any()
    assert safety_map(t, (0.0, 0.0), 5.0, 50, slope + 0.01, 0.25).safe.all()


def test_surface_normal_sees_rocks_the_ground_normal_does_not() -> None:
    """The truth a cloud's normals are judged against: over a rock's flank the surface is steep; the
    bare ground under it is flat; away from rocks the two agree exactly."""
    t = build_terrain(small_cfg("flat", size_m=30.0, rocks=RockConfig(density=0.5)), 4)
    big = max(t.rocks, key=lambda r: r.radius)
    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    r = 0.7 * big.radius  # on the flank, inside the outline
    x, y = big.center[0] + r * np.cos(ang), big.center[1] + r * np.sin(ang)
    tilt = lambda n: np.degrees(np.arccos(np.clip(n[..., 2], -1.0, 1.0)))  # noqa: E731
    assert np.all(tilt(ground_normal(t, x, y, 0.15)) < 1e-6)
    assert np.median(tilt(surface_normal(t, x, y, 0.15))) > 20.0
    pts = np.random.default_rng(0).uniform(-14, 14, (400, 2))
    clear = np.ones(len(pts), bool)
    for rock in t.rocks:  # more than the footprint disc's radius from every rock's xy bounding box
        lo, hi = rock.vertices[:, :2].min(0) - 0.1, rock.vertices[:, :2].max(0) + 0.1
        clear &= ~np.all((pts >= lo) & (pts <= hi), axis=1)
    far = pts[clear]
    assert len(far) > 20
    diff = surface_normal(t, far[:, 0], far[:, 1], 0.15) - ground_normal(t, far[:, 0], far[:, 1], 0.15)
    assert np.abs(diff).max() < 1e-12, np.abs(diff).max()


def test_safety_map_rocks() -> None:
    # (Its speed, ~0.13 s at 800², is a benchmark figure, not a unit test: a timed assert failed under load.)
    t = build_terrain(small_cfg("flat", size_m=30.0, rocks=RockConfig(density=0.5)), 4)
    sm = safety_map(t, (5.0, 0.0), 10.0, 800, 20.0, 0.25)
    assert sm.safe.shape == (800, 800) and np.all(np.diff(sm.xs) > 0) and np.all(np.diff(sm.ys) > 0)
    assert np.all(sm.slope_deg < 1e-9)  # flat ground: only rocks make pixels unsafe
    X, Y = np.meshgrid(sm.xs, sm.ys)
    occ = rock_occupancy(t, X, Y)
    assert occ.any() and not (sm.safe & occ).any()
    # a pixel is safe iff no protruding rock lies within the footprint radius (checked on a sample)
    rng = np.random.default_rng(3)
    idx = rng.integers(0, 800, (300, 2))
    ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    rx = np.concatenate([r * np.cos(ang) for r in (0.0, 0.06, 0.115)])
    ry = np.concatenate([r * np.sin(ang) for r in (0.0, 0.06, 0.115)])
    near = rock_occupancy(t, sm.xs[idx[:, 1], None] + rx, sm.ys[idx[:, 0], None] + ry).any(axis=1)
    assert near.any() and not sm.safe[idx[near, 0], idx[near, 1]].any()


def test_valley_plateau_geometry() -> None:
    """The paper's Figs. 3/15 set-up, relative to the scenario's own numbers: from the bootstrap
    landing point in the valley, a flat plateau lies ahead within hop range behind a steep flank,
    and the flat valley floor continues sideways."""
    scenario = load_scenario("valley-plateau")
    cfg = scenario.terrain.model_copy(update={"texture_px": SMALL_TEX})
    t = build_terrain(cfg, 0)
    H, E = cfg.plateau.height_m, cfg.plateau.edge_x_m
    land = scenario.bootstrap_distance_m

    def h(x: float, y: float) -> float:
        return float(ground_height(t, np.array(x), np.array(y)))

    def slope(x: float, y: float) -> float:
        return float(np.degrees(np.arccos(np.clip(ground_normal(t, np.array(x), np.array(y), 0.25)[2], -1.0, 1.0))))

    assert abs(h(0, 0)) < 0.1 and slope(0, 0) < 5  # flat valley floor at the start
    assert abs(h(land, 0)) < 0.1 and slope(land, 0) < 8  # ... and where the bootstrap hop lands
    assert H >= 0.5  # well above the protrusion threshold: a ground-plane planner must reject it
    top = np.arange(E + 0.5, E + cfg.plateau.length_m - 1.0, 0.5)
    assert all(h(x, 0) > 0.8 * H and slope(x, 0) < 8 for x in top)
    # the plateau top is within hop range of the landing point, at a small deviation
    px, py = land + 6.3 * np.cos(np.radians(10)), 6.3 * np.sin(np.radians(10))
    assert h(px, py) > 0.8 * H and slope(px, py) < 8
    # steep front flank (> α = 20°)
    flank = max(slope(x, 0) for x in np.linspace(E - H / np.tan(np.radians(20)), E, 80))
    assert 30 <= flank <= 45
    # the valley floor continues sideways: ~5 m from the landing point at 50-60° it is flat and low
    for ang in (50, 55, 60, -50, -55, -60):
        a = np.radians(ang)
        x, y = land + 5.0 * np.cos(a), 5.0 * np.sin(a)
        assert abs(h(x, y)) < 0.15 and slope(x, y) < 10
    # beyond the plateau a gentle ramp leads down to the goal
    assert all(slope(x, 0) < 15 for x in np.arange(E + cfg.plateau.length_m, scenario.goal.x_m, 0.5))
    assert h(scenario.goal.x_m, 0.0) < h(E + 1.0, 0.0)


def test_crater_field_has_craters() -> None:
    from hopsim.terrain.generators import crater_layout

    cfg = load_scenario("crater-field").terrain.model_copy(update={"texture_px": SMALL_TEX})
    craters = crater_layout(cfg, stream(0, 99))
    assert len(craters) == cfg.craters.count
    assert np.all((craters[:, 2] * 2 >= 3.0) & (craters[:, 2] * 2 <= 8.0))
    assert np.all(np.hypot(craters[:, 0], craters[:, 1]) > craters[:, 2])  # start outside every crater


@pytest.mark.parametrize("name", ["flat-rocky", "rolling-hills", "crater-field", "valley-plateau"])
def test_scenarios_load(name: str) -> None:
    cfg = load_scenario(name)
    assert cfg.terrain.generator in TERRAIN_GENERATORS
    assert 18.0 <= cfg.goal.x_m <= 26.0


def render_view(t: Terrain, pitch_deg: float = 40.0, fovy_deg: float = 100.0) -> np.ndarray:
    spec = mujoco.MjSpec()
    spec.visual.quality.shadowsize = 0
    spec.visual.map.znear = 0.001
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.3, 0.3, 0.3]
    spec.worldbody.add_light(
        pos=[0, 0, 20], dir=[0.4, 0.3, -1], diffuse=[0.7, 0.7, 0.7], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    )
    add_terrain_to_spec(spec, t, friction=0.9, solref=(0.02, 1.0))
    z = float(ground_height(t, np.array(0.0), np.array(0.0)))
    p = np.radians(pitch_deg)
    # camera looks along +x, pitched down: image right = -y, image up = (sin p, 0, cos p)
    axes = [0, -1, 0, np.sin(p), 0, np.cos(p)]
    spec.worldbody.add_camera(name="eye", pos=[0, 0, z + 1.5], xyaxes=axes, fovy=fovy_deg)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    with mujoco.Renderer(m, 480, 640) as r:
        r.update_scene(d, camera="eye")
        return r.render()


@pytest.mark.parametrize("gen", GENERATORS)
def test_sift_features_in_rendered_frame(gen: str) -> None:
    t = build_terrain(TerrainConfig(generator=gen), 5)  # full-resolution texture
    img = render_view(t)
    n = len(cv2.SIFT_create().detect(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY), None))
    assert n >= 2000, n
