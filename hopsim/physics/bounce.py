"""Where the rover comes to rest after touching down: the bounce model the planner uses.

The paper leaves "a more sophisticated landing error calculation model where the impact speed and
angle are used to predict possible secondary bounces" as future work. hopsim measures it on the
simulator itself (``hopsim.sim.bounce``: Monte Carlo landings of the rover model on rough inclined
planes over impact speed, slope and approach direction) and tabulates, per (impact speed, local
slope), the rest-minus-touchdown displacement along the incoming horizontal direction (mean and
spread) and across it (spread). The spread pools every approach direction relative to the fall
line, since the map gives the slope's magnitude (n_v) but the planner treats its direction as unknown.

With ``planner.ellipse.bounce_aware`` the region the planner keeps clear covers both the touchdown ellipse
and the predicted rest region: along range |μ| + k·√(σ_major² + σ_b,along²), across range
k·√(σ_minor² + σ_b,across²), plus the footprint (a centred kernel, so it also holds the bounce path).

The same landings give the tipping model the risk-based planner uses (``hopsim.planning.risk``): the
probability that a landing on ground of slope s ends with the rover lying tipped,
P(s) = 1/(1 + exp(−(a + b·s))), fitted by maximum likelihood to every landing (all speeds and approach
directions pooled: on the simulator the tip rate depends on the slope and hardly on the impact speed,
2-9 % at 16°, 18-21 % at 20°, 54-62 % at 24°, 0 of 300 below 8°, for 3 m and 6.5 m hops at Mars gravity).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hopsim.numerics import exp


@dataclass(frozen=True)
class BounceModel:
    """Rest-minus-touchdown statistics on a (speed, slope) grid."""

    speeds_mps: np.ndarray  # (S,) impact speeds
    slopes_deg: np.ndarray  # (L,) local ground slopes
    mean_along_m: np.ndarray  # (S, L) mean displacement along the incoming horizontal direction
    std_along_m: np.ndarray  # (S, L)
    std_across_m: np.ndarray  # (S, L)
    tip_logit: np.ndarray  # (2,) (a, b per degree): P(tipped | slope s) = 1/(1 + exp(-(a + b s)))

    def lookup(self, speed_mps: np.ndarray, slope_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(mean along, std along, std across) by bilinear interpolation, clamped to the grid."""
        i, fi = _cell(self.speeds_mps, speed_mps)
        j, fj = _cell(self.slopes_deg, slope_deg)
        out = []
        for t in (self.mean_along_m, self.std_along_m, self.std_across_m):
            low = t[i, j] * (1.0 - fj) + t[i, j + 1] * fj
            high = t[i + 1, j] * (1.0 - fj) + t[i + 1, j + 1] * fj
            out.append(low * (1.0 - fi) + high * fi)
        return out[0], out[1], out[2]

    def tip_probability(self, slope_deg: np.ndarray) -> np.ndarray:
        """P(a landing on ground of this slope ends tipped), float64, same shape as ``slope_deg``."""
        return tip_probability(self.tip_logit, slope_deg)

    def to_dict(self) -> dict[str, list]:
        return {k: np.asarray(getattr(self, k)).tolist() for k in _FIELDS}

    @staticmethod
    def from_dict(raw: dict[str, list]) -> BounceModel:
        return BounceModel(*(np.asarray(raw[k], float) for k in _FIELDS))


_FIELDS = ("speeds_mps", "slopes_deg", "mean_along_m", "std_along_m", "std_across_m", "tip_logit")
_FIT_ITERATIONS = 40  # Newton steps of the two-parameter logistic fit (converged to the last bit well before)
_FIT_RIDGE = 1e-6  # keeps the Hessian invertible when the landings never (or always) tipped


def _cell(grid: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower grid index and fraction of each x in its cell, clamped to the grid (≥ 2 knots)."""
    xc = np.clip(np.asarray(x, float), grid[0], grid[-1])
    i = np.clip(np.searchsorted(grid, xc, side="right") - 1, 0, grid.size - 2)
    return i, (xc - grid[i]) / (grid[i + 1] - grid[i])


def tip_probability(logit: np.ndarray, slope_deg: np.ndarray) -> np.ndarray:
    """The logistic 1/(1 + exp(-(a + b s))), with hopsim.numerics.exp (the same bits on every machine)."""
    z = float(logit[0]) + float(logit[1]) * np.asarray(slope_deg, float)
    return 1.0 / (1.0 + exp(-z))


def fit_tip_logistic(slope_deg: np.ndarray, tipped: np.ndarray) -> np.ndarray:
    """Maximum-likelihood (a, b) of P(tipped | s) = 1/(1 + exp(-(a + b s))) by Newton's method.

    Element-wise arithmetic and np.sum only (hopsim.numerics): a cold build on any machine caches the
    same coefficients. With no tipped landing at all the fit drifts toward P = 0 and stops at the ridge.
    """
    s = np.asarray(slope_deg, float)
    y = np.asarray(tipped, float)
    a, b = 0.0, 0.0
    for _ in range(_FIT_ITERATIONS):
        p = tip_probability(np.array([a, b]), s)
        w = p * (1.0 - p)
        ga, gb = np.sum(y - p) - _FIT_RIDGE * a, np.sum((y - p) * s) - _FIT_RIDGE * b
        haa, hab, hbb = np.sum(w) + _FIT_RIDGE, np.sum(w * s), np.sum(w * s * s) + _FIT_RIDGE
        det = haa * hbb - hab * hab
        if not det > 0:
            break
        a += (hbb * ga - hab * gb) / det
        b += (haa * gb - hab * ga) / det
    return np.array([a, b])


def rest_region(model: BounceModel, speed_mps: np.ndarray, slope_deg: np.ndarray, major_m: np.ndarray,
                minor_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(shift along range, 1-σ rest major, 1-σ rest minor): the predicted rest distribution is the
    touchdown one moved by the mean bounce and widened by its spread."""
    mu, sa, sc = model.lookup(speed_mps, slope_deg)
    return mu, np.sqrt(np.asarray(major_m) ** 2 + sa**2), np.sqrt(np.asarray(minor_m) ** 2 + sc**2)
