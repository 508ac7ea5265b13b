"""Stage 4a (planner.route.mode = geodesic): the angular term toward the goal through the map.

The paper's angular map (Eq. 4 as its text reads, Fig. 12) scores a pixel by the cosine of its angle to the
straight line to the goal. Where a wall or a drop stands across that line (crater-exit's rim, mesa-goal's
flanks) every hop is drawn toward it. The geodesic mode keeps the term's meaning, "how much of this hop
is progress toward the goal", but measures progress along the best route the map allows.

The rover hops, so a route is a chain of hops between places it can land, not a path over the ground:
on a coarse grid (``cell_m``) a cell is *landable* when at least ``landable_fraction`` of its pixels
are flat (the planner's own flat mask: landing there is what the safe mask will later check in detail),
*unknown* when fewer than a quarter of its pixels have data, and *blocked* otherwise. A hop may go from
any cell to a landable or unknown one d_min..d_max away; its cost is its length (m), plus
``unknown_penalty_m`` into an unknown cell (not seen is not known to be landable). From a cell whose
straight line to the goal crosses no blocked stretch longer than a hop clears (beyond the map's edge
nothing is known: the line is open there), the rest is that straight line. The cost-to-go C (m) is the
cheapest such route (Dijkstra over the hop graph, scipy's csgraph; the same sums on every machine:
additions of float64 in the order the search visits them). What it leaves out: a wall the parabola
cannot clear is overflown if it is narrow (the next hop's own flight-path check still applies).

The term at a ring pixel p at distance d: t(p) = clip((C(rover) - C(p)) / d, 0, 1), the fraction of the
hop that shortens the route. On open ground C is the straight-line distance, and t the fraction of the hop
that is progress toward the goal: cos(angle to the goal) for a distant goal, the paper's term (a sideways
hop toward a goal 20 m away makes less progress than its cosine says: at 45° and 7 m, 0.59 against 0.71).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from hopsim.planning.config import RouteConfig
from hopsim.planning.geometry import PolarGrids

UNKNOWN_BELOW = 0.25  # a cell with data on fewer than this fraction of its pixels is unknown ground
LANDABLE, UNKNOWN, BLOCKED = 0, 1, 2


@dataclass(frozen=True)
class Route:
    """The cost-to-go of every map pixel (m, inf where no route) and the geodesic angular term."""

    cost_to_go_m: np.ndarray  # (n, n) float64, each pixel's straight line to the goal plus its cell's detour
    start_cost_m: float  # the same from the rover (its straight line plus its cell's detour)
    angular: np.ndarray  # (n, n) float32 in [0, 1], 0 outside d_min..d_max
    cell_class: np.ndarray  # (m, m) int8: LANDABLE / UNKNOWN / BLOCKED


def cell_classes(flat: np.ndarray, valid: np.ndarray, cell_px: int, landable_fraction: float) -> np.ndarray:
    """(m, m) classes of the coarse cells (``cell_px`` top-level pixels a side; a partial last cell counts
    its missing pixels as unseen)."""
    n = flat.shape[0]
    m = -(-n // cell_px)
    pad = m * cell_px - n

    def frac(mask: np.ndarray) -> np.ndarray:
        a = np.pad(mask.astype(np.float64), ((0, pad), (0, pad)))
        return a.reshape(m, cell_px, m, cell_px).mean(axis=(1, 3))

    seen, good = frac(valid), frac(flat & valid)
    out = np.full((m, m), BLOCKED, np.int8)
    out[good >= landable_fraction] = LANDABLE
    out[seen < UNKNOWN_BELOW] = UNKNOWN
    return out


def _hop_offsets(cell_m: float, d_min: float, d_max: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(di, dj, length m) of every cell offset a hop can make, in a fixed order."""
    r = int(np.floor(d_max / cell_m))
    di, dj = np.mgrid[-r : r + 1, -r : r + 1]
    length = np.hypot(di, dj) * cell_m
    keep = (length >= d_min) & (length <= d_max)
    return di[keep], dj[keep], length[keep]


def _straight_m(m: int, goal_ij: np.ndarray, cell_m: float) -> np.ndarray:
    """(m, m) straight-line distance (m) from each cell's centre to the goal."""
    ii, jj = np.mgrid[0:m, 0:m]
    return np.hypot(ii + 0.5 - goal_ij[0], jj + 0.5 - goal_ij[1]) * cell_m


def _longest_blocked_m(classes: np.ndarray, goal_ij: np.ndarray, cell_m: float) -> np.ndarray:
    """(m²,) the longest run of blocked cells (m) on each cell centre's straight line to the goal, sampled every
    half cell up to the goal or the map's edge."""
    m = classes.shape[0]
    ii, jj = np.divmod(np.arange(m * m), m)
    start = np.stack([ii + 0.5, jj + 0.5], axis=1)
    delta = goal_ij[None, :] - start
    length = np.hypot(delta[:, 0], delta[:, 1])
    unit = delta / np.maximum(length, 1e-9)[:, None]
    t = np.arange(0.0, 2.0 * m, 0.5)  # the diagonal of the grid, in cells
    pts = start[:, None, :] + unit[:, None, :] * t[None, :, None]
    ri, ci = np.floor(pts[..., 0]).astype(np.int64), np.floor(pts[..., 1]).astype(np.int64)
    inside = (ri >= 0) & (ri < m) & (ci >= 0) & (ci < m) & (t[None, :] <= length[:, None])
    blocked = inside & (classes[np.clip(ri, 0, m - 1), np.clip(ci, 0, m - 1)] == BLOCKED)
    idx = np.arange(t.size)
    last_open = np.maximum.accumulate(np.where(blocked, -1, idx), axis=1)
    run = np.where(blocked, idx - last_open, 0)
    return run.max(axis=1) * 0.5 * cell_m


def cost_to_go(classes: np.ndarray, cell_m: float, goal_ij: np.ndarray, d_min: float, d_max: float,
               unknown_penalty_m: float) -> np.ndarray:
    """(m, m) route length (m) from each cell's centre to the goal (``goal_ij``: its position in cell units,
    row and column, may lie outside the grid); inf where no route leaves the cell."""
    m = classes.shape[0]
    n_cells = m * m
    sink = n_cells
    ii, jj = np.divmod(np.arange(n_cells), m)
    straight = _straight_m(m, goal_ij, cell_m).ravel()
    # A cell whose straight line to the goal crosses no blocked stretch a hop cannot clear goes straight on
    # (beyond the map's edge nothing is known, so the line is open there); the others need a detour.
    exits = np.flatnonzero(_longest_blocked_m(classes, goal_ij, cell_m) <= d_max - cell_m)
    # Reversed edges (the search runs from the goal's sink): target -> source with the cost of source -> target.
    rows, cols, costs = [np.full(exits.size, sink)], [exits], [straight[exits]]
    target_ok = classes.ravel() != BLOCKED
    extra = np.where(classes.ravel() == UNKNOWN, unknown_penalty_m, 0.0)
    for di, dj, length in zip(*_hop_offsets(cell_m, d_min, d_max), strict=True):
        ti, tj = ii + di, jj + dj
        ok = (ti >= 0) & (ti < m) & (tj >= 0) & (tj < m)
        src = np.flatnonzero(ok)
        tgt = ti[ok] * m + tj[ok]
        good = target_ok[tgt]
        src, tgt = src[good], tgt[good]
        rows.append(tgt)
        cols.append(src)
        costs.append(length + extra[tgt])
    graph = csr_matrix((np.concatenate(costs), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(n_cells + 1, n_cells + 1))
    dist = dijkstra(graph, directed=True, indices=sink)
    return dist[:n_cells].reshape(m, m)


def geodesic_angular(flat: np.ndarray, valid: np.ndarray, polar: PolarGrids, goal_distance_m: float,
                     d_min: float, d_max: float, cfg: RouteConfig) -> Route:
    """The geodesic angular term on the planner's image (rover-centred, goal up at ``goal_distance_m``)."""
    n = flat.shape[0]
    cell_px = max(1, round(cfg.cell_m / polar.px_m))
    cell_m = cell_px * polar.px_m
    classes = cell_classes(flat, valid, cell_px, cfg.landable_fraction)
    half_cells = n / 2.0 / cell_px
    goal_ij = np.array([half_cells - goal_distance_m / cell_m, half_cells])  # image up is the goal
    cells = cost_to_go(classes, cell_m, goal_ij, d_min, d_max, cfg.unknown_penalty_m)
    detour = cells - _straight_m(classes.shape[0], goal_ij, cell_m)  # 0 where the line is open
    # Each pixel: its own straight line plus its cell's detour (a cell's size of error in the detour only).
    d, g = polar.dist_m, goal_distance_m
    straight_px = np.sqrt(np.maximum(d * d + g * g - 2.0 * d * g * polar.cos_goal, 0.0))
    per_px = straight_px + np.repeat(np.repeat(detour, cell_px, axis=0), cell_px, axis=1)[:n, :n]
    centre = int(half_cells)
    start = g + float(detour[centre, centre])
    ring = (d >= d_min) & (d <= d_max)
    with np.errstate(invalid="ignore"):
        gain = np.where(ring & np.isfinite(per_px), (start - per_px) / np.where(d > 0, d, 1.0), 0.0)
    if not np.isfinite(start):
        gain = np.zeros_like(gain)
    return Route(per_px, start, np.clip(gain, 0.0, 1.0).astype(np.float32), classes)
