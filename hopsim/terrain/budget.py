"""The memory budget of one world, estimated from the terrain config before anything is built.

A mission process holds one world (terrain arrays, the rocks' meshes in Python and in MuJoCo,
the albedo texture and its float intermediates). A batch runs one process per worker; the budget
(2 GiB per worker) lets 2 workers and the parent fit with room to spare on a 24 GiB, 2-core machine.
The per-item costs were measured (peak RSS over the baseline, build_world included, 2026-12-16):
3354 rocks took 890 MB, a 4096² texture 870 MB, a 1025² height grid 71 MB.
"""

from __future__ import annotations

from dataclasses import dataclass

from hopsim.errors import UserError
from hopsim.terrain.config import TerrainConfig

BUDGET_BYTES = 2 * 1024**3  # per worker process
BASELINE_BYTES = 150 * 1024**2  # interpreter, numpy, MuJoCo, an empty world
ROCK_BYTES = 280 * 1024  # per rock: trimesh hull, MuJoCo mesh and its convex hull, geom
TEXTURE_PX_BYTES = 56  # per texel: uint8 RGB plus the float64 noise layers it is made from
CELL_BYTES = 120  # per height-grid cell (68 measured): heights, ground truth, hfield; margin for the masks


@dataclass(frozen=True)
class WorldEstimate:
    rocks: int
    rock_bytes: int
    texture_bytes: int
    cell_bytes: int

    @property
    def total(self) -> int:
        return BASELINE_BYTES + self.rock_bytes + self.texture_bytes + self.cell_bytes


def estimate_world(cfg: TerrainConfig) -> WorldEstimate:
    """Expected rocks (density × the area they are placed on, as terrain/rocks.py does) and bytes."""
    side = max(0.0, cfg.size_m - 2 * cfg.rocks.max_radius_m)
    rocks = int(cfg.rocks.density * side * side)
    return WorldEstimate(rocks, rocks * ROCK_BYTES, cfg.texture_px**2 * TEXTURE_PX_BYTES,
                         cfg.resolution**2 * CELL_BYTES)


def check_budget(cfg: TerrainConfig, source: str = "config") -> None:
    """One-line UserError naming the field that dominates when the world would exceed the budget."""
    est = estimate_world(cfg)
    if est.total <= BUDGET_BYTES:
        return
    parts = {
        "terrain.rocks.density": (est.rock_bytes, f"{est.rocks} rocks on {cfg.size_m:g} m"),
        "terrain.texture_px": (est.texture_bytes, f"a {cfg.texture_px}² texture"),
        "terrain.resolution": (est.cell_bytes, f"a {cfg.resolution}² height grid"),
    }
    field, (_, what) = max(parts.items(), key=lambda kv: kv[1][0])
    raise UserError(f"{source}: {field}: the world would need ~{est.total / 1024**3:.1f} GiB ({what}; with "
                    f"terrain.size_m {cfg.size_m:g}), over the {BUDGET_BYTES / 1024**3:g} GiB per-worker budget")
