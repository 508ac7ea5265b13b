"""Where the rover comes to rest after touching down: the bounce model the planner uses.

The paper leaves "a more sophisticated landing error calculation model where the impact speed and
angle are used to predict possible secondary bounces" as future work. hopsim measures it on the
simulator itself (``hopsim.sim.bounce``: Monte Carlo landings of the rover model on rough inclined
planes over impact speed, slope and approach direction) and tabulates, per (impact speed, local
slope), the rest-minus-touchdown displacement along the incoming horizontal direction (mean and
spread) and across it (spread). That spread pools every approach direction relative to the fall
line (the binary bounce-aware region, which reads the slope's magnitude only).

The risk planner reads the slope's direction too (the map's height gradient), and the same landings
give the directional model: displacement = a·u + b·g + residual, u the incoming horizontal direction,
g the downhill one, fitted by least squares per (speed, slope); the residual is a core and a tail
(``_core_and_tail``). On a 14-20° plane the rover rolls
downhill whichever way it came in (b = 0.3-4 m), so most of the pooled spread is that drift, not
scatter: at Moon gravity and 14° the residual's RMS is 0.7/0.9 m (along/across) against 1.1/1.2 pooled.

With ``planner.ellipse.bounce_aware`` the region the planner keeps clear covers both the touchdown ellipse
and the predicted rest region: along range |μ| + k·√(σ_major² + σ_b,along²), across range
k·√(σ_minor² + σ_b,across²), plus the footprint (a centred kernel, so it also holds the bounce path).

The same landings give the tipping model the risk-based planner uses (``hopsim.planning.risk``): the
probability that a landing at impact speed v on ground of slope s ends with the rover at rest and
tipped, P(s, v) = 1/(1 + exp(−(a + b·s + c·v))), fitted by maximum likelihood to every landing that came
to rest (approach directions pooled). Slow landings tip more (c < 0): at Mars gravity on 14° planes 4 of
24 two-metre hops tipped and 3 of 48 longer ones; a slide still going after 15 s is no tip (on real ground
it stops where the slope eases; the risk map weighs where it slides to).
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
    tip_logit: np.ndarray  # (3,) (a, b per °, c per m/s): P(tipped | s, v) = 1/(1 + exp(-(a + b s + c v)))
    # the directional model (module docstring): displacement = a u + b g + residual
    drift_along_m: np.ndarray  # (S, L) a: along the incoming direction
    drift_downhill_m: np.ndarray  # (S, L) b: down the fall line (0 on level ground)
    core_m: np.ndarray  # (S, L) 1-σ per axis of the residual's core (from its median)
    tail_fraction: np.ndarray  # (S, L) the fraction of landings beyond 3 core σ (a long roll, a big bounce)
    tail_m: np.ndarray  # (S, L) 1-σ per axis of those (their RMS distance / √2)

    def lookup(self, speed_mps: np.ndarray, slope_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(mean along, std along, std across), pooled over approach directions, by bilinear interpolation
        clamped to the grid."""
        return self._interp((self.mean_along_m, self.std_along_m, self.std_across_m), speed_mps, slope_deg)

    def lookup_directional(self, speed_mps: np.ndarray, slope_deg: np.ndarray) -> tuple[np.ndarray, ...]:
        """(drift along, drift downhill, core σ, tail fraction, tail σ), interpolated alike."""
        return self._interp((self.drift_along_m, self.drift_downhill_m, self.core_m, self.tail_fraction, self.tail_m),
                            speed_mps, slope_deg)

    def _interp(self, tables: tuple[np.ndarray, ...], speed_mps: np.ndarray,
                slope_deg: np.ndarray) -> tuple[np.ndarray, ...]:
        i, fi = grid_cell(self.speeds_mps, speed_mps)
        j, fj = grid_cell(self.slopes_deg, slope_deg)
        out = []
        for t in tables:
            low = t[i, j] * (1.0 - fj) + t[i, j + 1] * fj
            high = t[i + 1, j] * (1.0 - fj) + t[i + 1, j + 1] * fj
            out.append(low * (1.0 - fi) + high * fi)
        return tuple(out)

    def tip_probability(self, slope_deg: np.ndarray, speed_mps: np.ndarray | float) -> np.ndarray:
        """P(a landing at this impact speed on ground of this slope ends tipped), float64, broadcast."""
        return tip_probability(self.tip_logit, slope_deg, speed_mps)

    def to_dict(self) -> dict[str, list]:
        return {k: np.asarray(getattr(self, k)).tolist() for k in _FIELDS}

    @staticmethod
    def from_dict(raw: dict[str, list]) -> BounceModel:
        return BounceModel(*(np.asarray(raw[k], float) for k in _FIELDS))


_FIELDS = ("speeds_mps", "slopes_deg", "mean_along_m", "std_along_m", "std_across_m", "tip_logit",
           "drift_along_m", "drift_downhill_m", "core_m", "tail_fraction", "tail_m")
RAYLEIGH_MEDIAN = 1.1774100225154747  # √(2 ln 2): the median distance of a unit 2-D Gaussian
TAIL_CORE_SIGMAS = 3.0
_FIT_ITERATIONS = 40  # Newton steps of the logistic fit (converged to the last bit well before)
_FIT_RIDGE = 1e-6  # keeps the Hessian invertible when the landings never (or always) tipped


def grid_cell(grid: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower grid index and fraction of each x in its cell, clamped to the grid (≥ 2 knots)."""
    xc = np.clip(np.asarray(x, float), grid[0], grid[-1])
    i = np.clip(np.searchsorted(grid, xc, side="right") - 1, 0, grid.size - 2)
    return i, (xc - grid[i]) / (grid[i + 1] - grid[i])


def tip_probability(logit: np.ndarray, slope_deg: np.ndarray, speed_mps: np.ndarray | float) -> np.ndarray:
    """The logistic 1/(1 + exp(-(a + b s + c v))), with hopsim.numerics.exp (the same bits on every machine)."""
    s, v = np.asarray(slope_deg, float), np.asarray(speed_mps, float)
    z = float(logit[0]) + float(logit[1]) * s + float(logit[2]) * v
    return 1.0 / (1.0 + exp(-z))


@dataclass(frozen=True)
class LandingCell:
    """The statistics of one (speed, slope) cell's landings."""

    mean_along_m: float
    std_along_m: float
    std_across_m: float
    drift_along_m: float
    drift_downhill_m: float
    core_m: float
    tail_fraction: float
    tail_m: float


def _along_across(d: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return d[:, 0] * u[:, 0] + d[:, 1] * u[:, 1], d[:, 1] * u[:, 0] - d[:, 0] * u[:, 1]


def fit_landing_cell(incoming: np.ndarray, displacement: np.ndarray, downhill: np.ndarray | None) -> LandingCell:
    """Pooled and directional statistics of (N, 2) rest-minus-touchdown displacements of landings that
    came in along the (N, 2) unit directions ``incoming``; ``downhill`` the plane's unit fall line (None
    on level ground: no drift term). Least squares by the 2 × 2 normal equations, element-wise
    arithmetic and np.sum only (the same table on every machine)."""
    u = np.asarray(incoming, float)
    d = np.asarray(displacement, float)
    if u.shape[0] == 0:
        return LandingCell(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    along, across = _along_across(d, u)
    mean_along = float(np.sum(along) / along.size)
    pooled = (mean_along, float(np.sqrt(np.sum((along - mean_along) ** 2) / along.size)),
              float(np.sqrt(np.sum(across**2) / across.size)))
    a, b = mean_along, 0.0
    g_b = np.zeros_like(d)
    if downhill is not None:
        g = np.asarray(downhill, float)
        ug = u[:, 0] * g[0] + u[:, 1] * g[1]
        n, s_ug = float(u.shape[0]), float(np.sum(ug))
        rhs_u, rhs_g = float(np.sum(along)), float(np.sum(d[:, 0] * g[0] + d[:, 1] * g[1]))
        det = n * n - s_ug * s_ug  # [[n, Σu·g], [Σu·g, n]]: u and g are unit vectors
        if det > 1e-9 * n * n:
            a, b = (n * rhs_u - s_ug * rhs_g) / det, (n * rhs_g - s_ug * rhs_u) / det
        g_b = np.broadcast_to(b * g, d.shape)
    residual = d - a * u - g_b
    core, fraction, tail = _core_and_tail(np.sqrt(residual[:, 0] ** 2 + residual[:, 1] ** 2))
    return LandingCell(*pooled, float(a), float(b), core, fraction, tail)


def _core_and_tail(distance: np.ndarray) -> tuple[float, float, float]:
    """(core σ, tail fraction, tail σ) per axis of 2-D residual distances: the residual is heavy-tailed
    (at Mars gravity and 7°, 23 of 24 landings of a 7 m hop end within 1.3 m of the drift, one 6.9 m
    away; its RMS, 1.1 m, describes neither). The core σ is the median distance over the Rayleigh
    median √(2 ln 2); landings beyond 3 core σ form the tail (1 % of a Gaussian's)."""
    core = float(np.median(distance)) / RAYLEIGH_MEDIAN
    far = distance > TAIL_CORE_SIGMAS * core
    if not far.any():
        return core, 0.0, 0.0
    return core, float(np.sum(far)) / distance.size, float(np.sqrt(np.sum(distance[far] ** 2) / (2.0 * np.sum(far))))


def _solve3(h: np.ndarray, g: np.ndarray) -> np.ndarray | None:
    """h⁻¹ g for a symmetric positive definite 3 × 3 by Cramer's rule (element-wise: the same bits everywhere)."""
    def det(m: np.ndarray) -> float:
        return float(m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
                     - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
                     + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]))
    d = det(h)
    if not d > 0:
        return None
    out = np.empty(3)
    for i in range(3):
        m = h.copy()
        m[:, i] = g
        out[i] = det(m) / d
    return out


def fit_tip_logistic(slope_deg: np.ndarray, speed_mps: np.ndarray, tipped: np.ndarray) -> np.ndarray:
    """Maximum-likelihood (a, b, c) of P(tipped | s, v) = 1/(1 + exp(-(a + b s + c v))) by Newton's method.

    The impact speed is in because the landings say so: on a 14° plane a 2 m hop tips 3-4 times in 24 and
    a 7 m hop 0-2 times (the slower rover pivots over its pads instead of sliding). Element-wise arithmetic
    and np.sum only (hopsim.numerics): a cold build on any machine caches the same coefficients. With no
    tipped landing at all the fit drifts toward P = 0 and stops at the ridge.
    """
    x = np.stack([np.ones(np.size(slope_deg)), np.asarray(slope_deg, float), np.asarray(speed_mps, float)])
    y = np.asarray(tipped, float)
    beta = np.zeros(3)
    for _ in range(_FIT_ITERATIONS):
        p = tip_probability(beta, x[1], x[2])
        w = p * (1.0 - p)
        grad = np.array([np.sum((y - p) * x[i]) for i in range(3)]) - _FIT_RIDGE * beta
        hess = np.array([[np.sum(w * x[i] * x[j]) for j in range(3)] for i in range(3)]) + _FIT_RIDGE * np.eye(3)
        step = _solve3(hess, grad)
        if step is None:
            break
        beta = beta + step
    return beta


def rest_region(model: BounceModel, speed_mps: np.ndarray, slope_deg: np.ndarray, major_m: np.ndarray,
                minor_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(shift along range, 1-σ rest major, 1-σ rest minor): the predicted rest distribution is the
    touchdown one moved by the mean bounce and widened by its spread."""
    mu, sa, sc = model.lookup(speed_mps, slope_deg)
    return mu, np.sqrt(np.asarray(major_m) ** 2 + sa**2), np.sqrt(np.asarray(minor_m) ** 2 + sc**2)
