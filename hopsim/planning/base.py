"""The planner interface: a cloud, the rover's estimate and the goal in; a landing target out."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np

from hopsim.perception.cloud import PointCloud
from hopsim.planning.config import PlannerConfig
from hopsim.planning.geometry import MapGeometry
from hopsim.registry import Registry

if TYPE_CHECKING:
    from hopsim.config import ScenarioConfig


@dataclass(frozen=True)
class PlanContext:
    """Physical facts the planner needs besides its own config (from the scenario)."""

    launch_angle_rad: float  # Θ, fixed by the rover's launcher
    gravity_mps2: float
    sigma_theta_rad: float  # ΔΘ
    sigma_speed_mps: float  # Δv
    sigma_position_m: float  # Δs
    # Height of the position estimate above the ground it stands on: h = z_est - offset - z_target.
    ground_offset_m: float = 0.0


@dataclass
class PlanResult:
    """A landing target, or status ``no_safe_target``."""

    status: Literal["ok", "no_safe_target"]
    target: np.ndarray | None = None  # (3,) world m
    heading_rad: float = 0.0  # counter-clockwise from +x
    launch_speed_mps: float = 0.0
    launch_angle_rad: float = 0.0
    ellipse_major_m: float = 0.0
    ellipse_minor_m: float = 0.0
    reason: str = ""
    maps: dict[str, np.ndarray] = field(default_factory=dict)  # named intermediate images for figures
    extras: dict[str, Any] = field(default_factory=dict)  # planner-specific numbers for the record (JSON-able)
    geometry: MapGeometry | None = None  # pixel <-> world mapping of the maps (image planners)
    details: dict[str, Any] = field(default_factory=dict)  # non-serialisable intermediates (ellipse field...)


class Planner(Protocol):
    """Planners are built from (PlannerConfig, PlanContext) and called once per hop."""

    needs_cloud: bool

    def plan(self, cloud: PointCloud, position: np.ndarray, goal: np.ndarray) -> PlanResult: ...


PLANNERS: Registry[Any] = Registry("planner")


def plan_context(cfg: ScenarioConfig) -> PlanContext:
    """The planner's physical context from a scenario: launch angle, gravity and the 1-σ errors.

    The ellipse uses the same error magnitudes the simulator injects (``noise.*``).
    """
    return PlanContext(
        launch_angle_rad=float(np.radians(cfg.rover.launch_angle_deg)),
        gravity_mps2=float(cfg.gravity_mps2),
        sigma_theta_rad=float(np.radians(cfg.noise.launch_angle_deg)),
        sigma_speed_mps=float(cfg.noise.launch_speed_mps),
        sigma_position_m=float(cfg.noise.position_m),
    )


def make_planner(cfg: PlannerConfig, ctx: PlanContext) -> Planner:
    """Build the planner named by ``cfg.name`` (an unknown name lists the valid ones)."""
    import hopsim.planning.planners  # noqa: F401  (registers the planners)

    return PLANNERS.get(cfg.name)(cfg, ctx)
