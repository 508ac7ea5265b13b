"""Map parameters (owned by hopsim/mapping)."""

from __future__ import annotations

from typing import Literal

from hopsim.configbase import Section, param

LAST_FLIGHT = "last_flight"
FUSED = "fused"
MapMode = Literal["last_flight", "fused"]


class MapConfig(Section):
    """What the planner plans on: the last flight's cloud (the paper), or every flight fused into one map."""

    mode: MapMode = param(
        FUSED, unit="name",
        doc="'fused' (the default since 2026-12-25): each hop plans on one map of every flight so far, cell by "
            "cell the newest flight that saw the cell (hopsim/mapping/fused.py); 'last_flight': on the cloud of "
            "its last flight (the paper; the legacy and paper presets)")
    cell_m: float = param(
        0.1, unit="m", gt=0, le=1.0,
        doc="fusion cell: a newer flight replaces an older one's points cell by cell (never mixes two flights "
            "in a cell, whose relative position error would show as a step); below the planner's coarsest "
            "pixel (0.17 m at the defaults)")
    window_m: float = param(
        25.0, unit="m", gt=0,
        doc="half-side of the square window around the rover's position estimate the map keeps (3.0 d_max: "
            "every cell a hop may plan on, with its flight path, and the ground behind for ICP)")
    max_points: int = param(
        1_500_000, unit="points", ge=1000,
        doc="hard bound on the map: beyond it the oldest flights' points go first (84 bytes a point: "
            "126 MB at the default; a 12-hop oracle mission stays far below, docs/results.md)")
