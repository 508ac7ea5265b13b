"""One gravity-aligned map of every flight, in the rover's own estimated world frame.

Representation: the flights' clouds themselves (points with normals and colours, voxel-thinned by
perception), tiled in 2-D cells of ``mapping.cell_m``. A new flight replaces, cell by cell, what older
flights put there; cells it did not see keep their older points. Why points and not a height grid or a
TSDF: the planners, user planners included, already read a cloud (their pyramid bins it at the
resolution each level needs), so the fused map reaches every criterion through the documented
``plan(cloud, ...)`` interface unchanged; a rock's overhang or a wall keeps its 3-D normals, which a
height grid would flatten; and a cell never mixes two flights, so the relative position error between
two flights (Δs per landing, corrected by ICP in vision) shows only at the edge of a flight's region,
never as a step inside one cell.

Per point the map keeps the hop whose flight saw it, how many flights have seen its cell, and the 1-σ
position uncertainty of that hop's placement (the rover's own figure; it grows with dead reckoning).
Memory is bounded twice: a square window of ``mapping.window_m`` around the rover, and ``max_points``,
beyond which the oldest flights' points go first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hopsim.mapping.config import MapConfig
from hopsim.perception.cloud import PointCloud

BYTES_PER_POINT = 3 * 3 * 8 + 4 + 4 + 4  # points, normals, colours (float64); hop, observations (int32), sigma


@dataclass(frozen=True)
class FusedMap:
    """The map: a cloud and, per point, its flight, its cell's observation count and its placement σ."""

    cloud: PointCloud
    hop: np.ndarray  # (N,) int32: the hop whose flight saw the point
    observations: np.ndarray  # (N,) int32: flights that have seen the point's cell, this one included
    sigma_m: np.ndarray  # (N,) float32: 1-σ horizontal position uncertainty of that hop's placement, m

    def __len__(self) -> int:
        return len(self.cloud)

    @staticmethod
    def empty() -> FusedMap:
        return FusedMap(PointCloud.empty(), np.zeros(0, np.int32), np.zeros(0, np.int32), np.zeros(0, np.float32))

    @property
    def nbytes(self) -> int:
        c = self.cloud
        return int(c.points.nbytes + c.normals.nbytes + c.colors.nbytes + self.hop.nbytes
                   + self.observations.nbytes + self.sigma_m.nbytes)

    def hops(self) -> list[int]:
        """The hops whose flights still have points in the map, ascending."""
        return [int(h) for h in np.unique(self.hop)]


def cell_keys(points: np.ndarray, cell_m: float) -> np.ndarray:
    """(N,) int64 key of each point's 2-D cell (exact integer arithmetic after one floor)."""
    ij = np.floor(points[:, :2] / cell_m).astype(np.int64)
    return (ij[:, 0] << 32) + (ij[:, 1] & 0xFFFFFFFF)


def _subset(m: FusedMap, keep: np.ndarray) -> FusedMap:
    c = m.cloud
    return FusedMap(PointCloud(c.points[keep], c.normals[keep], c.colors[keep]), m.hop[keep],
                    m.observations[keep], m.sigma_m[keep])


def _concat(a: FusedMap, b: FusedMap) -> FusedMap:
    ca, cb = a.cloud, b.cloud
    cloud = PointCloud(np.concatenate([ca.points, cb.points]), np.concatenate([ca.normals, cb.normals]),
                       np.concatenate([ca.colors, cb.colors]))
    return FusedMap(cloud, np.concatenate([a.hop, b.hop]), np.concatenate([a.observations, b.observations]),
                    np.concatenate([a.sigma_m, b.sigma_m]))


def _seen_before(old: FusedMap, old_keys: np.ndarray, new_keys: np.ndarray) -> np.ndarray:
    """Per new point: how many flights had seen its cell before (0 for a new cell)."""
    if len(old) == 0:
        return np.zeros(len(new_keys), np.int32)
    order = np.argsort(old_keys, kind="stable")
    sorted_keys, sorted_obs = old_keys[order], old.observations[order]
    idx = np.clip(np.searchsorted(sorted_keys, new_keys), 0, len(sorted_keys) - 1)
    return np.where(sorted_keys[idx] == new_keys, sorted_obs[idx], 0).astype(np.int32)


def _bounded(m: FusedMap, center_xy: np.ndarray, cfg: MapConfig) -> FusedMap:
    """The window around ``center_xy``; then, over ``max_points``, the oldest flights' points go first."""
    inside = np.all(np.abs(m.cloud.points[:, :2] - center_xy) <= cfg.window_m, axis=1)
    if not inside.all():
        m = _subset(m, inside)
    if len(m) > cfg.max_points:
        order = np.argsort(-m.hop.astype(np.int64), kind="stable")  # newest first, flight order kept
        m = _subset(m, np.sort(order[:cfg.max_points]))
    return m


def fuse_flight(current: FusedMap, flight: PointCloud, hop: int, sigma_m: float, center_xy: np.ndarray,
                cfg: MapConfig) -> FusedMap:
    """The map with ``flight`` (this hop's cloud, already placed in the rover's world frame) fused in.

    ``sigma_m`` is the rover's 1-σ position uncertainty of the flight's placement; ``center_xy`` where
    the rover now believes it is (the window's centre).
    """
    center = np.asarray(center_xy, float)[:2]
    new_keys = cell_keys(flight.points, cfg.cell_m)
    old_keys = cell_keys(current.cloud.points, cfg.cell_m)
    seen = _seen_before(current, old_keys, new_keys)
    kept = _subset(current, ~np.isin(old_keys, new_keys))  # cells the new flight did not see
    n = len(flight)
    added = FusedMap(flight, np.full(n, hop, np.int32), seen + 1, np.full(n, sigma_m, np.float32))
    return _bounded(_concat(kept, added), center, cfg)
