"""Physics and hop-execution parameters (owned by hopsim/sim)."""

from __future__ import annotations

from hopsim.configbase import Section, param


class PhysicsConfig(Section):
    """Integrator and landing/settling thresholds."""

    timestep_s: float = param(0.002, unit="s", doc="physics timestep", gt=0, le=0.002)
    settle_speed_mps: float = param(0.02, unit="m/s", doc="speed below which the rover counts as still", gt=0)
    settle_time_s: float = param(0.5, unit="s", doc="time it must stay still to count as settled", gt=0)
    hop_time_limit_s: float = param(30.0, unit="s", doc="limit for one hop from release to rest", gt=0)
    turn_tolerance_deg: float = param(2.0, unit="deg", doc="heading error at which turning stops", gt=0)


class NoiseConfig(Section):
    """Injected execution errors (1-σ, Gaussian); the planner's error ellipse uses the same values."""

    launch_angle_deg: float = param(2.0, unit="deg", doc="Δθ: tilt of the launch direction", ge=0)
    launch_speed_mps: float = param(0.05, unit="m/s", doc="Δv: launch-speed error from spring compression", ge=0)
    position_m: float = param(0.1, unit="m", doc="Δs: error added to the position estimate at each landing", ge=0)
