"""Terrain generator parameters (owned by hopsim/terrain)."""

from __future__ import annotations

from hopsim.configbase import Section, param


class RockConfig(Section):
    """Rocks scattered on the ground, sizes drawn from an exponential size-frequency law."""

    density: float = param(0.08, unit="1/m^2", doc="mean number of rocks per square metre", ge=0)
    mean_radius_m: float = param(0.15, unit="m", doc="mean of the exponential radius distribution", gt=0)
    min_radius_m: float = param(0.05, unit="m", doc="rocks smaller than this are not placed", gt=0)
    max_radius_m: float = param(0.8, unit="m", doc="largest rock radius drawn", gt=0)
    burial_fraction: float = param(0.3, unit="-", doc="fraction of the radius buried below ground", ge=0, le=0.9)
    roughness: float = param(0.2, unit="-", doc="relative radial noise of the noisy sphere", ge=0, le=0.6)


class TerrainConfig(Section):
    """Procedural height field: hills, valleys, plateaus, craters and fractal roughness, plus rocks."""

    generator: str = param("rolling", unit="name", doc="registered terrain generator name")
    size_m: float = param(60.0, unit="m", doc="side length of the square terrain", gt=1)
    resolution: int = param(257, unit="cells", doc="height-grid samples per side", ge=17, le=2049)
    hill_height_m: float = param(2.0, unit="m", doc="amplitude of the large-scale hills", ge=0)
    hill_wavelength_m: float = param(20.0, unit="m", doc="typical horizontal scale of hills", gt=0)
    roughness_m: float = param(0.05, unit="m", doc="amplitude of the fractal small-scale roughness", ge=0)
    rocks: RockConfig = param(RockConfig, unit="-", doc="rock field")
