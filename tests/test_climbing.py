"""The climbing scenarios (mesa-goal, crater-exit, terraced-hill) match their YAML feasibility arguments.

Checked on the ground truth of the generated world (seeds 0 and 1): level ground at the start, the
promised heights, flank/riser slopes above α, wall slopes below α where promised, landing areas at
least as wide as promised, and the goal at the other level.
"""

from __future__ import annotations

import numpy as np
import pytest

from hopsim.config import ScenarioConfig, load_scenario
from hopsim.terrain.climbing import crater_risers, mesa_outline, terrace_risers
from hopsim.terrain.generators import build_terrain
from hopsim.terrain.groundtruth import ground_height, ground_normal
from hopsim.terrain.noise import STREAM_HEIGHTS, stream
from hopsim.terrain.types import Terrain

SEEDS = (0, 1)
FOOT_M = 0.25  # footprint the slopes are judged on (the shell's diameter)
LEVEL_DEG = 10.0  # level ground with the scenarios' 3 cm roughness stays under this
H_TOL_M = 0.12  # roughness and the 0.2-0.25 m smoothing of the creases


def world(name: str, seed: int) -> tuple[ScenarioConfig, Terrain]:
    cfg = load_scenario(name, ["terrain.texture_px=256"])
    return cfg, build_terrain(cfg.terrain, seed)


def height(t: Terrain, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return ground_height(t, np.asarray(x, float), np.asarray(y, float))


def slope_deg(t: Terrain, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    n = ground_normal(t, np.asarray(x, float), np.asarray(y, float), FOOT_M)
    return np.degrees(np.arccos(np.clip(n[..., 2], -1.0, 1.0)))


def disc(cx: float, cy: float, radius: float, step: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    g = np.arange(-radius, radius + 1e-9, step)
    X, Y = np.meshgrid(g, g)
    keep = np.hypot(X, Y) <= radius
    return cx + X[keep], cy + Y[keep]


def assert_level_start(cfg: ScenarioConfig, t: Terrain) -> None:
    x, y = disc(0.0, 0.0, 1.0)
    assert np.all(np.abs(height(t, x, y)) < 0.1)
    assert np.max(slope_deg(t, x, y)) < LEVEL_DEG


@pytest.mark.parametrize("seed", SEEDS)
def test_mesa_goal(seed: int) -> None:
    cfg, t = world("mesa-goal", seed)
    p, alpha = cfg.terrain.mesa, cfg.planner.max_slope_deg
    assert_level_start(cfg, t)
    # high enough that a 0.1 m plane test rejects it, low enough to be seen from a d_max hop's apex
    assert 5 * cfg.planner.protrusion.threshold_m <= p.height_m <= cfg.planner.d_max_m / 4
    goal = np.array([cfg.goal.x_m, cfg.goal.y_m])
    assert 15.0 <= np.hypot(*goal) <= 25.0
    # the top: level at height_m over the whole inscribed disc, which is several metres wide
    inner = p.top_radius_m - p.outline_wobble_m - 0.5
    assert 2 * inner >= 7.0
    x, y = disc(p.center_x_m, p.center_y_m, inner)
    assert np.all(np.abs(height(t, x, y) - p.height_m) < H_TOL_M)
    assert np.percentile(slope_deg(t, x, y), 95) < LEVEL_DEG
    # every point within goal radius + 1 m of the goal is on top: it cannot be touched from the plain
    x, y = disc(*goal, cfg.goal.radius_m + 1.0)
    assert np.all(height(t, x, y) > 0.8 * p.height_m)
    # flanks steeper than α all round, down to the plain
    edge = mesa_outline(cfg.terrain, stream(seed, STREAM_HEIGHTS), np.radians(np.arange(0, 360, 15)))
    for phi, r_edge in zip(np.radians(np.arange(0, 360, 15)), edge, strict=True):
        r = np.linspace(r_edge - 0.5, r_edge + p.height_m / np.tan(np.radians(alpha)), 60)
        x, y = p.center_x_m + r * np.cos(phi), p.center_y_m + r * np.sin(phi)
        assert np.max(slope_deg(t, x, y)) > alpha + 5
        assert height(t, x[-1], y[-1]) < 0.15


@pytest.mark.parametrize("seed", SEEDS)
def test_crater_exit(seed: int) -> None:
    cfg, t = world("crater-exit", seed)
    p, alpha = cfg.terrain.terraced_crater, cfg.planner.max_slope_deg
    assert_level_start(cfg, t)
    assert 20.0 <= 2 * p.rim_radius_m <= 30.0
    step, centres = crater_risers(cfg.terrain)
    assert cfg.planner.protrusion.threshold_m * 3 < step <= 1.0
    steep_run = step / np.tan(np.radians(p.steep_slope_deg))
    gentle_run = step / np.tan(np.radians(p.gentle_slope_deg))
    # level floor around the start, wide enough for the blind bootstrap hop (and its bounce) to land on it
    floor = centres[0] - gentle_run / 2 - 0.4
    x, y = disc(0.0, 0.0, floor)
    assert np.all(np.abs(height(t, x, y)) < H_TOL_M)
    assert np.percentile(slope_deg(t, x, y), 95) < LEVEL_DEG
    assert cfg.bootstrap_distance_m + 1.0 <= floor
    # the benches between steep risers are wide enough for the ellipse and the bounce
    pitch = centres[1] - centres[0] if len(centres) > 1 else p.rim_radius_m - p.floor_radius_m
    assert pitch - steep_run >= 3.5
    phis = np.radians(np.arange(0, 360, 10))
    for phi in phis:
        c, s = np.cos(phi), np.sin(phi)
        # the rim crest is depth + rim height above the floor; the plain outside is at depth
        assert height(t, p.rim_radius_m * c, p.rim_radius_m * s) == pytest.approx(p.depth_m + p.rim_height_m,
                                                                                   abs=H_TOL_M + 0.05)
        # a bench between each pair of risers, at its step
        off = abs(np.degrees(np.angle(np.exp(1j * (phi - np.radians(p.gentle_azimuth_deg))))))
        steep = off >= p.gentle_half_width_deg + 20
        for k in range(1, len(centres)):
            r = 0.5 * (centres[k - 1] + centres[k])
            assert height(t, r * c, r * s) == pytest.approx(k * step, abs=H_TOL_M)
            if steep:  # level across the bench's promised width
                r = np.linspace(centres[k - 1] + steep_run / 2 + 0.4, centres[k] - steep_run / 2 - 0.4, 12)
                assert np.all(np.abs(height(t, r * c, r * s) - k * step) < H_TOL_M)
        r = np.linspace(p.floor_radius_m, p.rim_radius_m, 120)
        wall = slope_deg(t, r * c, r * s)
        if off <= p.gentle_half_width_deg:  # the gentle sector: safe all the way up (a little under α)
            assert np.percentile(wall, 95) < alpha
        elif steep:  # elsewhere the risers are steeper than α
            assert np.max(wall) > alpha + 5
    # outside, the rim's ejecta apron decays as (R/r)^3 to the plain at depth
    r = np.linspace(p.rim_radius_m + 2.0, 24.0, 20)
    apron = p.depth_m + p.rim_height_m * (p.rim_radius_m / r) ** 3
    assert np.all(np.abs(height(t, r, 0 * r) - apron) < H_TOL_M)
    assert np.max(slope_deg(t, r, 0 * r)) < LEVEL_DEG
    # the goal lies outside the rim, on that plain
    goal = np.array([cfg.goal.x_m, cfg.goal.y_m])
    assert np.hypot(*goal) >= p.rim_radius_m + cfg.goal.radius_m + 2.0
    assert height(t, *goal) == pytest.approx(p.depth_m, abs=0.15)


@pytest.mark.parametrize("seed", SEEDS)
def test_terraced_hill(seed: int) -> None:
    cfg, t = world("terraced-hill", seed)
    p, alpha = cfg.terrain.terraces, cfg.planner.max_slope_deg
    assert_level_start(cfg, t)
    # risers: seen over from a hop's apex (<= 0.6 m), rejected by the 0.1 m plane test, several metres in all
    assert 3 * cfg.planner.protrusion.threshold_m < p.riser_height_m <= 0.6
    assert p.riser_count * p.riser_height_m >= 2.0
    assert p.bench_width_m >= 4.0  # ellipse (≤ 1 m semi-axis) both sides plus a bounce
    starts, run = terrace_risers(cfg.terrain)
    ys = np.arange(-10.0, 10.01, 0.5)
    for k, x0 in enumerate(starts):
        # the riser is steeper than α over its whole length in y
        x = np.linspace(x0 - 0.3, x0 + run + 0.3, 40)
        X, Y = np.meshgrid(x, ys)
        assert np.all(np.max(slope_deg(t, X, Y), axis=1) > alpha + 5)
        # the bench above it: level at (k + 1)·height over bench_width_m less 0.4 m of rounded crease each side
        end = starts[k + 1] if k + 1 < len(starts) else x0 + run + p.bench_width_m
        x = np.arange(x0 + run + 0.4, end - 0.4 + 1e-9, 0.25)
        X, Y = np.meshgrid(x, ys)
        assert np.all(np.abs(height(t, X, Y) - (k + 1) * p.riser_height_m) < H_TOL_M)
        assert np.percentile(slope_deg(t, X, Y), 95) < LEVEL_DEG
    # the goal is on the top bench, beyond the reach of anything below it
    top = p.riser_count * p.riser_height_m
    x, y = disc(cfg.goal.x_m, cfg.goal.y_m, cfg.goal.radius_m)
    assert np.all(np.abs(height(t, x, y) - top) < H_TOL_M)
    assert cfg.goal.x_m - cfg.goal.radius_m >= starts[-1] + run  # the goal circle is past the last riser
