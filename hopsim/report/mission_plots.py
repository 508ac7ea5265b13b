"""The mission page's trajectory figure: top view over the terrain and side view (height along the path)."""

from __future__ import annotations

from typing import Any

import numpy as np

from hopsim.report.plots import _plt, _png


def _flights(record: dict[str, Any]) -> list[tuple[int, np.ndarray]]:
    """(hop index, [t, x, y, z, ...] trajectory) of each flown hop (a hop that never flew has none)."""
    out = []
    for hop in record.get("hops") or []:
        traj = np.asarray(hop.get("trajectory") or [], dtype=float)
        if traj.ndim == 2 and traj.shape[1] >= 4 and len(traj):
            out.append((int(hop.get("index", len(out))), traj))
    return out


def _ground_under(terrain: Any, xy: np.ndarray) -> np.ndarray:
    """Terrain height at each (x, y), nearest grid cell (the grid is centred, row index = +y)."""
    half, n = terrain.size_m / 2, terrain.n
    idx = np.clip(np.rint((xy + half) / terrain.cell_m).astype(int), 0, n - 1)
    return terrain.heights[idx[:, 1], idx[:, 0]]


def _top_view(ax: Any, plt: Any, record: dict[str, Any], flights: list[tuple[int, np.ndarray]],
              terrain: Any | None) -> None:
    if terrain is not None:
        half = terrain.size_m / 2
        ax.imshow(terrain.heights, origin="lower", extent=(-half, half, -half, half), cmap="terrain")
        for rock in terrain.rocks:
            ax.add_patch(plt.Circle((rock.center[0], rock.center[1]), rock.radius, color="k", alpha=0.45, lw=0))
    for k, (_, traj) in enumerate(flights):
        ax.plot(traj[:, 1], traj[:, 2], "-", color="tab:red", lw=1.2, label="true path" if k == 0 else None)
    hops = record.get("hops") or []
    targets = [h["target"] for h in hops if h.get("target") is not None]
    if targets:
        ax.plot([t[0] for t in targets], [t[1] for t in targets], "x", color="tab:blue", label="targets")
    est = [p for p in [record.get("start")] + [h.get("rest_estimate") for h in hops] if p is not None]
    if est:
        ax.plot([p[0] for p in est], [p[1] for p in est], "o--", color="tab:orange", ms=3, lw=0.8, label="estimate")
    for h in hops:
        if h.get("rest_true") is not None:
            ax.annotate(str(h["index"]), h["rest_true"][:2], fontsize=7, xytext=(3, 3), textcoords="offset points")
    xs, ys = [p[0] for p in est], [p[1] for p in est]
    if record.get("goal"):
        gx, gy = record["goal"]
        ax.add_patch(plt.Circle((gx, gy), record.get("goal_radius_m", 2.0), fill=False, color="gold", lw=2))
        xs.append(gx)
        ys.append(gy)
    if xs:
        ax.set_xlim(min(xs) - 5, max(xs) + 5)
        ax.set_ylim(min(ys) - 5, max(ys) + 5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("top view" + ("" if terrain is not None else " (terrain unavailable)"))
    ax.legend(fontsize=7, loc="upper left")


def _side_view(ax: Any, flights: list[tuple[int, np.ndarray]], terrain: Any | None) -> None:
    """CoG height against the distance flown over the ground (cumulative, horizontal), with the ground under it."""
    s0 = 0.0
    for k, (index, traj) in enumerate(flights):
        step = np.linalg.norm(np.diff(traj[:, 1:3], axis=0), axis=1)
        s = s0 + np.concatenate([[0.0], np.cumsum(step)])
        ax.plot(s, traj[:, 3], "-", color="tab:red", lw=1.2, label="rover CoG" if k == 0 else None)
        if terrain is not None:
            ax.fill_between(s, _ground_under(terrain, traj[:, 1:3]), np.nanmin(terrain.heights), color="tan",
                            alpha=0.6, lw=0, label="ground under the path" if k == 0 else None)
        ax.axvline(s[-1], color="0.6", lw=0.5)
        ax.annotate(f"hop {index}", (s[-1], traj[-1, 3]), fontsize=7, xytext=(-4, 6), textcoords="offset points",
                    ha="right")
        s0 = float(s[-1])
    ax.set_xlabel("distance flown over the ground (m)")
    ax.set_ylabel("height (m)")
    ax.set_title("side view")
    if flights:
        ax.legend(fontsize=7, loc="upper left")


def mission_trajectory_plot(record: dict[str, Any], terrain: Any | None) -> bytes:
    """One PNG: the top view (paths, targets, estimates, goal over the height map) and the side view."""
    plt = _plt()
    fig, (top, side) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [1, 1.3]})
    flights = _flights(record)
    _top_view(top, plt, record, flights, terrain)
    _side_view(side, flights, terrain)
    fig.suptitle(f"{record.get('scenario')} / {record.get('planner')} / {record.get('perception')} / "
                 f"seed {record.get('seed')}: {record.get('status')}")
    fig.tight_layout()
    return _png(fig)
