"""One mission's page: ``hopsim report MISSION_DIR`` (and the end of ``hopsim run``).

A single HTML file with everything embedded (figures as base64 JPEG/PNG, the video as base64 MP4
when it is small enough): summary, trajectory (top and side view), the hops at a glance, stage
timings, and one section per hop with its plan figures (the paper's Figs. 7-15), camera frames,
perception metrics and plan numbers. The only links are relative ones to the full-resolution files
next to it, so the page also works mailed or archived on its own.
"""

from __future__ import annotations

import html
import os
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from hopsim.errors import UserError
from hopsim.planning.figures import FIGURES, RISK_FIGURES
from hopsim.report.htmlparts import data_uri, document, figure, table
from hopsim.report.mission_plots import mission_trajectory_plot
from hopsim.report.plots import load_terrain
from hopsim.report.video import read_record
from hopsim.status import BLIND_PLANNER

PAGE_NAME = "report.html"
FIG_MAX_PX = 720  # embedded figures are downscaled to this width; the link opens the full-size PNG
VIDEO_EMBED_MAX_BYTES = 24 * 2**20  # a larger video is linked (relative), not embedded
# The plan figures of a hop, grouped as the paper's pipeline runs (file names from planning.figures).
FIGURE_GROUPS = [
    ("Variable-resolution map (Figs. 7, 8)", ["fig07_variable_resolution.png", "fig08_levels.png"]),
    ("Safe areas (Figs. 10, 11)", ["fig10_safe_areas.png", "fig11_distance_transform.png"]),
    ("Gradient maps (Figs. 12, 13)", ["fig12_angular_map.png", "fig13_distance_map.png"]),
    ("Target selection (Fig. 14)", ["fig14_target.png"]),
    ("Planner comparison on the same cloud (Fig. 15: protrusion | normal)", ["fig15_comparison.png"]),
]
CAPTIONS = {**FIGURES, **RISK_FIGURES, "fig15_comparison.png": "flat masks and targets of both planners"}
CSS = (".row{display:flex;flex-wrap:wrap;gap:12px}.row figure{margin:0;flex:1 1 340px;max-width:720px}"
       "figcaption{font-size:85%;color:#555} section{border-top:2px solid #ddd;margin-top:2em}"
       ".row figure img{width:100%;image-rendering:pixelated}.row figure.wide{max-width:1440px;flex-basis:100%}"
       ".scroll{overflow-x:auto}")


def is_mission_dir(path: str | Path) -> bool:
    """A single mission's directory (record.json, no batch store), as ``hopsim run`` writes it."""
    p = Path(path)
    return (p / "record.json").is_file() and not (p / "results.sqlite").exists()


def _fmt(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float | np.floating):
        return f"{v:.4g}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_fmt(x) for x in v) + "]" if len(v) <= 8 else f"({len(v)} values)"
    if isinstance(v, dict):
        return ", ".join(f"{k} {_fmt(x)}" for k, x in v.items())
    return str(v)


def _kv_table(d: dict[str, Any] | None, *, prefix: str = "") -> list[list[str]]:
    """Rows (key, value) of a record dict; nested dicts flattened one level as ``key.sub``."""
    rows: list[list[str]] = []
    for k, v in (d or {}).items():
        if isinstance(v, dict) and not prefix:
            rows += _kv_table(v, prefix=f"{k}.")
        else:
            rows.append([f"{prefix}{k}", _fmt(v)])
    return rows


def _rel(target: Path, page: Path) -> str:
    return Path(os.path.relpath(target, page.parent)).as_posix()


def _embedded_image(path: Path, page: Path, alt: str, caption: str, max_px: int = FIG_MAX_PX) -> str:
    """A figure file as an embedded, downscaled JPEG linking to the full-size original."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        return f"<figure><figcaption>{html.escape(path.name)}: unreadable</figcaption></figure>"
    wide = img.shape[1] > 1.5 * img.shape[0]  # Fig. 15: two panels side by side get twice the width
    max_px = 2 * max_px if wide else max_px
    if img.shape[1] > max_px:
        img = cv2.resize(img, (max_px, round(img.shape[0] * max_px / img.shape[1])), interpolation=cv2.INTER_AREA)
    ok, jpg = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 88])
    src = data_uri(jpg.tobytes(), "image/jpeg") if ok else ""
    cls = ' class="wide"' if wide else ""
    return (f'<figure{cls}><a href="{html.escape(_rel(path, page))}"><img alt="{html.escape(alt)}" src="{src}"></a>'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _summary(record: dict[str, Any], mdir: Path, page: Path) -> list[str]:
    rows = [["scenario", str(record.get("scenario"))], ["seed", str(record.get("seed"))],
            ["planner", str(record.get("planner"))], ["perception", str(record.get("perception"))],
            ["status", str(record.get("status"))], ["hops", str(record.get("n_hops", len(record.get("hops") or [])))],
            ["final distance to goal (m)", _fmt(record.get("final_distance_to_goal"))],
            ["progress toward the goal (m)", _fmt(record.get("progress_m"))],
            ["wall time (s)", _fmt(record.get("wall_time_s"))],
            ["code version", str(record.get("code_version", "not recorded"))],
            ["record version", str(record.get("record_version", "not recorded"))]]
    links = " · ".join(f'<a href="{html.escape(_rel(mdir / n, page))}">{n}</a>'
                       for n in ("record.json", "config.yaml") if (mdir / n).is_file())
    return ["<h2 id=\"summary\">Summary</h2>", table([], rows), f"<p>Files: {links or 'none'}</p>"]


def _rest_error(h: dict[str, Any]) -> str:
    if h.get("rest_true") is None or h.get("rest_estimate") is None:
        return ""
    return _fmt(float(np.linalg.norm(np.subtract(h["rest_estimate"][:2], h["rest_true"][:2]))))


def _overview(hops: list[dict[str, Any]]) -> list[str]:
    head = ["hop", "planner", "outcome", "launch angle (deg)", "speed cmd → actual (m/s)", "flight (s)",
            "bounces", "rest estimate error (m)"]
    body = [[f"{h.get('index')}", str(h.get("planner_used", "")), str(h.get("outcome", "")),
             _fmt(h.get("launch_angle_deg", "")), f"{_fmt(h.get('speed_commanded', ''))} → "
             f"{_fmt(h.get('speed_actual', ''))}", _fmt(h.get("flight_time_s", "")), _fmt(h.get("n_bounces", "")),
             _rest_error(h)] for h in hops]
    return ["<h2 id=\"hops\">Hops at a glance</h2>", table(head, body)]


def _timings(hops: list[dict[str, Any]]) -> list[str]:
    """Stage wall times per hop: the top-level stages first, then their sub-steps (``perceive.*``)."""
    keys: list[str] = []
    for h in hops:
        keys += [k for k in h.get("timing_s") or {} if k not in keys]
    keys.sort(key=lambda k: "." in k)  # stable: the stages in the order they ran, then their parts
    body = []
    for h in hops:
        t = h.get("timing_s") or {}
        total = sum(v for k, v in t.items() if "." not in k)
        body.append([str(h.get("index"))] + [_fmt(t[k]) if k in t else "" for k in keys] + [_fmt(total)])
    return ["<h2 id=\"timings\">Timings (s)</h2>",
            "<p>Wall time of each stage of each hop; <code>perceive.*</code> are parts of <code>perceive</code>; "
            "total = sum of the top-level stages.</p>",
            f'<div class="scroll">{table(["hop", *keys, "total"], body)}</div>']


def _frames_strip(hop_dir: Path, page: Path) -> str:
    frames = sorted((hop_dir / "frames").glob("*.png"))
    if not frames:
        return ""
    pick = [frames[0], frames[len(frames) // 2], frames[-1]] if len(frames) >= 3 else frames
    imgs = "".join(_embedded_image(f, page, f"camera frame {f.stem}", f"frame {f.stem}", 640) for f in pick)
    return (f"<h4>Camera frames of the flight (first, middle, last of {len(frames)})</h4>"
            f'<div class="row frames">{imgs}</div>')


def _hop_section(h: dict[str, Any], hop_dir: Path, page: Path) -> str:
    index = int(h.get("index", 0))
    parts = [f'<section id="hop-{index:02d}"><h2>Hop {index}: {html.escape(str(h.get("planner_used", "")))} '
             f"planner, {html.escape(str(h.get('outcome', '')))}</h2>"]
    plan_dir = hop_dir / "plan"
    shown = 0
    for title, names in FIGURE_GROUPS:
        present = [n for n in names if (plan_dir / n).is_file()]
        if present:
            figs = "".join(_embedded_image(plan_dir / n, page, f"hop {index} {n}",
                                           f"{n.split('_')[0].replace('fig', 'Fig. ')}: {CAPTIONS.get(n, n)}")
                           for n in present)
            parts.append(f'<h3>{html.escape(title)}</h3><div class="row">{figs}</div>')
            shown += len(present)
    if not shown:
        why = "a blind hop: no map to plan on" if h.get("planner_used") == BLIND_PLANNER else "no plan figures written"
        parts.append(f"<p>Plan figures: none ({why}).</p>")
    parts.append(_frames_strip(hop_dir, page))
    parts.append("<h3>Perception metrics</h3>")
    rows = _kv_table(h.get("perception"))
    parts.append(table(["metric", "value"], rows) if rows else "<p>none (the hop was not perceived)</p>")
    for title, key in (("Plan numbers", "plan"), ("Plan score against the ground truth", "plan_score")):
        rows = _kv_table(h.get(key))
        if rows:
            parts.append(f"<details><summary>{title}</summary>{table([], rows)}</details>")
    return "\n".join(parts) + "</section>"


def _video(mdir: Path, page: Path) -> list[str]:
    video = mdir / "mission.mp4"
    if not video.is_file():
        return ["<h2 id=\"video\">Video</h2><p>No video made; <code>hopsim video "
                f"{html.escape(str(mdir))}</code> makes one (then run <code>hopsim report</code> again).</p>"]
    if video.stat().st_size <= VIDEO_EMBED_MAX_BYTES:
        src = data_uri(video.read_bytes(), "video/mp4")
    else:
        src = html.escape(_rel(video, page))
    return ["<h2 id=\"video\">Video</h2>", f'<video controls width="640" src="{src}"></video>']


def write_mission_page(mission_dir: str | Path, out: str | Path | None = None) -> Path:
    """Write one mission's self-contained HTML page; returns its path (default MISSION_DIR/report.html)."""
    mdir = Path(mission_dir)
    if not is_mission_dir(mdir):
        raise UserError(f"{mdir}: not a mission directory (no record.json)")
    record = read_record(mdir / "record.json")
    page = Path(out) if out else mdir / PAGE_NAME
    hops = [h for h in record.get("hops") or [] if isinstance(h, dict)]
    terrain = load_terrain(mdir) if (mdir / "config.yaml").is_file() else None
    nav = " · ".join([f'<a href="#{a}">{t}</a>' for a, t in (("summary", "summary"), ("trajectory", "trajectory"),
                                                              ("hops", "hops"), ("timings", "timings"))]
                     + [f'<a href="#hop-{int(h.get("index", 0)):02d}">hop {h.get("index")}</a>' for h in hops]
                     + ['<a href="#video">video</a>'])
    title = (f"hopsim mission: {record.get('scenario')} / {record.get('planner')} / "
             f"{record.get('perception')} / seed {record.get('seed')}")
    parts = [f"<h1>{html.escape(title)}</h1>", f"<p>{nav}</p>", *_summary(record, mdir, page),
             "<h2 id=\"trajectory\">Trajectory</h2>",
             figure(mission_trajectory_plot(record, terrain), "trajectory: top and side view"),
             *_overview(hops), *_timings(hops)]
    parts += [_hop_section(h, mdir / f"hop_{int(h.get('index', 0)):02d}", page) for h in hops]
    parts += _video(mdir, page)
    page.parent.mkdir(parents=True, exist_ok=True)
    page.write_text(document(title, parts, CSS), encoding="utf-8")
    return page
