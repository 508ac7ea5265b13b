"""The ``protrusion`` planner (the previous method): obstacles stand out of a RANSAC ground plane."""

from __future__ import annotations

import numpy as np

from hopsim.perception.cloud import PointCloud
from hopsim.planning.base import PLANNERS
from hopsim.planning.geometry import MapGeometry
from hopsim.planning.masks import FlatMask, protrusion_flat_mask
from hopsim.planning.pipeline import ImagePlanner
from hopsim.planning.pyramid import PyramidImage
from hopsim.status import PROTRUSION_PLANNER


@PLANNERS.register(PROTRUSION_PLANNER)
class ProtrusionPlanner(ImagePlanner):
    """Landing-site selection on the distance from one ground plane fitted within R of the rover."""

    def flat_mask(self, cloud: PointCloud, pyr: PyramidImage, geom: MapGeometry,
                  position: np.ndarray) -> FlatMask:
        return protrusion_flat_mask(cloud, pyr, geom, position, self.cfg)
