"""Rover parameters (owned by hopsim/robot and hopsim/sim)."""

from __future__ import annotations

from hopsim.configbase import Section, param


class RoverConfig(Section):
    """The spring hopper: body, launcher, wheel and contact."""

    launch_angle_deg: float = param(45.0, unit="deg", doc="fixed elevation Θ of the launch direction", gt=10, lt=80)
    body_mass_kg: float = param(1.5, unit="kg", doc="total rover mass", gt=0.1, le=10)
    restitution: float = param(0.3, unit="-", doc="normal coefficient of restitution of ground contact", ge=0, le=0.95)
    friction: float = param(0.8, unit="-", doc="sliding friction coefficient", gt=0, le=3)
    max_tip_deg: float = param(60.0, unit="deg", doc="body tilt at rest beyond which the rover counts as tipped", gt=0, le=180)
