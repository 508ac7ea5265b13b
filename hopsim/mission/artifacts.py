"""Per-hop artefacts (frames, cloud, plan figures) and the mission's top-down trajectory plot."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from hopsim.perception.cloud import PointCloud
from hopsim.planning.base import PlanResult
from hopsim.planning.plan_record import write_plan_json
from hopsim.render.frames import FrameSet
from hopsim.status import NORMAL_PLANNER, PROTRUSION_PLANNER
from hopsim.terrain.types import Terrain


def save_hop_artifacts(hop_dir: Path, *, plan: PlanResult, cloud: PointCloud | None, frames: FrameSet | None,
                       position: np.ndarray, goal: np.ndarray, comparison: tuple[Any, ...] | None = None) -> None:
    """Write what a user inspects after a hop; ``position``/``goal``: where the plan was made, toward what.

    ``comparison`` = (scenario, plan context, the cloud planned on, position, goal): with it, the
    Fig. 15-style side-by-side of both planners' flat masks on that same cloud is written too.
    """
    hop_dir.mkdir(parents=True, exist_ok=True)
    if frames is not None:
        frames.save(hop_dir / "frames")
    if cloud is not None and len(cloud) > 0:
        cloud.save_ply(hop_dir / "cloud.ply")
    figures: list[Path] = []
    if plan.maps:
        from hopsim.planning.figures import write_plan_figures

        figures = write_plan_figures(plan, hop_dir / "plan")
    write_plan_json(hop_dir, plan, position, goal, figures)
    if comparison is not None and plan.maps:
        from hopsim.planning.figures import write_comparison_figure

        scenario, ctx, planned_on, position, goal = comparison
        cfgs = [scenario.planner.model_copy(update={"name": name}) for name in (PROTRUSION_PLANNER, NORMAL_PLANNER)]
        write_comparison_figure(planned_on, position, goal, cfgs, hop_dir / "plan" / "fig15_comparison.png", ctx)


def write_trajectory_plot(terrain: Terrain, record: dict[str, Any], path: Path) -> None:
    """Top-down plot of the true and estimated path over the terrain's height map."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    half = terrain.size_m / 2
    fig, ax = plt.subplots(figsize=(7, 6))
    im = ax.imshow(terrain.heights, origin="lower", extent=(-half, half, -half, half), cmap="terrain")
    fig.colorbar(im, ax=ax, label="height (m)")
    for rock in terrain.rocks:
        ax.add_patch(plt.Circle((rock.center[0], rock.center[1]), rock.radius, color="k", alpha=0.5, lw=0))
    hops = record["hops"]
    for h in hops:
        traj = np.asarray(h.get("trajectory", []))  # a no_safe_target hop never flew
        if len(traj):
            ax.plot(traj[:, 1], traj[:, 2], "-", color="tab:red", lw=1)
        if h.get("target") is not None:
            ax.plot(h["target"][0], h["target"][1], "x", color="tab:blue")
    est = [record["start"]] + [h["rest_estimate"] for h in hops if "rest_estimate" in h]
    ax.plot([p[0] for p in est], [p[1] for p in est], "o--", color="tab:orange", ms=3, lw=0.8, label="estimate")
    gx, gy = record["goal"]
    ax.add_patch(plt.Circle((gx, gy), record["goal_radius_m"], fill=False, color="gold", lw=2))
    ax.plot([], [], "-", color="tab:red", label="true path")
    ax.plot([], [], "x", color="tab:blue", label="targets")
    xs = [record["start"][0], gx] + [p[0] for p in est]
    ys = [record["start"][1], gy] + [p[1] for p in est]
    pad = 6.0
    ax.set_xlim(min(xs) - pad, max(xs) + pad)
    ax.set_ylim(min(ys) - pad, max(ys) + pad)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{record['scenario']} / {record['planner']} / seed {record['seed']}: {record['status']}")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
