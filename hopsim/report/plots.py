"""The report's figures, each returned as PNG bytes (the HTML embeds them as base64)."""

from __future__ import annotations

import io
import logging
from pathlib import Path
from typing import Any

import numpy as np

from hopsim.batch.compare import ALL, Comparison
from hopsim.status import (
    COLLISION,
    CRASHED,
    MAX_HOPS,
    NO_SAFE_TARGET,
    OUT_OF_BOUNDS,
    PERCEPTION_FAILED,
    PHYSICS_ERROR,
    STUCK,
    SUCCESS,
    TIME_LIMIT,
    TIMEOUT,
    TIPPED,
    UNSAFE_LANDING,
)

log = logging.getLogger(__name__)
COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
STATUS_COLORS = {SUCCESS: "tab:green", COLLISION: "tab:red", UNSAFE_LANDING: "tab:orange",
                 TIPPED: "tab:purple", NO_SAFE_TARGET: "tab:gray", MAX_HOPS: "tab:olive",
                 PERCEPTION_FAILED: "tab:cyan", OUT_OF_BOUNDS: "tab:brown", PHYSICS_ERROR: "tab:pink",
                 TIME_LIMIT: "peru", STUCK: "navy", CRASHED: "black", TIMEOUT: "dimgray"}


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    _plt().close(fig)
    return buf.getvalue()


def _color(planners: list[str], p: str) -> str:
    return COLORS[planners.index(p) % len(COLORS)]


def success_plot(c: Comparison) -> bytes:
    """Grouped bars of success rate per scenario and planner, with the Wilson 95 % interval."""
    plt = _plt()
    groups = [s for s in [*c.scenarios, ALL] if any(r.scenario == s for r in c.rows)]
    fig, ax = plt.subplots(figsize=(max(5, 1.6 * len(groups) * max(1, len(c.planners)) / 2 + 2), 4))
    width = 0.8 / max(1, len(c.planners))
    for j, p in enumerate(c.planners):
        xs, ys, lo, hi = [], [], [], []
        for i, s in enumerate(groups):
            r = next((r for r in c.rows if r.scenario == s and r.planner == p), None)
            if r is None or not r.n:
                continue
            xs.append(i + (j - (len(c.planners) - 1) / 2) * width)
            ys.append(r.success_rate)
            lo.append(r.success_rate - r.ci_low)
            hi.append(r.ci_high - r.success_rate)
        ax.bar(xs, ys, width, yerr=[lo, hi], capsize=3, label=p, color=_color(c.planners, p))
    ax.set_xticks(range(len(groups)), groups, rotation=15)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate (reached goal)")
    ax.set_title("Success rate with 95 % Wilson interval")
    ax.legend()
    fig.tight_layout()
    return _png(fig)


def failure_plot(c: Comparison) -> bytes:
    """Stacked fraction of every mission status per (scenario, planner)."""
    plt = _plt()
    rows = [r for r in c.rows if r.scenario != ALL and r.n]
    statuses = [SUCCESS, *c.statuses]
    fig, ax = plt.subplots(figsize=(max(5, 0.7 * len(rows) + 3), 4))
    bottom = np.zeros(len(rows))
    for s in statuses:
        vals = np.array([(r.successes if s == SUCCESS else r.failures.get(s, 0)) / r.n for r in rows])
        ax.bar(range(len(rows)), vals, bottom=bottom, label=s, color=STATUS_COLORS.get(s))
        bottom += vals
    ax.set_xticks(range(len(rows)), [f"{r.scenario}\n{r.planner}" for r in rows], fontsize=7)
    ax.set_ylabel("fraction of missions")
    ax.set_title("Mission outcomes")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    return _png(fig)


def hops_plot(c: Comparison, missions: list[dict[str, Any]]) -> bytes:
    """Histogram of hops to goal (successful missions), one panel per scenario."""
    plt = _plt()
    n = max(1, len(c.scenarios))
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n + 1, 3), squeeze=False, sharey=True)
    top = max([m["n_hops"] for m in missions if m["success"]] or [1])
    bins = np.arange(0.5, top + 1.5)
    for ax, s in zip(axes[0], c.scenarios or [""], strict=False):
        for p in c.planners:
            vals = [m["n_hops"] for m in missions if m["scenario"] == s and m["planner"] == p and m["success"]]
            if vals:
                ax.hist(vals, bins=bins, alpha=0.55, label=p, color=_color(c.planners, p))
        ax.set_title(s, fontsize=9)
        ax.set_xlabel("hops to goal")
    axes[0][0].set_ylabel("missions")
    if axes[0][-1].get_legend_handles_labels()[0]:  # no successes yet: no histogram, no legend
        axes[0][-1].legend(fontsize=7)
    fig.tight_layout()
    return _png(fig)


def load_terrain(mission_dir: Path) -> Any | None:
    """Regenerate a mission's terrain from its config.yaml; None (logged) if that is not possible."""
    try:
        import yaml

        from hopsim.config import scenario_from_dict
        from hopsim.terrain.generators import generate_terrain

        cfg = scenario_from_dict(yaml.safe_load((mission_dir / "config.yaml").read_text()), "config.yaml")
        return generate_terrain(cfg.terrain, cfg.seed)
    except Exception as exc:  # the report must not fail because a colleague's module is missing or changed
        log.warning("terrain for %s not regenerated (%s); plotting trajectories only", mission_dir, exc)
        return None


def trajectory_plot(scenario: str, seed: int, records: dict[str, dict[str, Any]], planners: list[str],
                    terrain: Any | None) -> bytes:
    """Every planner's true path for one (scenario, seed) over the terrain height map."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    if terrain is not None:
        half = terrain.size_m / 2
        im = ax.imshow(terrain.heights, origin="lower", extent=(-half, half, -half, half), cmap="terrain")
        fig.colorbar(im, ax=ax, label="height (m)", shrink=0.8)
        for rock in getattr(terrain, "rocks", ()):
            ax.add_patch(plt.Circle((rock.center[0], rock.center[1]), rock.radius, color="k", alpha=0.4, lw=0))
    xs: list[float] = []
    ys: list[float] = []
    goal = None
    for p in planners:
        rec = records.get(p)
        if rec is None:
            continue
        col = _color(planners, p)
        path = [np.asarray(h["trajectory"], dtype=float) for h in rec.get("hops", []) if h.get("trajectory")]
        for k, traj in enumerate(path):
            if traj.ndim == 2 and traj.shape[1] >= 3:
                ax.plot(traj[:, 1], traj[:, 2], "-", color=col, lw=1.2, label=f"{p}: {rec['status']}" if k == 0
                        else None)
                xs += traj[:, 1].tolist()
                ys += traj[:, 2].tolist()
        rests = [h["rest_true"] for h in rec.get("hops", []) if h.get("rest_true")]
        if rests:
            ax.plot([r[0] for r in rests], [r[1] for r in rests], "o", color=col, ms=3)
        if not path:
            ax.plot([], [], "-", color=col, label=f"{p}: {rec['status']}")
        goal = rec.get("goal") or goal
        if rec.get("start"):
            ax.plot(rec["start"][0], rec["start"][1], "k^", ms=7)
            xs.append(rec["start"][0])
            ys.append(rec["start"][1])
    if goal:
        radius = next((r.get("goal_radius_m") for r in records.values() if r.get("goal_radius_m")), 2.0)
        ax.add_patch(plt.Circle((goal[0], goal[1]), radius, fill=False, color="gold", lw=2))
        xs.append(goal[0])
        ys.append(goal[1])
    if xs:  # a square window around start, goal and paths, so the terrain context is visible
        half = max(max(xs) - min(xs), max(ys) - min(ys)) / 2 + 5.0
        cx, cy = (max(xs) + min(xs)) / 2, (max(ys) + min(ys)) / 2
        ax.set_xlim(cx - half, cx + half)
        ax.set_ylim(cy - half, cy + half)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{scenario}, seed {seed}" + ("" if terrain is not None else " (terrain unavailable)"))
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return _png(fig)
