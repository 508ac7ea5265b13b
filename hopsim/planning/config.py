"""Landing-site planner parameters (owned by hopsim/planning)."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import model_validator

from hopsim.configbase import MAX_SEED, Section, param, refuse_moved_keys
from hopsim.status import NORMAL_PLANNER


class SelectionWeights(Section):
    """Exponents of the weighted geometric mean that forms the selection map."""

    safety: float = param(1.0, unit="-", doc="weight of the distance-transform (safety) image", ge=0)
    angular: float = param(1.0, unit="-", doc="weight of the angular gradient map", ge=0)
    distance: float = param(1.0, unit="-", doc="weight of the distance gradient map", ge=0)


def ellipse_scale(confidence: float) -> float:
    """k such that a 2-D standard Gaussian puts probability ``confidence`` inside radius k (chi-square, 2 dof)."""
    return float(np.sqrt(-2.0 * np.log1p(-confidence)))


class EllipseConfig(Section):
    """The landing error ellipse each pixel must keep clear (Sec. III-B; hopsim/planning/ellipse.py)."""

    confidence: float = param(
        0.9, unit="probability", gt=0, lt=1,
        doc="probability mass of the 2-D Gaussian touchdown distribution the cleared ellipse holds; its "
            "semi-axes are k·Eqs. (2)-(3) with k² the chi-square quantile for 2 dof, k = sqrt(-2 ln(1-p)) "
            "(0.3935 gives the paper's 1-σ ellipse, 0.9 gives k = 2.15)")
    bounce_aware: bool = param(
        False, unit="bool",
        doc="require the predicted rest region (touchdown ellipse moved and widened by the simulator-measured "
            "bounce, hopsim.physics.bounce) to be safe too, not only the touchdown ellipse (the paper's method)")
    landing_slope: bool = param(
        True, unit="bool",
        doc="scale Eq. (2)'s along-range axis by tanγ/(tanγ + s) for the map's slope s = dz/dr of the landing "
            "site along range (γ the descent angle): the level-ground Eq. (2) under-covers landings on ground "
            "falling away from the rover; off for the paper's Eq. (2)")
    tilted_azimuth: bool = param(
        False, unit="bool",
        doc="Eq. (3) with the world-frame azimuth error of a tilted rover: the launcher's error is a rotation "
            "about the body's up axis, so the launch azimuth errs by Δθ·cosΘ/cosθ (θ the launch's elevation in "
            "the world, from the sensed attitude); off: Δθ as on level ground (the paper's Eq. 3)")
    add_footprint: bool = param(
        True, unit="bool", doc="add the rover's shell radius (read from the model) to both semi-axes; off for "
                               "the paper's bare ellipse")
    margin_px: float = param(0.5, unit="px", doc="added to both semi-axes before quantisation "
                                     "(a pixel counts as covered when its centre is inside)", ge=0)
    axis_step_px: float = param(0.5, unit="px", doc="semi-axes are rounded up to this step", gt=0)
    orientations: int = param(36, unit="bins", doc="orientation bins over 180°; each kernel is "
                                      "the union of the ellipse over its bin", ge=4, le=720)
    max_m: float = param(1.5, unit="m", doc="a pixel whose ellipse semi-axis exceeds this is no "
                                 "candidate", gt=0)


class FlightPathConfig(Section):
    """The flight-path check (hopsim/planning/clearance.py): the ballistic path must clear the mapped ground."""

    enabled: bool = param(
        True, unit="bool",
        doc="keep only targets whose ballistic path clears the map's ground on the way (hopsim.planning.clearance); "
            "off for the paper, which checks the landing site only")
    clearance_m: float = param(
        0.1, unit="m", doc="the CoG's parabola must pass this high above the map's ground along the path (the "
                           "rover's lowest point hangs ~5 cm below its CoG; the rest is margin)", ge=0)
    corridor_m: float = param(
        0.15, unit="m", doc="half-width of the corridor along the path whose highest ground counts (about the "
                            "shell's radius)", gt=0)


class ProtrusionConfig(Section):
    """The protrusion planner's ground plane and obstacle test (the previous method, Sec. III)."""

    threshold_m: float = param(0.1, unit="m", doc="distance from the ground plane beyond which "
                                          "a pixel is an obstacle", gt=0)
    ransac_radius_m: float = param(10.0, unit="m", doc="R: points within this distance of the rover fit the "
                                   "ground plane", gt=0)
    ransac_inlier_m: float = param(0.05, unit="m", doc="RANSAC inlier distance", gt=0)
    ransac_iterations: int = param(256, unit="-", doc="RANSAC hypotheses", ge=1)
    ransac_sample_points: int = param(5000, unit="points", doc="hypotheses are scored on this many "
                                      "points drawn at random", ge=3)
    ransac_seed: int = param(0, unit="-", doc="seed of the RANSAC sampling", ge=0, le=MAX_SEED)
    ransac_region: Literal["disk", "ahead"] = param(
        "disk", unit="name", doc="where the plane is fitted: 'disk', every point within R (the paper's); 'ahead', "
        "those within 90 deg of the goal direction, the half a hop can land in (a fused map's dense ground "
        "behind the rover otherwise sets the plane; docs/usage.md)")


class RiskConfig(Section):
    """The hop-risk model (hopsim/planning/risk.py): expected failure of a hop aimed at each pixel."""

    enabled: bool = param(
        False, unit="bool",
        doc="keep only targets whose expected probability of failure (the predicted rest distribution over the "
            "map's per-pixel risk: tipping by slope and impact speed from the simulator-measured model, "
            "hopsim.physics.bounce, unsafe ground, rocks; see the keys below) is under max_hop_risk, and prefer "
            "lower risk; off: the "
            "binary safe mask alone (the paper's rule). Off by default: its missions are ahead of the binary "
            "rule's but not yet significantly (56/70 against 52/70, docs/results.md)")
    max_hop_risk: float = param(
        0.01, unit="probability", gt=0, le=1,
        doc="a pixel whose expected hop failure, per metre of progress toward the goal and scaled to a d_max "
            "hop (r·d_max/progress), exceeds this is no target (1 %: the per-hop rate at which a 6-hop mission "
            "succeeds 94 % of the time)")
    slope_scale_m: float = param(
        1.0, unit="m", ge=0, le=5,
        doc="the tipping law and the downhill drift read the slope of the ground plane at this scale (the map's "
            "height box-averaged over a square of this side, its gradient): both were measured against a "
            "plane's nominal slope, and the rover's pads span tens of centimetres (0: the pixel's own n_v, no "
            "downhill drift)")
    hazard_pixel_risk: float = param(
        1.0, unit="probability", ge=0, le=1,
        doc="failure probability of coming to rest on ground the flat mask marks unsafe and that is no rock "
            "(a slope over α). With rocks counted it matters little: on mars-hirise / apollo15 (100 hops each) "
            "1 predicts 4.9 / 5.0 failed hops and 0 predicts 3.8 / 4.1, where 4 / 3 failed; over 900 hops on "
            "all 9 scenarios 25 failed and 19.6 are predicted at 1 (docs/results.md)")
    rock_height_m: float = param(
        0.05, unit="m", ge=0, le=1,
        doc="in the risk field ground more than this above the ground plane (slope_scale_m) is a rock, and a "
            "CoG within the footprint of a rock a certain failure, whatever the flat mask says: 10-15 cm rocks "
            "of 7-11 cm radius have tops the normal map calls flat, and the rocks struck in the dispersion runs "
            "were 9 cm tall and more (0: off)")
    unknown_ground: Literal["certain", "seen_mean"] = param(
        "seen_mean", unit="-",
        doc="failure probability of coming to rest on ground no flight has seen, inside the map or beyond its "
            "edge: seen_mean, the mean over the ground the map has seen (the same terrain, unseen: its expected "
            "failure); certain, 1. A target itself is always on seen, safe ground")
    fallback: bool = param(
        True, unit="bool",
        doc="when no safe pixel is under max_hop_risk, aim at the best-scoring safe one anyway (the risk factor "
            "still prefers the least risky; the plan says over_risk_cap): a refused hop ends the mission for "
            "certain; off: no target")
    min_progress_fraction: float = param(
        0.5, unit="-", ge=0, le=1,
        doc="a target must make at least this fraction of the most progress toward the goal any safe pixel "
            "within 90° of it makes: the risk trades distance and direction within that, but never turns the rover "
            "sideways (0: no limit)")
    weight: float = param(
        0.5, unit="-", ge=0,
        doc="the selection score is multiplied by exp(-weight · ρ / max_hop_risk), ρ the risk scaled to a full "
            "hop as for max_hop_risk: a target at the cap must score e^weight (1.65) times higher on the other "
            "terms than a riskless one")
    block_px: int = param(
        4, unit="px", ge=1, le=32,
        doc="the risk field is averaged over blocks of this many top-level pixels before the rest distribution "
            "is applied (it varies on the scale of that distribution, tens of centimetres)")
    level_ratio: float = param(
        1.25, unit="-", gt=1.01, le=4,
        doc="the rest distribution's width is rounded up to the next step of a geometric ladder of this ratio "
            "(one blur of the risk field per step in use; 1.25: at most 25 % wider than computed)")


class RouteConfig(Section):
    """The angular term's goal direction (hopsim/planning/route.py): the straight line, or a route through the map."""

    mode: Literal["straight", "geodesic"] = param(
        "straight", unit="name",
        doc="'straight': the paper's angular map, cos(angle to the straight line to the goal) (Fig. 12); "
            "'geodesic': the fraction of the hop that shortens the cheapest chain of hops to the goal over the "
            "map's landable and unknown cells (a wall across the line bends it; on open ground it is the "
            "paper's term)")
    cell_m: float = param(0.5, unit="m", gt=0.05, le=2, doc="side of the route's coarse cells")
    landable_fraction: float = param(
        0.3, unit="-", gt=0, le=1, doc="a cell is a place to land when this fraction of its pixels is flat")
    unknown_penalty_m: float = param(
        1.0, unit="m", ge=0, doc="added to the length of a hop into a cell no flight has seen")


# The flat keys of the PlannerConfig before issue 22 and where each lives now (planner.<section>.<key>).
MOVED_PLANNER_KEYS: dict[str, str] = {
    "confidence": "ellipse.confidence",
    "bounce_aware": "ellipse.bounce_aware",
    "landing_slope": "ellipse.landing_slope",
    "add_footprint": "ellipse.add_footprint",
    "ellipse_margin_px": "ellipse.margin_px",
    "ellipse_axis_step_px": "ellipse.axis_step_px",
    "ellipse_orientations": "ellipse.orientations",
    "ellipse_max_m": "ellipse.max_m",
    "check_flight_path": "flight_path.enabled",
    "flight_clearance_m": "flight_path.clearance_m",
    "flight_corridor_m": "flight_path.corridor_m",
    "protrusion_threshold_m": "protrusion.threshold_m",
    "ransac_radius_m": "protrusion.ransac_radius_m",
    "ransac_inlier_m": "protrusion.ransac_inlier_m",
    "ransac_iterations": "protrusion.ransac_iterations",
    "ransac_sample_points": "protrusion.ransac_sample_points",
    "ransac_seed": "protrusion.ransac_seed",
}


class PlannerConfig(Section):
    """Landing-point selection (paper Section III)."""

    name: str = param(NORMAL_PLANNER, unit="name",
                      doc="planner: normal, protrusion, blind, one an installed package declares in the "
                          "hopsim.planners entry points, or module:Class (docs/planners.md)", min_length=1)
    options: dict[str, float | int | bool | str] = param(
        dict, unit="-", doc="free-form parameters of a user planner (hopsim passes them through unread; units "
                            "are the planner's)")
    max_slope_deg: float = param(20.0, unit="deg", doc="α: steepest slope the rover may land on", gt=0, lt=90)
    d_min_m: float = param(2.0, unit="m", doc="minimum hop distance", gt=0)
    d_max_m: float = param(7.0, unit="m", doc="maximum hop distance", gt=0)
    safety_saturation_m: float = param(
        0.5, unit="m", doc="clearance at which the safety term saturates (0 = divide by the map maximum)", ge=0)
    g_dist: float = param(3.0, unit="-", doc="gain of the distance gradient map (Eq. 5)", gt=0)
    weights: SelectionWeights = param(SelectionWeights, unit="-", doc="selection-map weights")
    pyramid_levels: tuple[int, ...] = param((100, 200, 400, 800), unit="px", doc="variable-resolution image sides")
    map_margin: float = param(1.2, unit="-", doc="map half-width as a multiple of d_max", ge=1)
    ellipse: EllipseConfig = param(EllipseConfig, unit="-", doc="the landing error ellipse")
    flight_path: FlightPathConfig = param(FlightPathConfig, unit="-", doc="the flight-path check")
    risk: RiskConfig = param(RiskConfig, unit="-", doc="the hop-risk model")
    route: RouteConfig = param(RouteConfig, unit="-", doc="the goal direction of the angular term")
    protrusion: ProtrusionConfig = param(ProtrusionConfig, unit="-", doc="the protrusion planner's settings")

    @property
    def ellipse_scale(self) -> float:
        return ellipse_scale(self.ellipse.confidence)

    @model_validator(mode="before")
    @classmethod
    def _moved_keys(cls, data: Any) -> Any:
        return refuse_moved_keys(data, MOVED_PLANNER_KEYS, "planner.")

    @model_validator(mode="after")
    def _check(self) -> PlannerConfig:
        if self.d_max_m <= self.d_min_m:
            raise ValueError("d_max_m must be > d_min_m")
        if not self.pyramid_levels or min(self.pyramid_levels) < 2:
            raise ValueError("pyramid_levels must be a non-empty list of sides >= 2 px")
        return self
