"""Registered terrain generators and the cached ``generate_terrain`` entry point.

A generator maps (config, height stream, X, Y) to the height grid; rocks and the albedo texture are
added the same way for every generator, each from its own random stream. Every shipped scene keeps
the start (0, 0) on level ground and its interesting relief inside ±25 m, tapering toward the edges;
the exceptions are ``incline``, an untapered plane whose slope passes through the start at z = 0,
and ``dem``, a real elevation grid re-referenced to z = 0 at the start. The climbing scenes
(``mesa``, ``terraced_crater``, ``terraces``) are in ``hopsim.terrain.climbing``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hopsim.terrain import cache
from hopsim.terrain import dem as demgrid
from hopsim.terrain.config import TerrainConfig
from hopsim.terrain.groundtruth import hfield_height
from hopsim.terrain.noise import (
    STREAM_HEIGHTS,
    STREAM_ROCKS,
    STREAM_TEXTURE,
    ValueNoise,
    stream,
)
from hopsim.terrain.relief import TERRAIN_GENERATORS
from hopsim.terrain.relief import edge_weight as _edge_weight
from hopsim.terrain.relief import roughness as _roughness
from hopsim.terrain.relief import smooth as _smooth
from hopsim.terrain.rocks import make_rocks
from hopsim.terrain.texture import ground_texture
from hopsim.terrain.types import Terrain


def _hills(cfg: TerrainConfig, rng: np.random.Generator, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Rolling hills (peak |h| = ``hill_height_m``), phase chosen so the start is the flattest of 16."""
    lam = cfg.hill_wavelength_m
    base = ValueNoise(rng, lam / 2, cfg.size_m, pad_m=lam)
    detail = ValueNoise(rng, lam / 4, cfg.size_m, pad_m=lam)
    shifts = rng.uniform(-lam, lam, (16, 2))
    probe = np.array([[0.0, 0.0], [0.5, 0.0], [-0.5, 0.0], [0.0, 0.5], [0.0, -0.5]])

    def field(x: np.ndarray, y: np.ndarray, sh: tuple[float, float]) -> np.ndarray:
        return base(x, y, sh) + 0.35 * detail(x, y, sh)

    def start_slope(sh: np.ndarray) -> float:
        z = field(probe[:, 0], probe[:, 1], (float(sh[0]), float(sh[1])))
        return float(np.hypot(z[1] - z[2], z[3] - z[4]))

    best = min(range(len(shifts)), key=lambda k: start_slope(shifts[k]))
    h = field(X, Y, (float(shifts[best, 0]), float(shifts[best, 1])))
    h = h * _edge_weight(cfg, X, Y)
    peak = float(np.max(np.abs(h)))
    return cfg.hill_height_m * h / peak if peak > 0 else h


@TERRAIN_GENERATORS.register("flat")
def flat(cfg: TerrainConfig, rng: np.random.Generator, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Exactly level ground at z = 0 (hills and roughness ignored) plus rocks: for calibration."""
    return np.zeros_like(X)


@TERRAIN_GENERATORS.register("flat_rocky")
def flat_rocky(cfg: TerrainConfig, rng: np.random.Generator, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Level ground with fractal roughness only; pair with a dense rock field (protrusion planner)."""
    return _roughness(cfg, rng, X, Y)


@TERRAIN_GENERATORS.register("incline")
def incline(cfg: TerrainConfig, rng: np.random.Generator, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """A uniform slope for launches from inclined ground: the plane of ``terrain.incline``.

    z = tan(slope_deg)·(x·cos(azimuth_deg) + y·sin(azimuth_deg)), rising toward ``azimuth_deg``
    (counter-clockwise from +x), so the start (0, 0) is at z = 0 and the upward normal is tilted by
    slope_deg toward the downhill direction azimuth_deg + 180°. The plane is deliberately not edge-
    tapered (a taper would bend it inside the working area); it stays finite because the grid is
    bounded: its height span is size_m·tan(slope)·(|cos az| + |sin az|) (≤ 49 m for 30° on 60 m),
    which the hfield stores exactly up to float32 rounding of its normalised data (~1e-5 m even at
    the 60° limit). MuJoCo's triangulated hfield reproduces a plane exactly between grid nodes.
    Hills and ``terrain.roughness_m`` are ignored (an exact plane, identical for every seed) unless
    ``terrain.incline.add_roughness`` is set, which adds the usual fractal roughness (seeded).
    Rocks come from ``terrain.rocks`` as for every generator.
    """
    p = cfg.incline
    grade = np.tan(np.radians(p.slope_deg))
    az = np.radians(p.azimuth_deg)
    h = grade * (X * np.cos(az) + Y * np.sin(az))
    if p.add_roughness:
        h = h + _roughness(cfg, rng, X, Y)
    return h


@TERRAIN_GENERATORS.register("rolling")
def rolling(cfg: TerrainConfig, rng: np.random.Generator, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Rolling hills of ``hill_height_m`` amplitude and ``hill_wavelength_m`` scale, plus roughness."""
    return _hills(cfg, rng, X, Y) + _roughness(cfg, rng, X, Y)


@TERRAIN_GENERATORS.register("valley_plateau")
def valley_plateau(cfg: TerrainConfig, rng: np.random.Generator, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """The paper's Figs. 3/15: flat valley floor, a steep-flanked plateau ahead, walls sideways.

    The mesa is the min of planar ramps (front, two sides, back) clipped to [0, H]: a wedge-shaped
    top at height H starting at x = edge_x_m, flanks at flank_slope_deg (> α), and a gentle ramp
    beyond the top that leads down toward the goal.
    """
    p = cfg.plateau
    H, e = p.height_m, p.edge_x_m
    steep = np.tan(np.radians(p.flank_slope_deg))
    spread = np.radians(p.spread_deg)
    front = H - steep * (e - X)
    side_dist = (np.abs(Y) - p.half_width_m) * np.cos(spread) - (X - e) * np.sin(spread)
    side = H - steep * side_dist
    back = H - np.tan(np.radians(p.back_slope_deg)) * (X - (e + p.length_m))
    mesa = np.clip(np.minimum(np.minimum(front, side), np.minimum(back, H)), 0.0, H)
    wall = np.clip((np.abs(Y) - p.valley_half_width_m) * np.tan(np.radians(p.wall_slope_deg)), 0.0, p.wall_height_m)
    relief = np.maximum(mesa, wall) * _edge_weight(cfg, X, Y)
    return _smooth(cfg, relief, 0.25) + _roughness(cfg, rng, X, Y)


def crater_layout(cfg: TerrainConfig, rng: np.random.Generator) -> np.ndarray:
    """(k, 3) crater centre x, y and radius: half in the corridor toward +x, the rest anywhere.

    Candidates are drawn in one fixed-size batch (deterministic); rims keep ``start_clearance_m``
    from the start and craters overlap at most a little.
    """
    c = cfg.craters
    n_cand = max(1, 30 * c.count)
    radius = rng.uniform(c.min_diameter_m, max(c.max_diameter_m, c.min_diameter_m), n_cand) / 2
    anywhere = rng.uniform(-c.spread_m, c.spread_m, (n_cand, 2))
    corridor = np.stack([rng.uniform(3.0, c.spread_m, n_cand), rng.uniform(-6.0, 6.0, n_cand)], axis=1)
    want_corridor = (c.count + 1) // 2
    placed: list[tuple[float, float, float]] = []
    for k in range(n_cand):
        if len(placed) >= c.count:
            break
        x, y = corridor[k] if len(placed) < want_corridor else anywhere[k]
        r = float(radius[k])
        if np.hypot(x, y) < 1.3 * r + c.start_clearance_m:
            continue
        if any(np.hypot(x - px, y - py) < 0.8 * (r + pr) for px, py, pr in placed):
            continue
        placed.append((float(x), float(y), r))
    return np.asarray(placed, dtype=np.float64).reshape(-1, 3)


def crater_profile(rr: np.ndarray, depth: float, rim: float) -> np.ndarray:
    """Height of a crater at normalised radius r/R: parabolic bowl inside, rim decaying as (R/r)^3."""
    inside = (depth + rim) * rr**2 - depth
    outside = rim / np.maximum(rr, 1.0) ** 3
    return np.where(rr < 1.0, inside, outside)


@TERRAIN_GENERATORS.register("crater_field")
def crater_field(cfg: TerrainConfig, rng: np.random.Generator, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Craters (raised rims, bowl floors) on gentle hills (``hill_height_m``) with roughness."""
    c = cfg.craters
    craters = crater_layout(cfg, rng)
    h = np.zeros_like(X)
    for cx, cy, r in craters:
        d = 2 * r
        h += crater_profile(np.hypot(X - cx, Y - cy) / r, c.depth_ratio * d, c.rim_ratio * d)
    h = _smooth(cfg, h * _edge_weight(cfg, X, Y), 0.2)
    return h + _hills(cfg, rng, X, Y) + _roughness(cfg, rng, X, Y)


@TERRAIN_GENERATORS.register("dem")
def dem(cfg: TerrainConfig, rng: np.random.Generator, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """A real elevation grid (``terrain.dem``) for the large-scale shape, fractal roughness on top.

    The terrain square is cut from the grid around (center_x_m, center_y_m), which becomes the world
    origin at z = 0 (the start of every shipped scene); heights are the grid's cubic spline (after
    smoothing quantised grids by ``smooth_sigma_cells``), times ``vertical_exaggeration``. Nothing
    is edge-tapered: real relief runs to the border. ``terrain.roughness_m`` (seeded) supplies the
    sub-cell detail the grid cannot resolve; choose ``roughness_wavelength_m`` near the grid's
    cell size. A grid too small for ``terrain.size_m`` is refused with a one-line error.
    """
    p = cfg.dem
    path = demgrid.resolve_grid_path(p.path)
    grid = demgrid.load_prepared_grid(path, p.smooth_sigma_cells)
    gx0, gy0 = grid.center_m
    cx = gx0 if p.center_x_m is None else p.center_x_m
    cy = gy0 if p.center_y_m is None else p.center_y_m
    demgrid.check_coverage(grid, (cx, cy), cfg.size_m, "terrain.dem.path")
    z = demgrid.sample(path, cx + X, cy + Y, p.smooth_sigma_cells)
    z0 = float(demgrid.sample(path, np.array(cx), np.array(cy), p.smooth_sigma_cells))
    return p.vertical_exaggeration * (z - z0) + _roughness(cfg, rng, X, Y)


# What a terrain carries when nothing will see its albedo (depth-only rendering): physics and depth
# never read the texture, and building the 4096² one was ~1.4 s of every oracle batch mission.
PLACEHOLDER_TEXTURE = np.full((4, 4, 3), 128, np.uint8)


def _texture(cfg: TerrainConfig, seed: int, heights: np.ndarray, with_texture: bool) -> np.ndarray:
    if not with_texture:
        return PLACEHOLDER_TEXTURE
    return ground_texture(heights, cfg.size_m, cfg.texture_px, cfg.texture_contrast, stream(seed, STREAM_TEXTURE))


def build_terrain(cfg: TerrainConfig, seed: int, *, with_texture: bool = True) -> Terrain:
    """Generate a terrain from scratch (no cache); ``with_texture`` False: a placeholder albedo."""
    gen = TERRAIN_GENERATORS.get(cfg.generator)
    xs = np.linspace(-cfg.size_m / 2, cfg.size_m / 2, cfg.resolution)
    X, Y = np.meshgrid(xs, xs)
    heights = np.ascontiguousarray(gen(cfg, stream(seed, STREAM_HEIGHTS), X, Y), dtype=np.float64)

    def ground(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return hfield_height(heights, cfg.size_m, x, y)

    rocks = make_rocks(cfg.rocks, cfg.size_m, stream(seed, STREAM_ROCKS), ground)
    texture = _texture(cfg, seed, heights, with_texture)
    return Terrain(
        heights=heights, size_m=cfg.size_m, texture=texture, rocks=rocks, seed=int(seed),
        cache_key=cache.cache_key(cfg, seed),
    )


def generate_terrain(cfg: TerrainConfig, seed: int, *, use_cache: bool = True, with_texture: bool = True) -> Terrain:
    """The terrain for (generator, parameters, seed), loaded from the disk cache when present.

    ``with_texture`` False gives a placeholder albedo: for depth-only rendering (oracle, no artefacts)."""
    TERRAIN_GENERATORS.get(cfg.generator)  # unknown names fail before touching the cache
    if use_cache:
        hit = cache.load(cache.cache_key(cfg, seed))
        if hit is not None:
            # The texture is not cached (~50 MB per seed would fill the disk in a batch); it is a
            # deterministic function of the heights and the seed, so rebuild it (~1 s).
            return dataclasses.replace(hit, texture=_texture(cfg, seed, hit.heights, with_texture))
    terrain = build_terrain(cfg, seed, with_texture=with_texture)
    if use_cache:
        cache.store(terrain)
    return terrain


# The climbing generators live in their own module (size); importing it registers them here.
from hopsim.terrain import climbing  # noqa: E402, F401
