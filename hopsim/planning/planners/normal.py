"""The ``normal`` planner (the paper's proposed method): flat where n_v >= cos α."""

from __future__ import annotations

import numpy as np

from hopsim.perception.cloud import PointCloud
from hopsim.planning.base import PLANNERS
from hopsim.planning.geometry import MapGeometry
from hopsim.planning.masks import FlatMask, normal_flat_mask
from hopsim.planning.pipeline import ImagePlanner
from hopsim.planning.pyramid import PyramidImage
from hopsim.status import NORMAL_PLANNER


@PLANNERS.register(NORMAL_PLANNER)
class NormalPlanner(ImagePlanner):
    """Landing-site selection on the vertical normal component (Sec. III)."""

    def flat_mask(self, cloud: PointCloud, pyr: PyramidImage, geom: MapGeometry,
                  position: np.ndarray) -> FlatMask:
        return normal_flat_mask(pyr, self.cfg)
