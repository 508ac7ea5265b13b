"""The point cloud passed from perception to planning (gravity-aligned world frame, z up)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hopsim.atomic import write_failed
from hopsim.errors import UserError


@dataclass(frozen=True)
class PointCloud:
    """Points with unit normals (pointing away from the surface, up-ish) and RGB colours."""

    points: np.ndarray  # (N, 3) float64, m
    normals: np.ndarray  # (N, 3) float64, unit
    colors: np.ndarray  # (N, 3) float64 in [0, 1]

    def __len__(self) -> int:
        return int(self.points.shape[0])

    @staticmethod
    def empty() -> PointCloud:
        z = np.zeros((0, 3))
        return PointCloud(z, z.copy(), z.copy())

    def translated(self, offset: np.ndarray) -> PointCloud:
        return PointCloud(self.points + np.asarray(offset, float), self.normals, self.colors)

    def save_ply(self, path: Path) -> None:
        import open3d as o3d

        pcd = o3d.geometry.PointCloud()
        pcd.points = o3d.utility.Vector3dVector(self.points)
        pcd.normals = o3d.utility.Vector3dVector(self.normals)
        pcd.colors = o3d.utility.Vector3dVector(np.clip(self.colors, 0, 1))
        path.parent.mkdir(parents=True, exist_ok=True)
        if not o3d.io.write_point_cloud(str(path), pcd, write_ascii=False):  # open3d returns False, no errno
            raise write_failed(path, "open3d could not write the point cloud")

    @staticmethod
    def load_ply(path: Path) -> PointCloud:
        """Load a PLY; a missing file, an unreadable one or one without normals is a UserError."""
        import open3d as o3d

        path = Path(path)
        if not path.is_file():
            raise UserError(f"{path}: no such file")
        pcd = o3d.io.read_point_cloud(str(path))
        if len(pcd.points) == 0:
            raise UserError(f"{path}: no points could be read (is it a PLY point cloud?)")
        if not pcd.has_normals():
            raise UserError(f"{path}: the cloud has no normals (nx, ny, nz) -- the planners need them")
        pts = np.asarray(pcd.points, dtype=np.float64)
        nrm = np.asarray(pcd.normals, dtype=np.float64)
        col = np.asarray(pcd.colors, dtype=np.float64) if pcd.has_colors() else np.full_like(pts, 0.5)
        # a point is usable when its position and normal are finite and the normal has a length; the
        # others are dropped here, so no stage meets a NaN (and no numpy warning reaches the user)
        keep = np.isfinite(pts).all(axis=1) & np.isfinite(nrm).all(axis=1) & (np.abs(nrm).sum(axis=1) > 0)
        if not keep.any():
            raise UserError(f"{path}: none of its {len(pts)} points has a finite position and normal")
        return PointCloud(pts[keep], nrm[keep], col[keep])


def cloud_ground(cloud: PointCloud, radius_m: float, min_points: int = 3) -> Callable[[float, float], float]:
    """Ground height from the cloud: ``height(x, y)`` is the median z of the points within ``radius_m``
    horizontally of (x, y), NaN with fewer than ``min_points`` there (the cloud did not see that ground)."""
    from scipy.spatial import cKDTree

    tree = cKDTree(cloud.points[:, :2])

    def height(x: float, y: float) -> float:
        idx = tree.query_ball_point([x, y], radius_m)
        return float(np.median(cloud.points[idx, 2])) if len(idx) >= min_points else float("nan")

    return height
