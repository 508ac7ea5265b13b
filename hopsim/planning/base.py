"""The planner interface: a cloud, the rover's estimate and the goal in; a landing target out."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from hopsim.perception.cloud import PointCloud
from hopsim.physics.bounce import BounceModel
from hopsim.physics.launch_geometry import LaunchAttitude
from hopsim.planning.geometry import MapGeometry
from hopsim.registry import Registry
from hopsim.status import PlanStatus

if TYPE_CHECKING:
    from hopsim.config import ScenarioConfig


@dataclass(frozen=True)
class PlanContext:
    """Physical facts the planner needs besides its own config (from the scenario and the model).

    The σ's are those of the one noise model (``hopsim.sim.launch``): the elevation error is the
    injected Δθ combined with the accelerometer's tilt error; the horizontal-direction error adds
    the aim's residual on top (the rover launches within ``physics.aim_tolerance_deg`` of the target).
    """

    launch_angle_rad: float  # Θ of the launch axis in the body (the elevation on level ground)
    gravity_mps2: float
    sigma_elevation_rad: float  # 1-σ error of the launch elevation
    sigma_azimuth_rad: float  # 1-σ error of the horizontal launch direction
    sigma_speed_mps: float  # Δv
    sigma_position_m: float  # Δs, per horizontal axis
    # Height of the position estimate above the ground it stands on: h = z_est - offset - z_target.
    ground_offset_m: float = 0.0
    footprint_radius_m: float = 0.0  # the rover's shell radius (from the model), added to the ellipse
    max_speed_mps: float = float("inf")  # the spring's top launch speed (calibration)
    bounce: BounceModel | None = None  # rest-minus-touchdown model; used when planner.ellipse.bounce_aware


@dataclass
class PlanResult:
    """A landing target, or status ``no_safe_target``."""

    status: PlanStatus
    target: np.ndarray | None = None  # (3,) world m
    heading_rad: float = 0.0  # counter-clockwise from +x
    launch_speed_mps: float = 0.0
    launch_angle_rad: float = 0.0  # elevation of the launch (attitude-aware: not Θ on tilted ground)
    ellipse_major_m: float = 0.0  # 1-σ along-range axis of the touchdown distribution (Eq. 2), m
    ellipse_minor_m: float = 0.0  # 1-σ cross-range axis (Eq. 3), m
    ellipse_scale: float = 1.0  # k: the cleared ellipse is k·σ + footprint (k from planner.ellipse.confidence)
    # predicted rest distribution (bounce-aware): centre moved by rest_shift_m along range, 1-σ axes
    rest_shift_m: float = 0.0
    rest_major_m: float = 0.0
    rest_minor_m: float = 0.0
    reason: str = ""
    planner: str = ""  # the planner's identity: the name it was made by (hopsim.planning.factory.NamedPlanner)
    footprint_radius_m: float = 0.0  # the rover footprint the cleared ellipse adds (image planners), m
    d_range_m: tuple[float, float] | None = None  # the annulus of landing distances searched, m
    distance_m: float | None = None  # horizontal distance to the target, m (image planners)
    deviation_deg: float | None = None  # target bearing minus goal bearing, counter-clockwise +, deg
    target_pixel: tuple[int, int] | None = None  # (row, col) of the target on the top map level
    ellipse_axes_px: tuple[float, float] | None = None  # the target's cleared ellipse axes, pixels
    maps: dict[str, np.ndarray] = field(default_factory=dict)  # named intermediate images for figures
    # planner-specific numbers for the record and plan.json (JSON-able); no other stage reads them
    diagnostics: dict[str, Any] = field(default_factory=dict)
    geometry: MapGeometry | None = None  # pixel <-> world mapping of the maps (image planners)
    details: dict[str, Any] = field(default_factory=dict)  # non-serialisable intermediates (ellipse field...)

    def record_numbers(self) -> dict[str, Any]:
        """The scalar numbers a hop record keeps of this plan: the diagnostics and the target's distance,
        deviation and footprint (the planner's identity is the record's ``planner_used``)."""
        typed = {} if self.distance_m is None else {
            "distance_m": self.distance_m, "deviation_deg": self.deviation_deg,
            "footprint_radius_m": self.footprint_radius_m}
        scalars = {k: v for k, v in self.diagnostics.items() if isinstance(v, int | float | str | bool)}
        return {**scalars, **typed}


class Planner(Protocol):
    """Planners are built from (PlannerConfig, PlanContext) and called once per hop."""

    needs_cloud: bool

    def plan(self, cloud: PointCloud, position: np.ndarray, goal: np.ndarray,
             attitude: LaunchAttitude | None = None) -> PlanResult: ...


PLANNERS: Registry[Any] = Registry("planner")


def plan_context(cfg: ScenarioConfig, *, footprint_radius_m: float = 0.0,
                 max_speed_mps: float = float("inf"), bounce: BounceModel | None = None) -> PlanContext:
    """The planner's physical context from a scenario: launch angle, gravity and the 1-σ errors.

    The ellipse uses the same error magnitudes the simulator injects (``noise.*``); the footprint and
    the spring's top speed come from the model (``hopsim.sim.world.footprint_radius``, the launch
    calibration) and are passed in by the caller.
    """
    n = cfg.noise
    launch = np.radians(n.launch_angle_deg)
    imu = np.radians(n.imu_tilt_deg)
    # the aim loop (hopsim.sim.aim) launches once the sensed azimuth is within ±aim_tolerance of the
    # target's: a residual up to that bound, taken as uniform, σ = tol/√3
    turn = np.radians(cfg.physics.aim_tolerance_deg) / np.sqrt(3.0)
    return PlanContext(
        launch_angle_rad=float(np.radians(cfg.rover.launch_angle_deg)),
        gravity_mps2=float(cfg.gravity_mps2),
        sigma_elevation_rad=float(np.hypot(launch, imu)),
        sigma_azimuth_rad=float(np.sqrt(launch**2 + imu**2 + turn**2)),
        sigma_speed_mps=float(n.launch_speed_mps),
        sigma_position_m=float(n.position_m),
        footprint_radius_m=float(footprint_radius_m) if cfg.planner.ellipse.add_footprint else 0.0,
        max_speed_mps=float(max_speed_mps),
        bounce=bounce,
    )
