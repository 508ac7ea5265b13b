"""Imported elevation grids (``terrains/*.npz``): the grid type, save/load, lookup, stats, sampling.

Orientation (the same for every grid hopsim writes or reads): row 0 is the north edge, column 0 the
west edge, as in a map image. The grid frame has +x along increasing column and +y along
*decreasing* row (toward north), in metres; ``origin_m`` is the grid-frame (x, y) of the south-west
grid point (last row, column 0). An import keeps the source file's frame: a crop shifts the origin
by the rows and columns it removed, so a point has the same coordinates before and after.
The simulator's own height grid (``Terrain.heights``) runs the other way (row index = +y), so
:func:`sample` flips rows when it maps world points into a grid.

Reading source files (.npy, PNG, GeoTIFF), hole filling and resampling live in ``demio.py``.
"""

from __future__ import annotations

import hashlib
import zipfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy import ndimage

from hopsim.errors import UserError
from hopsim.paths import data_dir

ORIENTATION = "row 0 = north edge (max y), column 0 = west edge (min x); +x along columns, +y toward row 0"
FORMAT_VERSION = 1
SUFFIX = ".npz"


@dataclass(frozen=True)
class DemGrid:
    """A square-celled elevation grid in metres, with its provenance."""

    heights: np.ndarray  # (rows, cols) float32, m; row 0 = north edge, column 0 = west edge
    cell_m: float  # grid spacing, m (square cells)
    origin_m: tuple[float, float] = (0.0, 0.0)  # grid-frame (x, y) of the south-west point (last row, col 0)
    z_step_m: float = 0.0  # height quantum of the source (grey step of a PNG); 0 = continuous
    z_offset_m: float = 0.0  # added at import: heights = raw · z_scale + z_offset
    name: str = ""
    source: str = ""  # where the data came from
    attribution: str = ""  # licence / credit line to keep with anything built from it
    vertical_datum: str = ""  # what height 0 means (before z_offset_m)

    @property
    def rows(self) -> int:
        return int(self.heights.shape[0])

    @property
    def cols(self) -> int:
        return int(self.heights.shape[1])

    @property
    def extent_m(self) -> tuple[float, float]:
        """(x, y) distance between the first and last grid points, m."""
        return ((self.cols - 1) * self.cell_m, (self.rows - 1) * self.cell_m)

    @property
    def x_range(self) -> tuple[float, float]:
        return (self.origin_m[0], self.origin_m[0] + self.extent_m[0])

    @property
    def y_range(self) -> tuple[float, float]:
        return (self.origin_m[1], self.origin_m[1] + self.extent_m[1])

    @property
    def center_m(self) -> tuple[float, float]:
        return (sum(self.x_range) / 2, sum(self.y_range) / 2)


def save_grid(grid: DemGrid, path: Path) -> Path:
    """Write ``grid`` as a compressed .npz (plain arrays and strings: loads without pickle)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with path.open("wb") as f:
            np.savez_compressed(
                f, heights=np.asarray(grid.heights, np.float32), cell_m=np.float64(grid.cell_m),
                origin_m=np.asarray(grid.origin_m, np.float64), z_step_m=np.float64(grid.z_step_m),
                z_offset_m=np.float64(grid.z_offset_m), name=np.str_(grid.name), source=np.str_(grid.source),
                attribution=np.str_(grid.attribution), vertical_datum=np.str_(grid.vertical_datum),
                orientation=np.str_(ORIENTATION), format_version=np.int64(FORMAT_VERSION),
            )
    except OSError as exc:
        raise UserError(f"{path}: cannot write ({exc.strerror or exc})") from None
    return path


def load_grid(path: Path) -> DemGrid:
    """Read a grid written by :func:`save_grid`; anything else is a one-line UserError."""
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError):
        raise UserError(f"{path}: not a hopsim terrain grid (.npz written by `hopsim terrain import`)") from None
    if "heights" not in data or "cell_m" not in data or np.ndim(data["heights"]) != 2:
        raise UserError(f"{path}: not a hopsim terrain grid (no 2-D 'heights' and 'cell_m')")

    def text(key: str) -> str:
        return str(data[key]) if key in data else ""

    return DemGrid(
        heights=np.asarray(data["heights"], np.float32), cell_m=float(data["cell_m"]),
        origin_m=tuple(float(v) for v in data.get("origin_m", (0.0, 0.0))),  # type: ignore[arg-type]
        z_step_m=float(data.get("z_step_m", 0.0)), z_offset_m=float(data.get("z_offset_m", 0.0)),
        name=text("name") or path.stem, source=text("source"), attribution=text("attribution"),
        vertical_datum=text("vertical_datum"),
    )


def shipped_grids() -> list[str]:
    return sorted(p.stem for p in data_dir("terrains").glob(f"*{SUFFIX}"))


def resolve_grid_path(name_or_path: str, what: str = "terrain.dem.path", base_dir: Path | None = None) -> Path:
    """A grid name in ``terrains/`` (``mars-hirise``) or a path: absolute, else tried relative to
    ``base_dir`` (the scenario's folder), the working directory, then ``terrains/``."""
    text = name_or_path.strip()
    p = Path(text).expanduser()
    if p.suffix == "" and len(p.parts) == 1:
        candidate = data_dir("terrains") / f"{text}{SUFFIX}"
        if candidate.is_file():
            return candidate
        valid = ", ".join(shipped_grids()) or "(none)"
        raise UserError(f"{what}: unknown terrain grid {text!r}; valid: {valid} (or a path to a {SUFFIX} file)")
    tries = [p] if p.is_absolute() else [*([base_dir / p] if base_dir else []), Path.cwd() / p,
                                         data_dir("terrains") / p]
    for candidate in tries:
        if candidate.is_file():
            return candidate.resolve()
    raise UserError(f"{what}: no such terrain grid file {text!r}")


def grid_digest(path: Path) -> str:
    """Content hash of a grid file: part of the terrain cache key, so a re-import invalidates it."""
    return _digest(str(path), *_stamp(path))


def _stamp(path: Path) -> tuple[int, int]:
    st = path.stat()
    return st.st_mtime_ns, st.st_size


@lru_cache(maxsize=8)
def _digest(path: str, mtime_ns: int, size: int) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def slope_deg(heights: np.ndarray, cell_m: float) -> np.ndarray:
    """Slope at every grid point from central differences at the grid's own spacing, degrees."""
    gy, gx = np.gradient(np.asarray(heights, np.float64), cell_m)
    return np.degrees(np.arctan(np.hypot(gx, gy)))


def grid_info(grid: DemGrid, path: Path | None = None) -> dict[str, object]:
    """The summary ``hopsim terrain info`` prints (JSON-ready)."""
    s = slope_deg(grid.heights, grid.cell_m)
    h = grid.heights
    return {
        "name": grid.name, "path": str(path) if path else None,
        "rows": grid.rows, "cols": grid.cols, "cell_m": grid.cell_m,
        "extent_m": [round(v, 6) for v in grid.extent_m],
        "origin_m": list(grid.origin_m),
        "x_range_m": [round(v, 6) for v in grid.x_range], "y_range_m": [round(v, 6) for v in grid.y_range],
        "z_min_m": round(float(h.min()), 4), "z_max_m": round(float(h.max()), 4),
        "z_step_m": grid.z_step_m, "z_offset_m": grid.z_offset_m,
        "slope_deg_p50": round(float(np.percentile(s, 50)), 3),
        "slope_deg_p90": round(float(np.percentile(s, 90)), 3),
        "orientation": ORIENTATION, "vertical_datum": grid.vertical_datum,
        "source": grid.source, "attribution": grid.attribution,
    }


@dataclass(frozen=True)
class _Prepared:
    grid: DemGrid
    coeffs: np.ndarray  # cubic B-spline coefficients of the (smoothed) heights


@lru_cache(maxsize=4)
def _prepared(path: str, mtime_ns: int, size: int, sigma_cells: float) -> _Prepared:
    grid = load_grid(Path(path))
    h = np.asarray(grid.heights, np.float64)
    if grid.z_step_m > 0 and sigma_cells > 0:
        # A quantised grid is a staircase: a cubic spline through it would turn every step into a
        # ledge (0.19 m over a fraction of a cell); smoothing first spreads each step over ~2σ.
        h = ndimage.gaussian_filter(h, sigma_cells, mode="nearest")
    return _Prepared(grid, ndimage.spline_filter(h, order=3, mode="mirror"))


def check_coverage(grid: DemGrid, center: tuple[float, float], size_m: float, what: str) -> None:
    """Refuse (one line) a terrain square that reaches past the grid's last points."""
    half = size_m / 2
    (x0, x1), (y0, y1) = grid.x_range, grid.y_range
    cx, cy = center
    tol = 1e-6 * max(1.0, size_m)
    if cx - half < x0 - tol or cx + half > x1 + tol or cy - half < y0 - tol or cy + half > y1 + tol:
        raise UserError(
            f"{what}: grid {grid.name!r} covers x {x0:g}..{x1:g} m, y {y0:g}..{y1:g} m, too small for the "
            f"{size_m:g} m terrain (terrain.size_m) centred at ({cx:g}, {cy:g}): need x {cx - half:g}..{cx + half:g}, "
            f"y {cy - half:g}..{cy + half:g}; reduce terrain.size_m or move terrain.dem.center_x_m/center_y_m"
        )


def sample(
    path: Path, x: np.ndarray, y: np.ndarray, sigma_cells: float = 0.0
) -> np.ndarray:
    """Cubic-spline heights at grid-frame points (x, y), m (exact at grid points when unsmoothed)."""
    prep = _prepared(str(path), *_stamp(path), float(sigma_cells))
    g = prep.grid
    col = (np.asarray(x, np.float64) - g.origin_m[0]) / g.cell_m
    row = (g.rows - 1) - (np.asarray(y, np.float64) - g.origin_m[1]) / g.cell_m  # +y runs toward row 0
    pts = np.stack([row.ravel(), col.ravel()])
    out = ndimage.map_coordinates(prep.coeffs, pts, order=3, mode="mirror", prefilter=False)
    return out.reshape(np.shape(x))


def load_prepared_grid(path: Path, sigma_cells: float = 0.0) -> DemGrid:
    """The grid at ``path`` through the same cache :func:`sample` uses."""
    return _prepared(str(path), *_stamp(path), float(sigma_cells)).grid
