"""The ``incline`` generator: an exact plane through the start, in the ground truth and in MuJoCo."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
import pytest

from hopsim.config import load_scenario
from hopsim.errors import UserError
from hopsim.terrain import cache
from hopsim.terrain.config import InclineConfig, RockConfig, TerrainConfig
from hopsim.terrain.generators import TERRAIN_GENERATORS, build_terrain
from hopsim.terrain.groundtruth import ground_height, ground_normal, rock_top_height
from hopsim.terrain.mjcf import add_terrain_to_spec
from hopsim.terrain.types import Terrain

SMALL_TEX = 256
NO_ROCKS = RockConfig(density=0.0)


def incline_cfg(slope_deg: float, azimuth_deg: float, **kw: object) -> TerrainConfig:
    kw.setdefault("rocks", NO_ROCKS)
    return TerrainConfig(generator="incline", texture_px=SMALL_TEX,
                         incline=InclineConfig(slope_deg=slope_deg, azimuth_deg=azimuth_deg), **kw)


def plane(slope_deg: float, azimuth_deg: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    az = np.radians(azimuth_deg)
    return np.tan(np.radians(slope_deg)) * (x * np.cos(az) + y * np.sin(az))


def compile_world(t: Terrain) -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    spec.visual.quality.shadowsize = 0
    add_terrain_to_spec(spec, t, friction=0.9, solref=(-20000.0, -50.0))
    return spec.compile()


def test_registered_with_defaults() -> None:
    assert "incline" in TERRAIN_GENERATORS
    cfg = TerrainConfig()
    assert cfg.incline.slope_deg == 10.0 and cfg.incline.azimuth_deg == 0.0
    assert cfg.incline.add_roughness is False


@pytest.mark.parametrize("azimuth_deg", [0.0, 90.0, 215.0])
@pytest.mark.parametrize("slope_deg", [10.0, 30.0])
def test_ground_truth_height_and_normal_match_plane(slope_deg: float, azimuth_deg: float) -> None:
    t = build_terrain(incline_cfg(slope_deg, azimuth_deg), seed=3)
    half = t.size_m / 2
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-half + 0.5, half - 0.5, (2, 300))
    x, y = np.append(x, [0.0, 10.0, -20.0]), np.append(y, [0.0, -5.0, 25.0])
    assert np.max(np.abs(ground_height(t, x, y) - plane(slope_deg, azimuth_deg, x, y))) < 1e-9
    assert abs(float(ground_height(t, np.array(0.0), np.array(0.0)))) < 1e-12  # the start is at z = 0
    # the grid itself is the plane all the way to the border: no edge taper
    X, Y = np.meshgrid(t.coords, t.coords)
    assert np.max(np.abs(t.heights - plane(slope_deg, azimuth_deg, X, Y))) < 1e-9
    n = ground_normal(t, x, y, 0.25)
    tilt = np.degrees(np.arccos(np.clip(n[:, 2], -1.0, 1.0)))
    assert np.max(np.abs(tilt - slope_deg)) < 0.01
    downhill = np.degrees(np.arctan2(n[:, 1], n[:, 0]))
    err = (downhill - (azimuth_deg + 180.0) + 180.0) % 360.0 - 180.0
    assert np.max(np.abs(err)) < 0.01
    # uphill really is toward the azimuth
    az = np.radians(azimuth_deg)
    up = ground_height(t, np.array(5 * np.cos(az)), np.array(5 * np.sin(az)))
    assert float(up) == pytest.approx(5 * np.tan(np.radians(slope_deg)), abs=1e-9)


@pytest.mark.parametrize(("slope_deg", "azimuth_deg"), [(30.0, 45.0), (30.0, 215.0), (10.0, 90.0)])
def test_mujoco_surface_matches_plane(slope_deg: float, azimuth_deg: float) -> None:
    """mj_ray on the compiled world (60 m terrain, default rocks) hits the analytic plane within 1 mm."""
    t = build_terrain(incline_cfg(slope_deg, azimuth_deg, rocks=RockConfig()), seed=4)
    assert t.size_m == 60.0 and t.rocks
    m = compile_world(t)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    rng = np.random.default_rng(2)
    pts = np.vstack([rng.uniform(-29.5, 29.5, (400, 2)), [[0.0, 0.0], [29.9, 29.9], [-29.9, -29.9]]])
    pts = pts[~np.isfinite(rock_top_height(t, pts[:, 0], pts[:, 1]))]  # bare ground only
    assert len(pts) > 300
    z0 = float(t.heights.max()) + 5.0
    gid = np.zeros(1, np.int32)
    hit = np.empty(len(pts))
    for i, (x, y) in enumerate(pts):
        dist = mujoco.mj_ray(m, d, np.array([x, y, z0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, gid)
        assert dist >= 0 and gid[0] == 0  # the terrain geom
        hit[i] = z0 - dist
    assert np.max(np.abs(hit - plane(slope_deg, azimuth_deg, pts[:, 0], pts[:, 1]))) < 1e-3


def test_sphere_contact_normal_is_plane_normal() -> None:
    """MuJoCo's hfield collision sees the plane too: a sphere touching it gets the plane's normal."""
    slope, az_deg = 20.0, 215.0
    t = build_terrain(incline_cfg(slope, az_deg), seed=0)
    spec = mujoco.MjSpec()
    add_terrain_to_spec(spec, t, friction=0.9, solref=(0.02, 1.0))
    az = np.radians(az_deg)
    exact = np.array([-np.tan(np.radians(slope)) * np.cos(az), -np.tan(np.radians(slope)) * np.sin(az), 1.0])
    exact /= np.linalg.norm(exact)
    x, y, r = 3.0, -2.0, 0.1
    centre = np.array([x, y, float(plane(slope, az_deg, np.array(x), np.array(y)))]) + (r - 0.002) * exact
    body = spec.worldbody.add_body(pos=centre.tolist())
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0], mass=1.0)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert d.ncon >= 1
    for c in d.contact[: d.ncon]:
        normal = c.frame[:3] if c.geom[0] == 0 else -c.frame[:3]  # from the terrain toward the sphere
        assert np.degrees(np.arccos(np.clip(normal @ exact, -1, 1))) < 0.5
        assert c.dist == pytest.approx(-0.002, abs=2e-4)


def test_slope_zero_is_flat() -> None:
    for az in (0.0, 215.0):
        t = build_terrain(incline_cfg(0.0, az), seed=1)
        assert np.all(t.heights == 0.0)


def test_exact_plane_by_default_roughness_only_on_request() -> None:
    base = incline_cfg(10.0, 0.0, roughness_m=0.05)
    a, b = build_terrain(base, 1), build_terrain(base, 2)
    assert np.array_equal(a.heights, b.heights)  # terrain.roughness_m alone does not roughen the plane
    rough = base.model_copy(update={"incline": InclineConfig(slope_deg=10.0, add_roughness=True)})
    r1, r2 = build_terrain(rough, 1), build_terrain(rough, 2)
    X, Y = np.meshgrid(r1.coords, r1.coords)
    dev = r1.heights - plane(10.0, 0.0, X, Y)
    assert 0.2 * base.roughness_m < float(np.std(dev)) < 5 * base.roughness_m
    assert not np.array_equal(r1.heights, r2.heights)  # roughness is seeded
    assert r1.cache_key != a.cache_key


def test_cache_key_includes_incline_section() -> None:
    k10 = cache.cache_key(incline_cfg(10.0, 0.0), 0)
    assert k10 == cache.cache_key(incline_cfg(10.0, 0.0), 0)
    assert k10 != cache.cache_key(incline_cfg(12.0, 0.0), 0)
    assert k10 != cache.cache_key(incline_cfg(10.0, 90.0), 0)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("terrain.incline.slope_deg=60", "terrain.incline.slope_deg: must be < 60"),
        ("terrain.incline.slope_deg=-1", "terrain.incline.slope_deg: must be >= 0"),
        ("terrain.incline.azimuth_deg=.inf", "terrain.incline.azimuth_deg: "),
        ("terrain.incline.tilt=3", "terrain.incline.tilt: unknown key"),
    ],
)
def test_bad_incline_values_name_the_field(override: str, message: str) -> None:
    with pytest.raises(UserError, match=message.replace(".", r"\.")):
        load_scenario("flat-rocky", ["terrain.generator=incline", override])


def test_scenario_override_selects_incline() -> None:
    cfg = load_scenario("flat-rocky", ["terrain.generator=incline", "terrain.incline.slope_deg=15",
                                       "terrain.incline.azimuth_deg=90"])
    assert cfg.terrain.generator == "incline"
    assert cfg.terrain.incline == InclineConfig(slope_deg=15.0, azimuth_deg=90.0)
