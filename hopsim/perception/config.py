"""Perception parameters (owned by hopsim/perception)."""

from __future__ import annotations

from typing import Literal

from hopsim.configbase import Section, param


class PerceptionConfig(Section):
    """How the rover sees: ground-truth depth (oracle) or monocular vision (SfM + dense)."""

    mode: Literal["oracle", "vision"] = param("oracle", unit="name", doc="perception pipeline")
    normal_radius_m: float = param(0.5, unit="m", doc="PCA neighbourhood for normals (footprint scale)", gt=0)
    voxel_m: float = param(0.05, unit="m", doc="voxel size the cloud is thinned to", gt=0)
    max_range_m: float = param(25.0, unit="m", doc="points farther than this from the camera are dropped", gt=0)
