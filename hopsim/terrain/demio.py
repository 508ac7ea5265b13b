"""Import elevation rasters (.npy, 8/16-bit PNG, GeoTIFF) into a :class:`~hopsim.terrain.dem.DemGrid`.

Every source is read with row 0 = north edge and column 0 = west edge (the image / north-up map
convention; a .npy is taken the same way). No-data cells (NaN, or ``nodata`` / the GeoTIFF's
GDAL_NODATA value) are holes: each hole of at most ``max_hole_cells`` cells is filled, first with
the nearest valid height, then relaxed to the smooth (harmonic, Laplace) surface through its rim;
a larger hole is refused, since inventing metres of relief would be worse than cropping it out.
MuJoCo never sees a NaN.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy import ndimage

from hopsim.errors import UserError
from hopsim.terrain.dem import DemGrid

_PIXEL_SCALE_TAG = 33550  # GeoTIFF ModelPixelScaleTag: (sx, sy, sz) in model units per pixel
_GEOKEY_TAG = 34735  # GeoKeyDirectoryTag
_GDAL_NODATA_TAG = 42113
_MODEL_TYPE_KEY = 1024  # GTModelTypeGeoKey: 1 projected (metres), 2 geographic (degrees)


@dataclass(frozen=True)
class Raw:
    """A source raster as read: heights in metres (NaN = no data) and what the file says of itself."""

    heights: np.ndarray  # (rows, cols) float64, m (before z_offset)
    cell_m: float | None  # from the file (GeoTIFF pixel scale), else None
    z_step_m: float  # quantum of integer-valued sources (z_scale), 0 for floats


def parse_crop(text: str) -> tuple[slice, slice]:
    """``R0:R1,C0:C1`` (half-open, either end may be empty) -> (row slice, column slice)."""
    m = re.fullmatch(r"\s*(\d*):(\d*)\s*,\s*(\d*):(\d*)\s*", text)
    if not m:
        raise UserError(f"--crop: expected R0:R1,C0:C1 (rows, then columns), got {text!r}")
    a, b, c, d = (int(v) if v else None for v in m.groups())
    return slice(a, b), slice(c, d)


def _numeric_2d(arr: np.ndarray, path: Path) -> np.ndarray:
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[:, :, 0]
    if arr.ndim != 2 or not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
        raise UserError(f"{path}: expected a 2-D grid of numbers, got {arr.dtype} with shape {arr.shape}")
    if min(arr.shape) < 2:
        raise UserError(f"{path}: a height grid needs at least 2 rows and 2 columns, got {arr.shape}")
    return arr


def _read_npy(path: Path) -> np.ndarray:
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError):
        raise UserError(f"{path}: not a readable .npy array of heights") from None
    if not isinstance(arr, np.ndarray):
        raise UserError(f"{path}: not a .npy array of heights")
    return _numeric_2d(arr, path)


def _read_png(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise UserError(f"{path}: not a readable PNG image")
    if img.ndim != 2:
        raise UserError(f"{path}: expected a single-channel (grey) height PNG, got {img.shape[2]} channels")
    if img.dtype not in (np.uint8, np.uint16):
        raise UserError(f"{path}: expected an 8- or 16-bit grey PNG, got {img.dtype}")
    return _numeric_2d(img, path)


def _read_tiff(path: Path) -> tuple[np.ndarray, float | None, float | None]:
    """(data, cell size from ModelPixelScale or None, GDAL no-data value or None)."""
    import tifffile

    try:
        with tifffile.TiffFile(path) as tif:
            page = tif.pages[0]
            data = page.asarray()
            tags = page.tags
            scale = tags.get(_PIXEL_SCALE_TAG)
            geokeys = tags.get(_GEOKEY_TAG)
            nodata = tags.get(_GDAL_NODATA_TAG)
            scale_v = tuple(float(v) for v in scale.value) if scale is not None else None
            keys = tuple(int(v) for v in geokeys.value) if geokeys is not None else ()
            nodata_v = nodata.value if nodata is not None else None
    except (tifffile.TiffFileError, OSError, ValueError, IndexError):
        raise UserError(f"{path}: not a readable TIFF image") from None
    data = _numeric_2d(np.asarray(data), path)
    cell = None
    if scale_v is not None and len(scale_v) >= 2:
        sx, sy = abs(scale_v[0]), abs(scale_v[1])
        if _model_type(keys) == 2:
            raise UserError(f"{path}: the pixel scale is in degrees (geographic GeoTIFF); reproject it to metres "
                            "or pass --cell-m")
        if sx <= 0 or abs(sx - sy) > 1e-6 * sx:
            raise UserError(f"{path}: pixels are not square ({sx:g} x {sy:g}); pass --cell-m after resampling")
        cell = sx
    nd = None
    if nodata_v is not None:
        try:
            nd = float(str(nodata_v).strip().strip("\x00"))
        except ValueError:
            nd = None
    return data, cell, nd


def _model_type(keys: tuple[int, ...]) -> int | None:
    """GTModelTypeGeoKey from a GeoKeyDirectory (header of 4, then 4 numbers per key)."""
    for i in range(4, len(keys) - 3, 4):
        if keys[i] == _MODEL_TYPE_KEY and keys[i + 1] == 0:
            return keys[i + 3]
    return None


def read_raster(path: Path, z_scale: float | None, nodata: float | None = None) -> Raw:
    """Heights (m) of a .npy / .png / .tif; integer samples are grey levels of ``z_scale`` metres."""
    if not path.is_file():
        raise UserError(f"{path}: no such file")
    ext = path.suffix.lower()
    file_cell = file_nodata = None
    if ext == ".npy":
        data = _read_npy(path)
    elif ext == ".png":
        data = _read_png(path)
        if z_scale is None:
            raise UserError(f"{path}: --z-scale is required for a PNG (metres per grey step)")
    elif ext in (".tif", ".tiff"):
        data, file_cell, file_nodata = _read_tiff(path)
    else:
        raise UserError(f"{path}: unsupported format {ext or '(none)'!r}; expected .npy, .png, .tif or .tiff")
    scale = 1.0 if z_scale is None else float(z_scale)
    h = data.astype(np.float64)
    for nd in (nodata, file_nodata):
        if nd is not None:
            h[data == nd] = np.nan
    h *= scale
    quantum = abs(scale) if np.issubdtype(data.dtype, np.integer) else 0.0
    return Raw(heights=h, cell_m=file_cell, z_step_m=quantum)


def fill_holes(h: np.ndarray, max_hole_cells: int, what: str) -> tuple[np.ndarray, int]:
    """Fill NaN holes of at most ``max_hole_cells`` cells each; (filled grid, number of cells filled)."""
    hole = ~np.isfinite(h)
    n_holes = int(hole.sum())
    if n_holes == 0:
        return h, 0
    if n_holes == h.size:
        raise UserError(f"{what}: every cell is no-data")
    labels, _ = ndimage.label(hole, structure=np.ones((3, 3)))
    sizes = np.bincount(labels.ravel())[1:]
    big = int(np.argmax(sizes))
    if sizes[big] > max_hole_cells:
        r, c = (round(v) for v in ndimage.center_of_mass(hole, labels, big + 1))
        raise UserError(f"{what}: a no-data hole of {sizes[big]} cells around row {r}, column {c} is larger than "
                        f"--max-hole-cells {max_hole_cells}; crop it out with --crop R0:R1,C0:C1")
    idx = ndimage.distance_transform_edt(hole, return_distances=False, return_indices=True)
    out = h[tuple(idx)]
    # Jacobi relaxation of the hole cells toward the mean of their 4 neighbours: the harmonic
    # surface spanning the hole's rim. A hole of N cells is at most ~N cells across, so 4N sweeps
    # (capped) converge well enough for the small holes accepted here.
    rr, cc = np.nonzero(hole)
    for _ in range(min(4 * int(sizes.max()), 400)):
        p = np.pad(out, 1, mode="edge")
        out[rr, cc] = 0.25 * (p[rr, cc + 1] + p[rr + 2, cc + 1] + p[rr + 1, cc] + p[rr + 1, cc + 2])
    return out, n_holes


def resample(h: np.ndarray, cell_m: float, new_cell_m: float) -> np.ndarray:
    """Resample to ``new_cell_m`` keeping the south-west grid point (anti-aliased when coarser).

    The new grid has as many points as fit in the old extent; the north and east edges may lose
    less than one new cell.
    """
    rows, cols = h.shape
    f = new_cell_m / cell_m
    src = ndimage.gaussian_filter(h, (f - 1) / 2, mode="nearest") if f > 1 else h
    n_r = int(np.floor((rows - 1) / f + 1e-9)) + 1
    n_c = int(np.floor((cols - 1) / f + 1e-9)) + 1
    if min(n_r, n_c) < 2:
        raise UserError(f"--resample-m {new_cell_m:g}: leaves fewer than 2 rows or columns")
    # new row 0 is the northernmost new point: y = (n_r - 1)·new above the south-west point
    r = (rows - 1) - (n_r - 1 - np.arange(n_r)) * f
    c = np.arange(n_c) * f
    R, C = np.meshgrid(r, c, indexing="ij")
    return ndimage.map_coordinates(src, [R, C], order=3, mode="nearest")


def import_raster(
    path: Path,
    *,
    cell_m: float | None,
    z_scale: float | None = None,
    z_offset: float = 0.0,
    crop: str | None = None,
    resample_m: float | None = None,
    nodata: float | None = None,
    max_hole_cells: int = 25,
    name: str | None = None,
    source: str = "",
    attribution: str = "",
    vertical_datum: str = "",
) -> tuple[DemGrid, int]:
    """Read, crop, fill holes, resample: the grid and how many no-data cells were filled."""
    raw = read_raster(path, z_scale, nodata)
    cell = cell_m if cell_m is not None else raw.cell_m
    if cell is None:
        raise UserError(f"{path}: --cell-m is required (the file does not state its cell size)")
    if not cell > 0:
        raise UserError(f"--cell-m: must be > 0, got {cell:g}")
    h = raw.heights
    rows_total = h.shape[0]
    r0 = c0 = 0
    r1 = rows_total
    if crop:
        rs, cs = parse_crop(crop)
        r0, r1, _ = rs.indices(h.shape[0])
        c0, c1, _ = cs.indices(h.shape[1])
        if r1 - r0 < 2 or c1 - c0 < 2:
            raise UserError(f"--crop {crop}: leaves {max(0, r1 - r0)} rows x {max(0, c1 - c0)} columns of "
                            f"the {h.shape[0]} x {h.shape[1]} grid; need at least 2 x 2")
        h = h[r0:r1, c0:c1]
    h, filled = fill_holes(np.array(h, np.float64), max_hole_cells, str(path))
    if resample_m is not None:
        if not resample_m > 0:
            raise UserError(f"--resample-m: must be > 0, got {resample_m:g}")
        h = resample(h, cell, resample_m)
    # grid-frame origin of the source file's south-west point is (0, 0); a crop keeps that frame
    origin = (c0 * cell, (rows_total - r1) * cell)
    grid = DemGrid(
        heights=(h + z_offset).astype(np.float32), cell_m=float(resample_m or cell), origin_m=origin,
        z_step_m=raw.z_step_m, z_offset_m=float(z_offset), name=name or path.stem, source=source,
        attribution=attribution, vertical_datum=vertical_datum,
    )
    if not np.all(np.isfinite(grid.heights)):
        raise UserError(f"{path}: heights overflow float32 after --z-scale/--z-offset")
    return grid, filled
