"""Why a perfect-map hop of ``hopsim dispersion`` failed: when, how, what it hit, where it rested.

Evaluation code: it reads the simulator's truth (the terrain's rocks, the judge's ground slope) to
explain an outcome after the hop; nothing here reaches the planner.

Phases count ground contacts: ``flight`` is before the first touchdown, ``first impact`` is the ground
phase that touchdown began (sliding and rolling after it included), ``bounce k`` the ground phase
after the k-th bounce, ``at rest`` the final position (a slope too steep to stand on). An event's time
places it: the rock face struck hardest for a collision, the first trajectory sample past the tip limit
for ``tipped``.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from hopsim.mjcf_names import ROCK_GEOM_PREFIX
from hopsim.status import COLLISION, OUT_OF_BOUNDS, PHYSICS_ERROR, TIME_LIMIT, TIPPED, UNSAFE_LANDING
from hopsim.terrain.groundtruth import ground_height

# Outcomes that end a mission after the planner chose a target (stuck launches are retried: they are
# counted as failed launches, not here).
FAILURE_OUTCOMES = (COLLISION, TIPPED, UNSAFE_LANDING, OUT_OF_BOUNDS, TIME_LIMIT, PHYSICS_ERROR)
TIME_EPS_S = 1e-6  # an event at a ground phase's first step belongs to that phase
FOOTPRINT_PROBE_M = 0.1  # diameter of the disc probed in the plan's flat map at touchdown and rest


def phase_of(t_s: float, contact_times_s: tuple[float, ...] | list[float]) -> str:
    """The phase of a hop an event at ``t_s`` (s after release) fell in, from the ground phases' starts."""
    if not np.isfinite(t_s):
        return "unknown"
    if not contact_times_s or t_s < contact_times_s[0] - TIME_EPS_S:
        return "flight"
    k = bisect.bisect_right(list(contact_times_s), t_s + TIME_EPS_S) - 1
    return "first impact" if k == 0 else f"bounce {k}"


def first_tip_time_s(trajectory: np.ndarray, max_tip_deg: float) -> float:
    """First time (s after release) the body's up axis was more than ``max_tip_deg`` from vertical in the
    (t, x, y, z, qw, qx, qy, qz) trajectory samples; NaN when it never was."""
    if len(trajectory) == 0:
        return float("nan")
    qx, qy = trajectory[:, 5], trajectory[:, 6]
    tilt = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (qx * qx + qy * qy), -1.0, 1.0)))
    over = np.flatnonzero(tilt > max_tip_deg)
    return float(trajectory[over[0], 0]) if over.size else float("nan")


def _rock_hit(terrain: Any, model: mujoco.MjModel, geom: int, in_ellipse_r: Callable[[np.ndarray], float],
              ) -> dict[str, Any] | None:
    """The rock behind a rock-face contact: its index, size, height above the ground and where it lies
    in the planned ellipse (normalised radius of its centre, 1-σ units)."""
    if geom < 0:
        return None
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom) or ""
    if not name.startswith(ROCK_GEOM_PREFIX):
        return None
    index = int(name[len(ROCK_GEOM_PREFIX):])
    rock = terrain.rocks[index]
    centre = np.asarray(rock.center, float)
    base = float(ground_height(terrain, np.array([centre[0]]), np.array([centre[1]]))[0])
    return {"rock": index, "radius_m": float(rock.radius),
            "height_m": float(np.max(rock.vertices[:, 2]) - base),
            "centre": centre.tolist(), "centre_r": in_ellipse_r(centre)}


def flat_in_plan(plan: Any, xy: np.ndarray, radius_m: float) -> bool | None:
    """Whether the plan's flat-area map (``maps["flat"]``: the landing-surface criterion, before the
    ellipse) called every pixel within ``radius_m`` of ``xy`` flat; None without such a map there."""
    geom, flat = getattr(plan, "geometry", None), getattr(plan, "maps", {}).get("flat")
    if geom is None or flat is None:
        return None
    u, v = geom.world_to_pixel(float(xy[0]), float(xy[1]))
    r_px = max(radius_m / geom.px_m, 0.5)
    rows, cols = np.mgrid[int(v - r_px):int(v + r_px) + 1, int(u - r_px):int(u + r_px) + 1]
    inside = ((rows + 0.5 - v) ** 2 + (cols + 0.5 - u) ** 2 <= r_px**2) & (rows >= 0) & (cols >= 0) & (
        rows < flat.shape[0]) & (cols < flat.shape[1])
    if not inside.any():
        return None
    return bool(flat[rows[inside], cols[inside]].all())


def failure_entry(hop: Any, *, plan: Any, terrain: Any, model: mujoco.MjModel, max_tip_deg: float, scale_k: float,
                  touchdown_r: float, rest_r: float, in_ellipse_r: Callable[[np.ndarray], float],
                  judge_slope: Callable[[np.ndarray], float]) -> dict[str, Any] | None:
    """When and how a flown hop failed (None for a hop that did not): the ``failure`` of its line.

    ``scale_k`` is the cleared ellipse's radius in 1-σ units (the planner's confidence); ``touchdown_r``
    and ``rest_r`` are the normalised radii of touchdown (planned ellipse) and rest (predicted rest region).
    ``planner_map`` says whether the plan's own flat-area map had called the rock that was struck, and the
    touchdown and rest points, flat: a hazard the map missed, or one it saw that the hop still met.
    """
    if not hop.launched or hop.outcome not in FAILURE_OUTCOMES:
        return None
    if hop.outcome == COLLISION:
        event_t = hop.rock_impact_time_s
    elif hop.outcome == TIPPED:
        event_t = first_tip_time_s(hop.trajectory, max_tip_deg)
    else:
        event_t = float("nan")
    phase = "at rest" if hop.outcome == UNSAFE_LANDING else phase_of(event_t, hop.ground_contact_times_s)
    inside = bool(touchdown_r <= scale_k)
    touchdown_slope = float(judge_slope(hop.touchdown_true))
    rest_ok = bool(np.all(np.isfinite(hop.rest_true)))
    hit = _rock_hit(terrain, model, hop.rock_impact_geom, in_ellipse_r) if hop.rock_impact_speed_mps > 0 else None
    footprint = 0.5 * FOOTPRINT_PROBE_M
    planner_map = {
        "hit_rock_flat": flat_in_plan(plan, np.asarray(hit["centre"]), hit["radius_m"]) if hit else None,
        "touchdown_flat": flat_in_plan(plan, hop.touchdown_true, footprint),
        "rest_flat": flat_in_plan(plan, hop.rest_true, footprint) if rest_ok else None,
    }
    return {
        "outcome": hop.outcome,
        "phase": phase,
        "event_time_s": None if not np.isfinite(event_t) else float(event_t),
        "touchdown_in_ellipse": inside,
        "touchdown_r": float(touchdown_r),
        "touchdown_slope_deg": touchdown_slope,
        "n_bounces": int(hop.n_bounces),
        "hit": hit,
        "planner_map": planner_map,
        "rock_impact_speed_mps": float(hop.rock_impact_speed_mps),
        "rest": {"position": hop.rest_true.tolist() if rest_ok else None,
                 "tilt_deg": _finite(hop.rest_tilt_deg), "slope_deg": _finite(hop.rest_slope_deg),
                 "support_slope_deg": _finite(hop.support_slope_deg), "on_rock": bool(hop.resting_on_rock),
                 "r": _finite(rest_r), "in_rest_region": bool(np.isfinite(rest_r) and rest_r <= scale_k),
                 "distance_from_touchdown_m": _finite(float(np.hypot(*(hop.rest_true[:2] - hop.touchdown_true[:2]))))},
        "cause": f"{hop.outcome}, {phase}, touchdown {'inside' if inside else 'outside'} the ellipse"
                 + _rock_clause(planner_map["hit_rock_flat"] if hop.outcome == COLLISION else None),
    }


def _rock_clause(rock_flat: bool | None) -> str:
    return "" if rock_flat is None else (", rock called flat by the map" if rock_flat else ", rock marked by the map")


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def summarise_failures(hops: list[dict[str, Any]]) -> dict[str, Any]:
    """Per-hop risk and the breakdown of failed hops by cause, outcome × phase, and touchdown in/out."""
    flown = [h for h in hops if h["launched"]]
    failed = [h["failure"] for h in flown if h.get("failure")]
    by_phase: dict[str, dict[str, int]] = {}
    causes: dict[str, int] = {}
    for f in failed:
        by_phase.setdefault(f["outcome"], {})
        by_phase[f["outcome"]][f["phase"]] = by_phase[f["outcome"]].get(f["phase"], 0) + 1
        causes[f["cause"]] = causes.get(f["cause"], 0) + 1
    hits = [f["hit"] for f in failed if f["outcome"] == COLLISION and f["hit"]]
    seen = [f["planner_map"]["hit_rock_flat"] for f in failed if f["outcome"] == COLLISION and f.get("planner_map")]
    return {
        "n_failed": len(failed),
        "per_hop_risk": len(failed) / len(flown) if flown else None,
        "by_outcome_and_phase": by_phase,
        "touchdown_in_ellipse": {"inside": sum(f["touchdown_in_ellipse"] for f in failed),
                                 "outside": sum(not f["touchdown_in_ellipse"] for f in failed)},
        "causes": dict(sorted(causes.items(), key=lambda kv: (-kv[1], kv[0]))),
        "collision_rock_height_m": sorted(round(h["height_m"], 3) for h in hits),
        "collision_rock_centre_r": sorted(round(h["centre_r"], 2) for h in hits),
        # did the plan's flat-area map call the struck rock flat (missed) or not (marked)?
        "collision_rock_in_map": {"missed": sum(v is True for v in seen), "marked": sum(v is False for v in seen),
                                  "outside the map": sum(v is None for v in seen)},
    }
