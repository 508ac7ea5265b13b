"""Climbing terrains: worlds where the goal can only be reached by gaining or losing elevation.

Each keeps the start (0, 0) on level ground at z = 0 and puts a level at another height between the
start and the goal, joined by ground steeper than α (risers, flanks) or by benched walls, so a planner
that insists on one ground plane cannot get there (the paper's Sec. III claim). Registered into the
same ``TERRAIN_GENERATORS`` registry (imported at the end of ``generators``).
"""

from __future__ import annotations

import numpy as np

from hopsim.terrain.config import TerrainConfig
from hopsim.terrain.noise import smoothstep
from hopsim.terrain.relief import TERRAIN_GENERATORS
from hopsim.terrain.relief import edge_weight as _edge_weight
from hopsim.terrain.relief import roughness as _roughness
from hopsim.terrain.relief import smooth as _smooth


def mesa_outline(cfg: TerrainConfig, rng: np.random.Generator, phi: np.ndarray) -> np.ndarray:
    """Radius of the mesa's top edge at polar angle ``phi`` about its centre: harmonics 2-4, peak |dev| = wobble."""
    p = cfg.mesa
    amp = rng.uniform(0.5, 1.0, 3)
    phase = rng.uniform(0.0, 2 * np.pi, 3)
    probe = np.linspace(0.0, 2 * np.pi, 721)

    def dev(a: np.ndarray) -> np.ndarray:
        return sum(amp[i] * np.cos((i + 2) * a + phase[i]) for i in range(3))

    peak = float(np.max(np.abs(dev(probe))))
    return p.top_radius_m + p.outline_wobble_m * dev(phi) / peak


@TERRAIN_GENERATORS.register("mesa")
def mesa(cfg: TerrainConfig, rng: np.random.Generator, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """A level plain with one flat-topped mesa (``terrain.mesa``): flanks at flank_slope_deg, top at height_m."""
    p = cfg.mesa
    dx, dy = X - p.center_x_m, Y - p.center_y_m
    edge = mesa_outline(cfg, rng, np.arctan2(dy, dx))
    h = np.clip(p.height_m - np.tan(np.radians(p.flank_slope_deg)) * (np.hypot(dx, dy) - edge), 0.0, p.height_m)
    return _smooth(cfg, h * _edge_weight(cfg, X, Y), 0.25) + _roughness(cfg, rng, X, Y)


def crater_riser_slope_deg(cfg: TerrainConfig, phi: np.ndarray) -> np.ndarray:
    """Riser slope at azimuth ``phi`` (rad, about the crater centre = the start): gentle in one sector."""
    p = cfg.terraced_crater
    off = np.degrees(np.abs(np.angle(np.exp(1j * (phi - np.radians(p.gentle_azimuth_deg))))))
    w = smoothstep(p.gentle_half_width_deg, p.gentle_half_width_deg + 20.0, off)
    return (1.0 - w) * p.gentle_slope_deg + w * p.steep_slope_deg


def crater_risers(cfg: TerrainConfig) -> tuple[float, np.ndarray]:
    """Riser height and riser centre radii: the climb floor -> crest in equal steps, evenly spaced."""
    p = cfg.terraced_crater
    n = p.bench_count + 1
    pitch = (p.rim_radius_m - p.floor_radius_m) / n
    return (p.depth_m + p.rim_height_m) / n, p.floor_radius_m + (np.arange(n) + 0.5) * pitch


@TERRAIN_GENERATORS.register("terraced_crater")
def terraced_crater(cfg: TerrainConfig, rng: np.random.Generator, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """The start on a crater floor (z = 0), the wall slumped into benches, a raised rim, the plain outside."""
    p = cfg.terraced_crater
    r = np.hypot(X, Y)
    step, centres = crater_risers(cfg)
    run = step / np.tan(np.radians(crater_riser_slope_deg(cfg, np.arctan2(Y, X))))
    inside = sum(step * np.clip((r - c) / run + 0.5, 0.0, 1.0) for c in centres)
    outside = p.depth_m + p.rim_height_m * (p.rim_radius_m / np.maximum(r, p.rim_radius_m)) ** 3
    h = np.where(r <= p.rim_radius_m, inside, outside)
    return _smooth(cfg, h * _edge_weight(cfg, X, Y), 0.25) + _roughness(cfg, rng, X, Y)


def terrace_risers(cfg: TerrainConfig) -> tuple[np.ndarray, float]:
    """x where each riser starts, and the risers' horizontal run."""
    p = cfg.terraces
    run = p.riser_height_m / np.tan(np.radians(p.riser_slope_deg))
    return p.first_riser_x_m + np.arange(p.riser_count) * (run + p.bench_width_m), float(run)


@TERRAIN_GENERATORS.register("terraces")
def terraces(cfg: TerrainConfig, rng: np.random.Generator, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """A hillside of level benches rising toward +x (``terrain.terraces``), the start on the plain below."""
    p = cfg.terraces
    starts, run = terrace_risers(cfg)
    h = sum(p.riser_height_m * np.clip((X - x0) / run, 0.0, 1.0) for x0 in starts)
    return _smooth(cfg, h * _edge_weight(cfg, X, Y), 0.2) + _roughness(cfg, rng, X, Y)
