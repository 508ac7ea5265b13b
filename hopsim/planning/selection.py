"""Stage 4: the selection map and the chosen target (Sec. III-C, Figs. 11-14).

selection = Π_i t_i^(w_i / Σw) over the normalised terms t_i in [0, 1]:
  safety   -- Euclidean distance transform of the safe mask (Fig. 11), divided by its maximum, or,
              with ``safety_saturation_m`` > 0, clipped at that clearance and divided by it;
  angular  -- cosine of the angle between the goal direction and the pixel's direction (Fig. 12);
  distance -- 1 - exp(-g_dist (d - d_min)/(d_max - d_min)) (Eq. 5, Fig. 13), divided by its maximum.
The angular and distance maps are 0 outside [d_min, d_max]; the angular map is also 0 beyond 90°.
With planner.risk (hopsim/planning/risk.py) the hop risk r is scaled to risk per full-length straight
hop, ρ = r·d_max/progress (:func:`per_full_hop_risk`); a fourth factor exp(-w·ρ/max_hop_risk) multiplies
the score (not a weighted term of the mean: its weight is absolute), and a pixel whose ρ exceeds
max_hop_risk is no target (unless none is under it: planner.risk.fallback).

Note on Eq. (4): the printed equation defines cos Θ_h as the distance normalisation of Eq. (5)
again, which contradicts its own text; we implement what the text says (cos of the angle to the
goal direction), which is also what makes Fig. 12 an angular map.

Note on the safety normalisation: dividing by the image maximum (the paper's "normalised") lets one
wide open area devalue every narrower one, e.g. a plateau 4 m across against a valley 20 m across,
although the error ellipse already keeps every safe pixel clear of hazards. Clearance beyond about
half a metre (on top of the ellipse, which is already kept clear) adds little safety, so by default
the term saturates at ``safety_saturation_m``; set it to 0 for the paper's max-normalisation.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from hopsim.numerics import exp, log
from hopsim.planning.config import PlannerConfig
from hopsim.planning.geometry import PolarGrids

TERMS = ("safety", "angular", "distance")


def angular_map(polar: PolarGrids, d_min: float, d_max: float) -> np.ndarray:
    """cos(angle to the goal direction) in the annulus, 0 beyond 90° and outside it."""
    ring = (polar.dist_m >= d_min) & (polar.dist_m <= d_max)
    return np.where(ring, np.clip(polar.cos_goal, 0.0, 1.0), 0.0)


def distance_map(polar: PolarGrids, d_min: float, d_max: float, g_dist: float) -> np.ndarray:
    """Eq. (5) in the annulus, 0 outside it (not yet normalised)."""
    d = polar.dist_m
    ring = (d >= d_min) & (d <= d_max)
    return np.where(ring, 1.0 - exp(-g_dist * (d - d_min) / (d_max - d_min)), 0.0)


def safety_image(safe: np.ndarray) -> np.ndarray:
    """Euclidean distance (px) from each safe pixel to the nearest non-safe one (0 on non-safe)."""
    out = np.zeros(safe.shape, np.float32)
    rows, cols = np.flatnonzero(safe.any(axis=1)), np.flatnonzero(safe.any(axis=0))
    if rows.size == 0:
        return out
    # Only the bounding box of the safe pixels, padded with one non-safe pixel: the nearest
    # non-safe pixel of any safe pixel is inside it (and the map border counts as non-safe).
    r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    win = np.pad(safe[r0:r1, c0:c1], 1, constant_values=False).view(np.uint8)
    out[r0:r1, c0:c1] = cv2.distanceTransform(win, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1]
    return out


def _normalise(a: np.ndarray) -> np.ndarray:
    m = float(np.max(a)) if a.size else 0.0
    return (a / m).astype(np.float32) if m > 0 else np.zeros(a.shape, np.float32)


def _safety_term(dt_px: np.ndarray, polar: PolarGrids, saturation_m: float) -> np.ndarray:
    """The distance transform as a [0, 1] term: max-normalised, or saturated at ``saturation_m``."""
    if saturation_m <= 0:
        return _normalise(dt_px)
    return np.minimum(dt_px * np.float32(polar.px_m / saturation_m), np.float32(1.0))


@dataclass
class Selection:
    """The selection map, its named terms, and the chosen pixel (None when nothing scores > 0)."""

    maps: dict[str, np.ndarray]  # normalised terms t_i, (n, n) float32 in [0, 1]
    log_terms: dict[str, np.ndarray]  # (w_i/Σw)·log t_i; their sum is log(score)
    score: np.ndarray  # (n, n) float32, the weighted geometric mean, 0 on non-safe pixels
    pixel: tuple[int, int] | None  # (row, col) of the maximum
    over_risk_cap: bool = False  # no safe pixel was under planner.risk.max_hop_risk: the best one over it


def select(safe: np.ndarray, polar: PolarGrids, cfg: PlannerConfig,
           static_maps: dict[str, np.ndarray] | None = None, risk: np.ndarray | None = None) -> Selection:
    """Weighted geometric mean of the normalised terms, restricted to safe pixels, and its argmax.

    ``static_maps`` may hold the hop-independent normalised angular/distance maps and their logs
    (``wlog_angular``...): they depend only on the config, as the image is rover-centred and goal-up.
    ``risk`` (the hop-risk image, NaN off the candidates) adds the risk factor and the risk cap.
    """
    static = static_maps or static_terms(polar, cfg)
    maps = {"safety": _safety_term(safety_image(safe), polar, cfg.safety_saturation_m), "angular": static["angular"],
            "distance": static["distance"]}
    weights = _weights(cfg)
    log_terms: dict[str, np.ndarray] = {}
    with np.errstate(divide="ignore"):
        for name in TERMS:
            if weights[name] == 0:  # weight 0 removes the term (no 0·log 0 = NaN)
                log_terms[name] = np.zeros(safe.shape, np.float32)
            elif f"wlog_{name}" in static:  # precomputed for the hop-independent maps
                log_terms[name] = static[f"wlog_{name}"]
            else:
                log_terms[name] = _weighted_log(weights[name], maps[name])
    per_hop = None if risk is None else _risk_term(risk, polar, cfg, maps, log_terms)
    # The geometric mean only on safe pixels: elsewhere the score is 0 by definition.
    score = np.zeros(safe.shape, np.float32)
    score[safe] = exp(sum(t[safe].astype(np.float64) for t in log_terms.values())).astype(np.float32)
    over_cap = False
    if per_hop is not None:
        score, over_cap = _risk_gate(score, per_hop, polar, cfg)
    flat_idx = int(np.argmax(score))  # first maximum in row-major order: deterministic ties
    pixel = None
    if score.flat[flat_idx] > 0:
        pixel = divmod(flat_idx, safe.shape[1])
    return Selection(maps, log_terms, score, pixel, over_cap)


def _risk_term(risk: np.ndarray, polar: PolarGrids, cfg: PlannerConfig, maps: dict[str, np.ndarray],
               log_terms: dict[str, np.ndarray]) -> np.ndarray:
    """Adds the risk maps and the factor exp(-w·ρ/cap) (as a log term); returns ρ (per_full_hop_risk)."""
    r = np.nan_to_num(risk, nan=1.0)
    per_hop = per_full_hop_risk(r, polar, cfg.d_max_m)
    maps["risk"] = np.clip(r, 0.0, 1.0).astype(np.float32)
    maps["risk_per_full_hop"] = np.clip(per_hop, 0.0, 1.0).astype(np.float32)
    log_terms["risk"] = (-cfg.risk.weight / cfg.risk.max_hop_risk * per_hop).astype(np.float32)
    return per_hop


def _risk_gate(score: np.ndarray, per_hop: np.ndarray, polar: PolarGrids,
               cfg: PlannerConfig) -> tuple[np.ndarray, bool]:
    """The score left to the pixels a risk-based target may be: progress toward the goal at least
    ``min_progress_fraction`` of the most any scoring pixel makes (risk never turns the rover sideways: a mission
    that stops advancing ends ``max_hops`` or ``no_safe_target``) and ρ under the cap. With none under the
    cap: planner.risk.fallback keeps the progressing ones (the risk factor still prefers the least risky),
    since refusing ends the mission for certain. Returns (score, over the cap)."""
    moving = score > 0
    if not moving.any():
        return score, False
    progress = progress_m(polar)
    eligible = moving & (progress >= cfg.risk.min_progress_fraction * float(progress[moving].max()))
    capped = np.where(eligible & (per_hop <= cfg.risk.max_hop_risk), score, np.float32(0.0))
    if capped.max(initial=0.0) > 0:
        return capped, False
    return (np.where(eligible, score, np.float32(0.0)) if cfg.risk.fallback else capped), True


MIN_PROGRESS_FRACTION = 0.05  # progress below 5 % of d_max counts as 5 %: a hop across the goal line's normal


def per_full_hop_risk(risk: np.ndarray, polar: PolarGrids, d_max_m: float) -> np.ndarray:
    """A hop's risk per metre of progress toward the goal, times d_max: the risk of a full-length straight
    hop that carried the same risk per metre.

    The mission survives its hops with probability Π(1 − r_i) ≈ exp(−Σ r_i) and covers its distance D
    in about D/Δ hops of progress Δ, so what it must keep low is risk per metre, r/Δ, not the risk of one
    hop: a sideways hop at 0.5 % that gains nothing costs more than a straight one at 1.5 %. (Near the
    goal the mission cuts d_max to the goal's distance, so the scale stays the hop that would reach it.)
    """
    return risk * d_max_m / np.maximum(progress_m(polar), MIN_PROGRESS_FRACTION * d_max_m)


def progress_m(polar: PolarGrids) -> np.ndarray:
    """Each pixel's progress toward the goal, m: its distance along the goal direction (0 beyond 90°)."""
    return polar.dist_m * np.clip(polar.cos_goal, 0.0, 1.0)


def _weighted_log(weight: float, term: np.ndarray) -> np.ndarray:
    """w·log t as float32, computed in float64 by :func:`hopsim.numerics.log`: numpy's float32 log is
    dispatched by processor (AVX2 and baseline results differ in the last bit, which moved the score).
    Only where ``t`` is not 0 (the safety term is 0 on most pixels): the same values, a fraction of the work."""
    out = np.full(term.shape, -np.inf, np.float32)  # w·log 0 (w > 0): a non-safe pixel's safety term
    some = term != 0  # NaN included: it stays NaN, as before
    out[some] = (weight * log(term[some].astype(np.float64))).astype(np.float32)
    return out


def _weights(cfg: PlannerConfig) -> dict[str, float]:
    """w_i / Σw (all zero when every weight is zero: the score is then 1 on every safe pixel)."""
    w = {"safety": cfg.weights.safety, "angular": cfg.weights.angular, "distance": cfg.weights.distance}
    total = sum(w.values())
    return {k: (v / total if total > 0 else 0.0) for k, v in w.items()}


def static_terms(polar: PolarGrids, cfg: PlannerConfig) -> dict[str, np.ndarray]:
    """The normalised angular and distance maps for this config and their weighted logs."""
    out = {"angular": _normalise(angular_map(polar, cfg.d_min_m, cfg.d_max_m)),
           "distance": _normalise(distance_map(polar, cfg.d_min_m, cfg.d_max_m, cfg.g_dist))}
    weights = _weights(cfg)
    with np.errstate(divide="ignore"):
        out.update({f"wlog_{k}": _weighted_log(weights[k], out[k]) for k in ("angular", "distance") if weights[k] > 0})
    return out
