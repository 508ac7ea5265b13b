"""The judge's ground truth: the slope of the bare ground under the rover at rest.

Evaluation code (the simulator's referee), handed to ``hopsim.sim.hop.execute_hop`` as a callable
so that execution never imports the terrain's truth.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hopsim.numerics import norm
from hopsim.terrain.groundtruth import ground_normal
from hopsim.terrain.types import Terrain


def ground_slope_judge(terrain: Terrain, footprint_radius_m: float) -> Callable[[np.ndarray], float]:
    """slope(xyz) in degrees of the least-squares ground plane over the footprint disc at (x, y)."""

    def slope(xyz: np.ndarray) -> float:
        n = np.asarray(ground_normal(terrain, float(xyz[0]), float(xyz[1]), 2.0 * footprint_radius_m), float)
        n = n.ravel()
        return float(np.degrees(np.arccos(np.clip(abs(n[2]) / norm(n), -1.0, 1.0))))

    return slope
