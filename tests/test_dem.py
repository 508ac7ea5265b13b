"""Real terrain: DEM import (.npy, PNG, GeoTIFF), orientation, holes, info, the dem generator, CLI errors."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import tifffile

from hopsim.cli import main
from hopsim.config import load_scenario
from hopsim.errors import UserError
from hopsim.paths import data_dir
from hopsim.terrain.config import TerrainConfig
from hopsim.terrain.dem import load_grid, resolve_grid_path, sample
from hopsim.terrain.demio import import_raster
from hopsim.terrain.generators import build_terrain

ROWS, COLS, CELL = 30, 40, 2.0


def asymmetric() -> np.ndarray:
    """A ramp falling with row (row 0 highest) plus a bump in the north-east corner (row 0, last col)."""
    r, c = np.mgrid[0:ROWS, 0:COLS].astype(np.float64)
    return 100.0 + 0.5 * (ROWS - 1 - r) + 5.0 * np.exp(-((r - 3) ** 2 + (c - (COLS - 4)) ** 2) / 8.0)


def _import(tmp_path: Path, src: Path, *extra: str) -> Path:
    out = tmp_path / f"{src.stem}.npz"
    assert main(["terrain", "import", str(src), "--out", str(out), *extra]) == 0
    return out


def _info(target: str, capsys: pytest.CaptureFixture[str]) -> dict:
    capsys.readouterr()
    assert main(["terrain", "info", target]) == 0
    return json.loads(capsys.readouterr().out)


def _err(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    capsys.readouterr()
    assert main(list(argv)) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("hopsim: error: ") and "\n" not in err
    return err


def test_npy_round_trip_cell_and_orientation(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    h = asymmetric().astype(np.float32)
    src = tmp_path / "ramp.npy"
    np.save(src, h)
    grid = load_grid(_import(tmp_path, src, "--cell-m", str(CELL), "--z-offset", "-100"))
    assert grid.cell_m == CELL and grid.heights.shape == (ROWS, COLS)
    assert np.max(np.abs(grid.heights - (h - 100))) < 1e-5
    assert grid.extent_m == ((COLS - 1) * CELL, (ROWS - 1) * CELL) and grid.z_offset_m == -100
    # orientation: +y runs toward row 0 (north, the high end of the ramp), +x along columns (bump east)
    path = tmp_path / "ramp.npz"
    x0, y0 = grid.origin_m
    north = sample(path, np.array(x0 + 1.0), np.array(y0 + grid.extent_m[1] - 1.0))
    south = sample(path, np.array(x0 + 1.0), np.array(y0 + 1.0))
    assert north > south + 10
    ne = sample(path, np.array(x0 + (COLS - 4) * CELL), np.array(y0 + (ROWS - 1 - 3) * CELL))
    nw = sample(path, np.array(x0 + 3 * CELL), np.array(y0 + (ROWS - 1 - 3) * CELL))
    assert ne - nw == pytest.approx(5.0, abs=0.05)
    # every grid point back exactly (cubic spline interpolates)
    j, i = np.meshgrid(np.arange(COLS), np.arange(ROWS))
    back = sample(path, x0 + j * CELL, y0 + (ROWS - 1 - i) * CELL)
    assert np.max(np.abs(back - grid.heights)) < 1e-4


def test_crop_keeps_the_source_frame(tmp_path: Path) -> None:
    src = tmp_path / "ramp.npy"
    np.save(src, asymmetric())
    grid, _ = import_raster(src, cell_m=CELL, crop="2:20,5:30")
    assert grid.heights.shape == (18, 25)
    assert grid.origin_m == (5 * CELL, (ROWS - 20) * CELL)
    full, _ = import_raster(src, cell_m=CELL)
    assert np.array_equal(grid.heights, full.heights[2:20, 5:30])


def test_info_reports_ramp_slope(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    slope = 12.0
    _, c = np.mgrid[0:50, 0:60]
    src = tmp_path / "slope.npy"
    np.save(src, (np.tan(np.radians(slope)) * CELL * c).astype(np.float32))
    info = _info(str(_import(tmp_path, src, "--cell-m", str(CELL))), capsys)
    assert (info["rows"], info["cols"], info["cell_m"]) == (50, 60, CELL)
    assert info["extent_m"] == [59 * CELL, 49 * CELL]
    assert abs(info["slope_deg_p50"] - slope) < 0.5 and abs(info["slope_deg_p90"] - slope) < 0.5
    assert info["z_min_m"] == pytest.approx(0.0)
    assert info["z_max_m"] == pytest.approx(59 * CELL * np.tan(np.radians(slope)), rel=1e-4)


def test_png_round_trip_within_one_grey_step(tmp_path: Path) -> None:
    h = asymmetric() - 100
    for dtype, step in ((np.uint8, 0.1), (np.uint16, 0.001)):
        src = tmp_path / f"grey{np.dtype(dtype).itemsize}.png"
        cv2.imwrite(str(src), np.round(h / step).astype(dtype))
        grid = load_grid(_import(tmp_path, src, "--cell-m", str(CELL), "--z-scale", str(step)))
        assert np.max(np.abs(grid.heights - h)) <= step / 2 + 1e-6
        assert grid.z_step_m == pytest.approx(step)
        assert grid.heights[0, -4] > grid.heights[0, 3]  # bump stays north-east


def test_geotiff_cell_size_from_pixel_scale(tmp_path: Path) -> None:
    h = asymmetric().astype(np.float32)
    src = tmp_path / "dem.tif"
    tifffile.imwrite(src, h, extratags=[(33550, 12, 3, (CELL, CELL, 0.0), False)])
    grid = load_grid(_import(tmp_path, src))  # no --cell-m: read from ModelPixelScaleTag
    assert grid.cell_m == CELL and np.max(np.abs(grid.heights - h)) < 1e-5
    plain = tmp_path / "plain.tif"
    tifffile.imwrite(plain, h)
    with pytest.raises(UserError, match="--cell-m is required"):
        import_raster(plain, cell_m=None)


def test_small_holes_filled_large_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    h = asymmetric()
    h[10:12, 10:12] = np.nan  # 4 cells: filled
    src = tmp_path / "holes.npy"
    np.save(src, h)
    grid = load_grid(_import(tmp_path, src, "--cell-m", str(CELL)))
    assert np.all(np.isfinite(grid.heights))
    assert np.max(np.abs(grid.heights[10:12, 10:12] - asymmetric()[10:12, 10:12])) < 0.3  # smooth fill on a ramp
    h[15:25, 20:30] = np.nan  # 100 cells: refused
    np.save(src, h)
    err = _err(capsys, "terrain", "import", str(src), "--cell-m", "2", "--out", str(tmp_path / "x.npz"))
    assert "no-data hole of 100 cells" in err and "--crop" in err
    # ... unless cropped away
    grid, filled = import_raster(src, cell_m=CELL, crop="0:14,:")
    assert filled == 4 and np.all(np.isfinite(grid.heights))


def test_cli_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = str(tmp_path / "x.npz")
    assert "no such file" in _err(capsys, "terrain", "import", str(tmp_path / "missing.npy"), "--cell-m", "1",
                                  "--out", out)
    text = tmp_path / "words.npy"
    text.write_text("not numbers at all\n")
    assert "not a readable .npy" in _err(capsys, "terrain", "import", str(text), "--cell-m", "1", "--out", out)
    np.save(tmp_path / "strings.npy", np.array([["a", "b"], ["c", "d"]]))
    assert "2-D grid of numbers" in _err(capsys, "terrain", "import", str(tmp_path / "strings.npy"), "--cell-m", "1",
                                         "--out", out)
    (tmp_path / "h.csv").write_text("1,2\n3,4\n")
    assert "unsupported format" in _err(capsys, "terrain", "import", str(tmp_path / "h.csv"), "--cell-m", "1",
                                        "--out", out)
    cv2.imwrite(str(tmp_path / "g.png"), np.zeros((4, 4), np.uint8))
    assert "--z-scale is required" in _err(capsys, "terrain", "import", str(tmp_path / "g.png"), "--cell-m", "1",
                                           "--out", out)
    assert "unknown terrain grid 'nope'; valid: " in _err(capsys, "terrain", "info", "nope")
    junk = tmp_path / "junk.npz"
    junk.write_text("x")
    assert "not a hopsim terrain grid" in _err(capsys, "terrain", "info", str(junk))


def test_grid_too_small_for_the_mission(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "tiny.npy"
    np.save(src, asymmetric())  # 78 x 58 m
    npz = _import(tmp_path, src, "--cell-m", str(CELL))
    scen = tmp_path / "tiny.yaml"
    scen.write_text("terrain: {generator: dem, size_m: 60.0, texture_px: 64, dem: {path: tiny.npz}}\n")
    err = _err(capsys, "run", str(scen), "--no-artifacts", "--out", str(tmp_path / "run"))
    assert "terrain.dem.path" in err and "terrain.size_m" in err and "too small" in err
    # the scenario's relative path was anchored to the scenario's folder
    assert load_scenario(str(scen)).terrain.dem.path == str(npz.resolve())


def _dem_cfg(path: Path | str, **kw: object) -> TerrainConfig:
    dem = kw.pop("dem", {})
    return TerrainConfig(generator="dem", texture_px=64, roughness_m=0.0, rocks={"density": 0.0},
                         dem={"path": str(path), **dem}, **kw)  # type: ignore[arg-type]


def test_dem_generator_follows_the_grid(tmp_path: Path) -> None:
    src = tmp_path / "ramp.npy"
    np.save(src, asymmetric())
    path = _import(tmp_path, src, "--cell-m", str(CELL))
    grid = load_grid(path)
    cx, cy = 40.0, 30.0
    t = build_terrain(_dem_cfg(path, size_m=40.0, resolution=81, dem={"center_x_m": cx, "center_y_m": cy}), 0)
    xs = t.coords
    X, Y = np.meshgrid(xs, xs)  # Terrain rows run toward +y
    col = (cx + X - grid.origin_m[0]) / CELL
    row = (ROWS - 1) - (cy + Y - grid.origin_m[1]) / CELL
    on = (np.abs(col - np.round(col)) < 1e-9) & (np.abs(row - np.round(row)) < 1e-9)
    truth = grid.heights[np.round(row[on]).astype(int), np.round(col[on]).astype(int)]
    z0 = sample(path, np.array(cx), np.array(cy))
    assert on.sum() > 100 and np.max(np.abs(t.heights[on] - (truth - z0))) < 1e-4
    assert abs(t.heights[t.n // 2, t.n // 2]) < 1e-9  # the start at z = 0
    assert t.heights[-1, 0] > t.heights[0, 0] + 5  # north (+y) is uphill
    doubled = build_terrain(_dem_cfg(path, size_m=40.0, resolution=81,
                                     dem={"center_x_m": cx, "center_y_m": cy, "vertical_exaggeration": 2.0}), 0)
    assert np.allclose(doubled.heights, 2 * t.heights)


def test_quantised_grid_has_no_ledges(tmp_path: Path) -> None:
    """An 8-bit staircase of a 2° slope (0.2 m steps every ~3 cells): smoothed, no neighbour step is a ledge."""
    step, cell = 0.2, 2.0
    r, c = np.mgrid[0:60, 0:60]
    smooth = 1.0 + np.tan(np.radians(2)) * cell * c + 0.5 * np.sin(r / 7.0)  # 0.5..5.6 m: inside 8 bits
    src = tmp_path / "stairs.png"
    cv2.imwrite(str(src), np.round(smooth / step).astype(np.uint8))
    path = _import(tmp_path, src, "--cell-m", str(cell), "--z-scale", str(step))
    t = build_terrain(_dem_cfg(path, size_m=60.0, resolution=241), 0)

    def max_step_deg(h: np.ndarray) -> float:  # steepest slope between neighbouring cells
        return float(np.degrees(np.arctan(max(np.abs(np.diff(h, axis=0)).max(), np.abs(np.diff(h, axis=1)).max())
                                          / t.cell_m)))

    smoothed = max_step_deg(t.heights)
    raw = build_terrain(_dem_cfg(path, size_m=60.0, resolution=241, dem={"smooth_sigma_cells": 0.0}), 0)
    assert smoothed < 5.0  # the 2° ramp plus the 0.5 m ripple (≤ 4.1°), no ledge
    assert max_step_deg(raw.heights) > smoothed + 2  # without smoothing the spline steps at every grey level


def test_shipped_grids_and_scenarios() -> None:
    for name in ("mars-hirise", "apollo15"):
        grid = load_grid(resolve_grid_path(name))
        assert grid.attribution and grid.source and np.all(np.isfinite(grid.heights))
    mars, moon = load_scenario("mars-hirise"), load_scenario("apollo15")
    assert mars.gravity_mps2 == 3.71 and moon.gravity_mps2 == 1.62
    for cfg in (mars, moon):
        assert cfg.terrain.generator == "dem"
        assert 15.0 <= float(np.hypot(cfg.goal.x_m - cfg.start.x_m, cfg.goal.y_m - cfg.start.y_m)) <= 30.0


def test_data_folders_resolve_from_the_checkout() -> None:
    assert (data_dir("models") / "hopper" / "hopper.xml").is_file()
    assert (data_dir("scenarios") / "mars-hirise.yaml").is_file()
    assert (data_dir("terrains") / "apollo15.npz").is_file()


def test_resample_keeps_the_south_west_point_and_a_plane(tmp_path: Path) -> None:
    r, c = np.mgrid[0:ROWS, 0:COLS].astype(np.float64)
    plane = 0.3 * c * CELL + 0.1 * (ROWS - 1 - r) * CELL  # z = 0.3 x + 0.1 y in the grid frame
    src = tmp_path / "plane.npy"
    np.save(src, plane)
    grid, _ = import_raster(src, cell_m=CELL, resample_m=2 * CELL)
    assert grid.cell_m == 2 * CELL and grid.heights.shape == (15, 20) and grid.origin_m == (0.0, 0.0)
    rr, cc = np.mgrid[0:15, 0:20]
    expect = 0.3 * cc * 2 * CELL + 0.1 * (14 - rr) * 2 * CELL
    assert np.max(np.abs(grid.heights - expect)[2:-2, 2:-2]) < 1e-3  # interior: anti-aliasing keeps a plane
