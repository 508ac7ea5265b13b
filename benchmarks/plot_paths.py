"""Both planners' paths on one seed of one scenario, over the terrain's shaded relief.

    python benchmarks/plot_paths.py RUN_DIR SCENARIO SEED [--out FIG.png] [--planners normal,protrusion]

Reads each planner's ``missions/SCENARIO/PLANNER/seed_SEED/record.json`` (true touchdown and rest
points, the flight trajectories) and rebuilds the scenario's terrain for the relief (same seed, cached).
"""

from __future__ import annotations

import hopsim  # noqa: F401  # before numpy: it pins numpy's SIMD dispatch (hopsim/dispatch.py)

# isort: split

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from hopsim.config import load_scenario
from hopsim.terrain.generators import generate_terrain

COLOURS = {"normal": "tab:blue", "protrusion": "tab:red"}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir")
    ap.add_argument("scenario")
    ap.add_argument("seed", type=int)
    ap.add_argument("--planners", default="normal,protrusion")
    ap.add_argument("--out", default=None)
    ap.add_argument("--half-m", type=float, default=None, help="half-width of the plotted window (default: fit)")
    args = ap.parse_args()
    cfg = load_scenario(args.scenario, [f"seed={args.seed}"])
    terrain = generate_terrain(cfg.terrain, cfg.seed)
    half = terrain.size_m / 2
    z = terrain.heights  # row index = +y
    gy, gx = np.gradient(z, terrain.size_m / (z.shape[0] - 1))
    shade = np.clip(0.6 - 0.4 * (gx - gy) / np.hypot(1.0, np.hypot(gx, gy)), 0, 1)
    fig, ax = plt.subplots(figsize=(7, 6.2))
    im = ax.imshow(z, origin="lower", extent=(-half, half, -half, half), cmap="terrain", alpha=0.85)
    ax.imshow(shade, origin="lower", extent=(-half, half, -half, half), cmap="gray", alpha=0.35)
    fig.colorbar(im, ax=ax, label="height (m)", shrink=0.8)
    pts = [np.array([cfg.start.x_m, cfg.start.y_m]), np.array([cfg.goal.x_m, cfg.goal.y_m])]
    for planner in args.planners.split(","):
        path = Path(args.run_dir) / "missions" / args.scenario / planner / f"seed_{args.seed}" / "record.json"
        rec = json.loads(path.read_text())
        colour = COLOURS.get(planner, "k")
        for h in rec["hops"]:
            traj = np.asarray(h.get("trajectory") or [], float)
            if traj.ndim == 2 and traj.shape[1] >= 4:  # rows: t, x, y, z, quaternion
                xy = traj[:, 1:3]
                ax.plot(xy[:, 0], xy[:, 1], "-", color=colour, lw=0.8, alpha=0.7)
            if h.get("rest_true") is not None:
                rest = np.asarray(h["rest_true"], float)
                ax.plot(*rest[:2], "o", color=colour, ms=4)
                pts.append(rest[:2])
        ax.plot([], [], "-o", color=colour, label=f"{planner}: {rec['status']} ({rec['n_hops']} hops)")
    ax.add_patch(plt.Circle((cfg.goal.x_m, cfg.goal.y_m), cfg.goal.radius_m, fill=False, color="k", lw=1.5))
    ax.plot(cfg.start.x_m, cfg.start.y_m, "k^", ms=8, label="start")
    ax.plot(cfg.goal.x_m, cfg.goal.y_m, "k*", ms=10, label="goal")
    span = np.array(pts)
    lo, hi = span.min(axis=0) - 4, span.max(axis=0) + 4
    if args.half_m:
        lo, hi = -np.full(2, args.half_m), np.full(2, args.half_m)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{args.scenario}, seed {args.seed} (oracle)")
    ax.legend(loc="best", fontsize=8)
    out = Path(args.out or f"{args.run_dir}/paths-{args.scenario}-seed{args.seed}.png")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
