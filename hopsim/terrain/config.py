"""Terrain generator parameters (owned by hopsim/terrain)."""

from __future__ import annotations

from hopsim.configbase import Section, param


class RockConfig(Section):
    """Rocks scattered on the ground, sizes drawn from an exponential size-frequency law."""

    density: float = param(0.08, unit="1/m^2", ge=0, le=10,
                           doc="mean number of rocks per square metre (the world's memory budget, "
                               "hopsim/terrain/budget.py, bounds density × area further)")
    mean_radius_m: float = param(0.15, unit="m", doc="mean of the exponential radius distribution", gt=0)
    min_radius_m: float = param(0.05, unit="m", doc="rocks smaller than this are not placed", gt=0)
    max_radius_m: float = param(0.8, unit="m", doc="largest rock radius drawn", gt=0)
    burial_fraction: float = param(0.3, unit="-", doc="fraction of the radius buried below ground", ge=0, le=0.9)
    roughness: float = param(0.2, unit="-", doc="relative radial noise of the noisy sphere", ge=0, le=0.6)
    flattening: float = param(
        0.3, unit="-", doc="max relative shortening of a rock's minor axes (0 = round)", ge=0, le=0.7
    )
    start_clear_radius_m: float = param(
        1.0, unit="m", doc="no rock reaches within this distance of the start point (0, 0)", ge=0
    )


class CraterConfig(Section):
    """Bowl-shaped craters with raised rims (used by the crater_field generator)."""

    count: int = param(8, unit="-", doc="number of craters", ge=0, le=200)
    min_diameter_m: float = param(3.0, unit="m", doc="smallest rim-to-rim diameter", gt=0)
    max_diameter_m: float = param(8.0, unit="m", doc="largest rim-to-rim diameter", gt=0)
    depth_ratio: float = param(0.15, unit="-", doc="bowl depth below the surroundings / diameter", ge=0, le=0.4)
    rim_ratio: float = param(0.04, unit="-", doc="rim height above the surroundings / diameter", ge=0, le=0.2)
    start_clearance_m: float = param(2.0, unit="m", doc="crater rims stay this far from the start", ge=0)
    spread_m: float = param(22.0, unit="m", doc="crater centres lie within ±spread in x and y", gt=0)


class PlateauConfig(Section):
    """The valley/plateau scene of the paper's Figs. 3 and 15 (valley_plateau generator).

    The plateau top is a wedge starting at x = edge_x_m, widening toward +x, with steep front and side
    flanks; behind it a gentle ramp leads back down toward the goal. The valley floor (z = 0)
    continues sideways until the valley walls at |y| > valley_half_width_m.
    """

    height_m: float = param(2.0, unit="m", doc="plateau height above the valley floor", gt=0)
    edge_x_m: float = param(5.0, unit="m", doc="x of the plateau's near edge (top of the front flank)", gt=0)
    length_m: float = param(7.0, unit="m", doc="plateau top extent along +x", gt=0)
    half_width_m: float = param(1.5, unit="m", doc="plateau half-width at its near edge", gt=0)
    spread_deg: float = param(25.0, unit="deg", doc="half-angle at which the plateau widens toward +x", ge=0, lt=80)
    flank_slope_deg: float = param(38.0, unit="deg", doc="slope of the front and side flanks", gt=0, lt=80)
    back_slope_deg: float = param(9.0, unit="deg", doc="slope of the ramp beyond the plateau", gt=0, lt=80)
    valley_half_width_m: float = param(13.0, unit="m", doc="|y| where the valley walls start", gt=0)
    wall_height_m: float = param(3.0, unit="m", doc="height the valley walls rise to", ge=0)
    wall_slope_deg: float = param(15.0, unit="deg", doc="slope of the valley walls", gt=0, lt=80)


class InclineConfig(Section):
    """A uniform slope through the start (incline generator), e.g. to reproduce launches from a slope.

    Heights are z = tan(slope_deg)·(x·cos(azimuth_deg) + y·sin(azimuth_deg)): the plane rises toward
    azimuth_deg (counter-clockwise from +x), falls toward azimuth_deg + 180° and passes through the
    start at z(0, 0) = 0. It is an exact plane (no edge taper, no roughness) unless add_roughness is set.
    """

    slope_deg: float = param(10.0, unit="deg", doc="inclination of the plane from horizontal", ge=0, lt=60)
    azimuth_deg: float = param(
        0.0, unit="deg", doc="uphill direction, counter-clockwise from +x", allow_inf_nan=False
    )
    add_roughness: bool = param(
        False, unit="bool",
        doc="add terrain.roughness_m fractal roughness (terrain.roughness_wavelength_m) on top of the plane; "
            "off by default so the plane is exact",
    )


class DemConfig(Section):
    """A real elevation grid (dem generator): an imported ``terrains/*.npz`` sets the large-scale shape.

    The terrain square (terrain.size_m) is cut from the grid around (center_x_m, center_y_m) of the
    grid's frame (+x along columns, +y toward row 0 = north; ``hopsim terrain info`` prints the
    extent); that point becomes the world origin and height z = 0 there. Fractal roughness
    (terrain.roughness_m) adds the sub-cell detail the grid cannot resolve.
    """

    path: str = param(
        "apollo15", unit="name",
        doc="grid name in terrains/ (e.g. mars-hirise) or a .npz path, relative to the scenario file's folder, "
            "else to the working directory",
    )
    center_x_m: float | None = param(None, unit="m", doc="grid-frame x of the world origin (default: grid centre)")
    center_y_m: float | None = param(None, unit="m", doc="grid-frame y of the world origin (default: grid centre)")
    vertical_exaggeration: float = param(1.0, unit="-", doc="heights relative to the origin are scaled by this",
                                         gt=0, le=10)
    smooth_sigma_cells: float = param(
        1.0, unit="cells",
        doc="Gaussian σ (grid cells) applied before interpolation to quantised grids only (z_step_m > 0), so "
            "grey-level steps do not become ledges; 0 = off", ge=0, le=10,
    )


class MesaConfig(Section):
    """A flat-topped mesa on a level plain (mesa generator): the goal sits on top, flanks are steeper than α.

    The top is a disc of top_radius_m (its outline wobbles by up to outline_wobble_m) at height_m above the
    plain z = 0; the flanks fall at flank_slope_deg to the plain.
    """

    height_m: float = param(1.0, unit="m", doc="top above the plain", gt=0)
    center_x_m: float = param(20.0, unit="m", doc="x of the top's centre")
    center_y_m: float = param(0.0, unit="m", doc="y of the top's centre")
    top_radius_m: float = param(5.0, unit="m", doc="mean radius of the flat top (to the top of the flank)", gt=0)
    flank_slope_deg: float = param(35.0, unit="deg", doc="slope of the flanks", gt=0, lt=80)
    outline_wobble_m: float = param(0.5, unit="m", doc="largest radial deviation of the top's outline from a "
                                    "circle (seeded low harmonics)", ge=0)


class TerracedCraterConfig(Section):
    """A crater whose floor holds the start, its wall slumped into benches (terraced_crater generator).

    The floor (radius floor_radius_m) is at z = 0, the plain outside at depth_m, the rim crest at depth_m +
    rim_height_m. The climb floor -> crest is split into bench_count + 1 equal risers, evenly spaced over
    the wall; a riser's slope is gentle_slope_deg within gentle_half_width_deg of gentle_azimuth_deg and
    steep_slope_deg elsewhere (smooth in between); outside, the rim decays as (R/r)^3 to the plain.
    """

    floor_radius_m: float = param(5.5, unit="m", doc="radius of the level floor", gt=0)
    rim_radius_m: float = param(14.0, unit="m", doc="radius of the rim crest", gt=0)
    depth_m: float = param(1.5, unit="m", doc="floor below the surrounding plain", gt=0)
    rim_height_m: float = param(0.3, unit="m", doc="rim crest above the surrounding plain", ge=0)
    bench_count: int = param(1, unit="-", doc="benches between the floor and the rim crest", ge=0, le=10)
    gentle_slope_deg: float = param(17.0, unit="deg", doc="riser slope in the gentle sector", gt=0, lt=80)
    steep_slope_deg: float = param(30.0, unit="deg", doc="riser slope elsewhere", gt=0, lt=80)
    gentle_azimuth_deg: float = param(0.0, unit="deg", doc="centre of the gentle sector, counter-clockwise "
                                      "from +x")
    gentle_half_width_deg: float = param(70.0, unit="deg", doc="half-width of the gentle sector (the slope "
                                         "changes over the next 20 deg)", ge=0, le=180)


class TerraceConfig(Section):
    """A hillside of level benches rising toward +x (terraces generator), straight along y.

    The plain z = 0 holds the start up to first_riser_x_m; then riser_count risers of riser_height_m at
    riser_slope_deg, each followed by a level bench of bench_width_m (the last bench runs on to the edge).
    """

    first_riser_x_m: float = param(5.5, unit="m", doc="x where the first riser starts", gt=0)
    riser_count: int = param(4, unit="-", doc="number of risers", ge=1, le=20)
    riser_height_m: float = param(0.5, unit="m", doc="height of each riser", gt=0)
    riser_slope_deg: float = param(35.0, unit="deg", doc="slope of the risers", gt=0, lt=80)
    bench_width_m: float = param(4.3, unit="m", doc="level width of each bench between risers", gt=0)


class TerrainConfig(Section):
    """Procedural height field: hills, valleys, plateaus, craters and fractal roughness, plus rocks."""

    generator: str = param("rolling", unit="name", doc="registered terrain generator name")
    size_m: float = param(60.0, unit="m", doc="side length of the square terrain (≤ 1 km; rocks and texture "
                          "are bounded further by the memory budget)", gt=1, le=1000)
    resolution: int = param(257, unit="cells", doc="height-grid samples per side", ge=17, le=2049)
    hill_height_m: float = param(2.0, unit="m", doc="amplitude of the large-scale hills", ge=0)
    hill_wavelength_m: float = param(20.0, unit="m", doc="typical horizontal scale of hills", gt=0)
    roughness_m: float = param(0.05, unit="m", doc="amplitude of the fractal small-scale roughness", ge=0)
    roughness_wavelength_m: float = param(
        4.0, unit="m", doc="largest wavelength of the fractal roughness (octaves halve it)", gt=0
    )
    edge_taper_m: float = param(
        5.0, unit="m", doc="large-scale relief fades to zero over this band at the terrain's edges", ge=0
    )
    texture_px: int = param(4096, unit="px", doc="albedo texture side length (60 m / 4096 ≈ 1.5 cm/px)",
                            ge=64, le=8192)
    texture_contrast: float = param(1.0, unit="-", doc="scale of the albedo texture's variations", ge=0, le=3)
    rocks: RockConfig = param(RockConfig, unit="-", doc="rock field")
    craters: CraterConfig = param(CraterConfig, unit="-", doc="craters (crater_field generator)")
    plateau: PlateauConfig = param(PlateauConfig, unit="-", doc="valley and plateau (valley_plateau generator)")
    incline: InclineConfig = param(InclineConfig, unit="-", doc="uniform slope through the start (incline generator)")
    dem: DemConfig = param(DemConfig, unit="-", doc="real elevation grid (dem generator)")
    mesa: MesaConfig = param(MesaConfig, unit="-", doc="flat-topped mesa (mesa generator)")
    terraced_crater: TerracedCraterConfig = param(
        TerracedCraterConfig, unit="-", doc="crater with a benched wall (terraced_crater generator)")
    terraces: TerraceConfig = param(TerraceConfig, unit="-", doc="benched hillside (terraces generator)")
