"""PNG figures of one planning step, after the paper's Figs. 7, 8, 10-14, and a Fig. 15 comparison.

Drawn with OpenCV on the planner's own goal-up images (no matplotlib: < 0.2 s for a whole hop).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from hopsim.atomic import write_image
from hopsim.perception.cloud import PointCloud
from hopsim.planning.base import PlanContext, PlanResult
from hopsim.planning.config import PlannerConfig
from hopsim.planning.factory import make_planner
from hopsim.planning.masks import UNKNOWN
from hopsim.planning.pipeline import safe_class
from hopsim.planning.pyramid import COLOR_CHANNELS, build_pyramid
from hopsim.status import OK

FIGURES = {
    "fig07_variable_resolution.png": "variable-resolution image",
    "fig08_levels.png": "pyramid level of each pixel",
    "fig10_safe_areas.png": "safe for landing (green), unseen ground (blue)",
    "fig11_distance_transform.png": "distance transform of the safe mask",
    "fig12_angular_map.png": "angular gradient map",
    "fig13_distance_map.png": "distance gradient map",
    "fig14_target.png": "selected landing position and its error ellipse",
}
# Written only by a plan with planner.risk (the hop-risk map).
RISK_FIGURES = {"fig16_hop_risk.png": "hop risk of the safe pixels, log scale 0.01 % (black) to 100 % (yellow); "
                                      "cap (per full hop of progress) in white"}
RISK_LOG10_RANGE = (-4.0, 0.0)
# BGR colours of the pyramid levels, finest first (Fig. 8).
UNKNOWN_BGR = (170, 120, 60)  # steel blue: ground no flight has seen (the masks' UNKNOWN)
LEVEL_COLOURS = [(255, 80, 40), (60, 200, 60), (40, 200, 255), (40, 40, 230), (200, 60, 200), (200, 200, 200)]
_PNG = [cv2.IMWRITE_PNG_COMPRESSION, 1]  # fast: these are diagnostics, not archives


def plan_colour(result: PlanResult) -> np.ndarray:
    """The variable-resolution colour image of a plan (built on first use, then kept in maps)."""
    if "color" not in result.maps:
        cloud, geom, levels = result.details["color_source"]
        result.maps["color"] = build_pyramid(cloud, geom, levels, COLOR_CHANNELS).color
    return result.maps["color"]


def _bgr(rgb: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray((np.clip(rgb, 0, 1) * 255).astype(np.uint8)[:, :, ::-1])


def _gray(a: np.ndarray, colormap: int | None = None) -> np.ndarray:
    m = float(np.nanmax(a)) if np.isfinite(a).any() else 0.0
    u8 = (np.clip(np.nan_to_num(a) / m, 0, 1) * 255).astype(np.uint8) if m > 0 else np.zeros(a.shape, np.uint8)
    return cv2.applyColorMap(u8, colormap) if colormap is not None else cv2.cvtColor(u8, cv2.COLOR_GRAY2BGR)


def _label(img: np.ndarray, text: str, row: int = 0) -> np.ndarray:
    """White text with a black halo. The halo is the text's own mask dilated, not a thicker putText:
    OpenCV advances each Hershey glyph by the stroke thickness, so a thick outline drifts right of
    the thin text and shows as a stray last letter ("flat areaa", "m/ss")."""
    scale = max(img.shape[0] / 800.0, 0.4)
    y = int((24 + 26 * row) * scale)
    (_, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, 0.6 * scale, 1)
    top, bottom = max(y - th - 4, 0), min(y + base + 4, img.shape[0])  # only the label's band is touched
    if bottom <= top:
        return img
    band = img[top:bottom]
    mask = np.zeros(band.shape[:2], np.uint8)
    cv2.putText(mask, text, (8, y - top), cv2.FONT_HERSHEY_SIMPLEX, 0.6 * scale, 255, 1, cv2.LINE_AA)
    halo = cv2.dilate(mask, np.ones((3, 3), np.uint8))
    for m, value in ((halo, 0.0), (mask, 255.0)):  # anti-aliased: blend by the mask's coverage
        a = (m.astype(np.float32) / 255.0)[:, :, None]
        band[:] = (band * (1.0 - a) + value * a).astype(np.uint8)
    return img


def _rings(img: np.ndarray, result: PlanResult, d_min: float, d_max: float) -> np.ndarray:
    geom = result.geometry
    assert geom is not None
    c = (geom.n_px // 2, geom.n_px // 2)
    for d in (d_min, d_max):
        cv2.circle(img, c, round(d / geom.px_m), (255, 255, 0), 1, cv2.LINE_AA)
    cv2.arrowedLine(img, c, (c[0], c[1] - round(d_min / geom.px_m)), (255, 255, 0), 2, cv2.LINE_AA)
    return img


def _overlay(base: np.ndarray, mask: np.ndarray, colour: tuple[int, int, int], alpha: float = 0.45) -> np.ndarray:
    out = base.copy()
    tint = np.array(colour, np.float32)
    out[mask] = (base[mask] * (1 - alpha) + tint * alpha).astype(np.uint8)
    return out


def _draw_target(img: np.ndarray, result: PlanResult) -> np.ndarray:
    if result.status != OK:
        return _label(img, f"no safe target: {result.reason}", 1)
    assert result.target_pixel is not None and result.ellipse_axes_px is not None
    r, c = result.target_pixel
    a_px, b_px = result.ellipse_axes_px
    geom = result.geometry
    assert geom is not None
    # The range direction of pixel (r, c) in image coordinates (col right, row down), as cv2 wants.
    ang = float(np.degrees(np.arctan2(r + 0.5 - geom.n_px / 2, c + 0.5 - geom.n_px / 2)))
    cv2.ellipse(img, (c, r), (max(round(a_px), 1), max(round(b_px), 1)), ang, 0, 360, (0, 0, 255), 2,
                cv2.LINE_AA)
    cv2.drawMarker(img, (c, r), (0, 0, 255), cv2.MARKER_CROSS, 14, 2)
    return img


def target_caption(result: PlanResult) -> str:
    if result.status != OK:
        return "no safe target"
    return f"{result.distance_m:.1f} m, {result.deviation_deg:+.0f} deg, v={result.launch_speed_mps:.2f} m/s"


def write_plan_figures(result: PlanResult, out_dir: Path) -> list[Path]:
    """Write the Figs. 7, 8, 10-14 PNGs of an image-planner result; returns the paths written.

    A result without maps (the blind planner) writes nothing.
    """
    m = result.maps
    if result.geometry is None or "safe" not in m:
        return []
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    d_range = result.d_range_m or (0.0, 0.0)
    colour = _bgr(plan_colour(result))
    imgs: dict[str, np.ndarray] = {}
    imgs["fig07_variable_resolution.png"] = colour
    lvl = np.zeros(colour.shape, np.uint8)
    levels = sorted({int(v) for v in np.unique(m["level"]) if v > 0}, reverse=True)
    for i, side in enumerate(levels):
        lvl[m["level"] == side] = LEVEL_COLOURS[min(i, len(LEVEL_COLOURS) - 1)]
    for i, side in enumerate(levels):
        cv2.putText(lvl, f"{side}x{side}", (8, lvl.shape[0] - 12 - 24 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                    LEVEL_COLOURS[min(i, len(LEVEL_COLOURS) - 1)], 2, cv2.LINE_AA)
    imgs["fig08_levels.png"] = lvl
    dim = (colour * 0.6).astype(np.uint8)
    safe_img = _overlay(dim, m["safe"], (0, 255, 0), 0.6)
    if "ellipse_field" in result.details:  # unknown ground in its own colour: no landing site, not a hazard
        safe_img = _overlay(safe_img, safe_class(result) == UNKNOWN, UNKNOWN_BGR, 0.45)
    safe_img = _rings(safe_img, result, *d_range)
    imgs["fig10_safe_areas.png"] = safe_img
    imgs["fig11_distance_transform.png"] = _gray(m["safety"], cv2.COLORMAP_INFERNO)
    imgs["fig12_angular_map.png"] = _gray(m["angular"])
    imgs["fig13_distance_map.png"] = _gray(m["distance"])
    imgs["fig14_target.png"] = _draw_target(safe_img.copy(), result)
    if "risk" in m:
        imgs["fig16_hop_risk.png"] = _draw_target(_risk_image(m["risk"], m["safe"], result, m["risk_per_full_hop"]),
                                                  result)
    paths = []
    for name, img in imgs.items():
        _label(img, {**FIGURES, **RISK_FIGURES}[name])
        p = out_dir / name
        write_image(p, img, _PNG)
        paths.append(p)
    return paths


def _risk_image(risk: np.ndarray, candidate: np.ndarray, result: PlanResult,
                capped: np.ndarray | None = None) -> np.ndarray:
    """log10 hop risk over the ``candidate`` pixels (grey elsewhere), the cap's contour in white, drawn on
    ``capped`` (what the cap applies to: the risk per full hop of progress; default the risk itself)."""
    lo, hi = RISK_LOG10_RANGE
    with np.errstate(divide="ignore"):
        u = (np.clip(np.log10(np.maximum(risk, 10.0**lo)), lo, hi) - lo) / (hi - lo)
    img = cv2.applyColorMap((u * 255).astype(np.uint8), cv2.COLORMAP_INFERNO)
    img[~candidate] = (90, 90, 90)
    cap = result.diagnostics.get("risk_cap")
    if cap is not None:
        over = (candidate & ((risk if capped is None else capped) > cap)).astype(np.uint8)
        edge = cv2.morphologyEx(over, cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8)).astype(bool)
        img[edge & candidate] = (255, 255, 255)
    return img


def flat_panel(result: PlanResult, title: str) -> np.ndarray:
    """One Fig. 15 panel: flat pixels green, pixels with data but not flat red, no data (unknown) blue."""
    m = result.maps
    base = (cv2.cvtColor(cv2.cvtColor(_bgr(plan_colour(result)), cv2.COLOR_BGR2GRAY), cv2.COLOR_GRAY2BGR) * 0.7)
    img = _overlay(base.astype(np.uint8), m["flat"], (0, 220, 0), 0.55)
    img = _overlay(img, m["valid"] & ~m["flat"], (0, 0, 230), 0.55)
    img = _overlay(img, ~m["valid"], UNKNOWN_BGR, 0.45)
    img = _draw_target(img, result)
    _label(img, title)
    return _label(img, target_caption(result), 2)


def write_comparison_figure(cloud: PointCloud, position: np.ndarray, goal: np.ndarray,
                            cfgs: Sequence[PlannerConfig], path: Path,
                            ctx: PlanContext | None = None) -> list[PlanResult]:
    """Fig. 15: each planner's flat mask and target on the same cloud, side by side."""
    if ctx is None:
        ctx = PlanContext(np.radians(45.0), 1.62, np.radians(2.0), np.radians(2.0), 0.05, 0.1)
    results, panels = [], []
    for cfg in cfgs:
        res = make_planner(cfg, ctx).plan(cloud, position, goal)
        results.append(res)
        if res.geometry is not None:
            panels.append(flat_panel(res, f"{cfg.name}: flat area"))
    if panels:
        h = min(p.shape[0] for p in panels)
        panels = [cv2.resize(p, (h, h), interpolation=cv2.INTER_AREA) if p.shape[0] != h else p for p in panels]
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        write_image(path, cv2.hconcat(panels), _PNG)
    return results
