"""Landing-site planner parameters (owned by hopsim/planning)."""

from __future__ import annotations

from hopsim.configbase import Section, param


class SelectionWeights(Section):
    """Exponents of the weighted geometric mean that forms the selection map."""

    safety: float = param(1.0, unit="-", doc="weight of the distance-transform (safety) image", ge=0)
    angular: float = param(1.0, unit="-", doc="weight of the angular gradient map", ge=0)
    distance: float = param(1.0, unit="-", doc="weight of the distance gradient map", ge=0)


class PlannerConfig(Section):
    """Landing-point selection (paper Section III)."""

    name: str = param("normal", unit="name", doc="registered planner: normal, protrusion or blind")
    max_slope_deg: float = param(20.0, unit="deg", doc="α: steepest slope the rover may land on", gt=0, lt=90)
    d_min_m: float = param(2.0, unit="m", doc="minimum hop distance", gt=0)
    d_max_m: float = param(7.0, unit="m", doc="maximum hop distance", gt=0)
    g_dist: float = param(3.0, unit="-", doc="gain of the distance gradient map (Eq. 5)", gt=0)
    weights: SelectionWeights = param(SelectionWeights, unit="-", doc="selection-map weights")
    pyramid_levels: tuple[int, ...] = param((100, 200, 400, 800), unit="px", doc="variable-resolution image sides")
    map_margin: float = param(1.2, unit="-", doc="map half-width as a multiple of d_max", ge=1)
