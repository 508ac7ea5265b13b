"""Rover parameters (owned by hopsim/robot and hopsim/sim)."""

from __future__ import annotations

from hopsim.configbase import Section, param


class RoverConfig(Section):
    """The spring hopper: body, launcher, wheel and contact."""

    launch_angle_deg: float = param(45.0, unit="deg", doc="fixed elevation Θ of the launch direction", gt=10, lt=80)
    body_mass_kg: float = param(1.5, unit="kg", doc="total rover mass", gt=0.1, le=10)
    restitution: float = param(
        0.15, unit="-", ge=0, le=0.95,
        doc="normal coefficient of restitution of ground contact (loose regolith: strongly inelastic)",
    )
    friction: float = param(0.8, unit="-", doc="sliding friction coefficient", gt=0, le=3)
    max_tip_deg: float = param(
        60.0, unit="deg", doc="body tilt at rest beyond which the rover counts as tipped", gt=0, le=180
    )
    foot_friction: float = param(
        1.5, unit="-", doc="friction of the launcher foot pad (spiked; must exceed 1/tanΘ so the push does not slip)",
        gt=0, le=5,
    )
    shell_rolling_friction_m: float = param(
        0.02, unit="m", ge=0, le=0.1,
        doc="rolling-friction length of the shell on the ground (MuJoCo condim 6): resisting torque = this x "
            "normal force; 0.02 m on the 0.125 m shell is a rolling-resistance coefficient of 0.16, loose "
            "regolith, so a shell rolls only on slopes over ~9 deg")
    wheel_friction: float = param(1.5, unit="-", doc="friction of the turning wheel", gt=0, le=5)
    foot_mass_kg: float = param(0.08, unit="kg", doc="mass of the launcher foot (part of body_mass_kg)", gt=0.005)
    wheel_mass_kg: float = param(0.1, unit="kg", doc="mass of the turning wheel (part of body_mass_kg)", gt=0.005)
    spring_stiffness_npm: float = param(30000.0, unit="N/m", doc="launcher spring stiffness", gt=0)
    max_compression_m: float = param(0.04, unit="m", doc="largest spring compression (sets the top launch speed)", gt=0)
    contact_stiffness: float = param(
        20000.0, unit="1/s^2", gt=0,
        doc="mass-normalised contact stiffness (direct solref); the damping follows from the restitution",
    )
