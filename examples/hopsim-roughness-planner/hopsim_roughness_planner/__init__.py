"""An example user planner for hopsim: the normal method plus a local-roughness test.

A pixel is a landing surface where its vertical normal component passes the slope test (n_v ≥ cos α,
the paper's method) AND the height range within ``planner.options.window_m`` of it stays under
``planner.options.max_step_m``: small steps and rock edges that averaged normals smooth over count
as obstacles. Everything else (ellipse, flight-path check, selection) is hopsim's pipeline,
inherited from :class:`hopsim.planning.pipeline.ImagePlanner`. Interface: docs/planners.md.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from hopsim.perception.cloud import PointCloud
from hopsim.planning.geometry import MapGeometry
from hopsim.planning.masks import FlatMask, normal_flat_mask
from hopsim.planning.pipeline import ImagePlanner
from hopsim.planning.pyramid import PyramidImage


class RoughnessPlanner(ImagePlanner):
    """Flat = slope below α and height range below ``max_step_m`` (default 0.08 m) over ``window_m``
    (default 0.25 m)."""

    def flat_mask(self, cloud: PointCloud, pyr: PyramidImage, geom: MapGeometry, position: np.ndarray) -> FlatMask:
        slope_ok = normal_flat_mask(pyr, self.cfg).flat
        opts = self.cfg.options
        max_step, window = float(opts.get("max_step_m", 0.08)), float(opts.get("window_m", 0.25))
        size = max(round(window / geom.px_m) | 1, 3)  # odd window, px
        h = np.where(pyr.valid, pyr.height, np.nan).astype(np.float64)
        hi = ndimage.maximum_filter(np.nan_to_num(h, nan=-np.inf), size=size)
        lo = ndimage.minimum_filter(np.nan_to_num(h, nan=np.inf), size=size)
        smooth = np.isfinite(hi - lo) & (hi - lo <= max_step)
        flat = slope_ok & smooth
        rough = float((slope_ok & ~smooth).mean())
        return FlatMask(flat, {"flat_fraction": float(flat.mean()), "rough_fraction": rough})
