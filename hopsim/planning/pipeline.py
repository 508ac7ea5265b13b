"""The image-based planners' shared pipeline: pyramid -> flat mask -> safe mask -> selection -> target.

Only the flat-mask stage differs between ``normal`` and ``protrusion``; subclasses provide it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from hopsim.numerics import dot
from hopsim.perception.cloud import PointCloud
from hopsim.physics.launch_geometry import LaunchAttitude
from hopsim.planning.base import PlanContext, PlanResult
from hopsim.planning.clearance import flight_clearance
from hopsim.planning.config import PlannerConfig
from hopsim.planning.ellipse import EllipseField, SafeMask, ellipse_field, ring_geometry, safe_mask
from hopsim.planning.geometry import MapGeometry, polar_grids
from hopsim.planning.masks import FlatMask, three_valued
from hopsim.planning.pyramid import GEOMETRY_CHANNELS, PyramidImage, build_pyramid
from hopsim.planning.risk import HopRisk, hop_risk
from hopsim.planning.route import geodesic_angular
from hopsim.planning.selection import TERMS, Selection, select, static_terms
from hopsim.status import NO_SAFE_TARGET, OK


class _StageClock:
    """Wall and process-CPU seconds per named stage (CPU time is less sensitive to other jobs on the host)."""

    def __init__(self) -> None:
        self.timing: dict[str, float] = {}
        self.cpu: dict[str, float] = {}
        self._t, self._c = time.perf_counter(), time.process_time()

    def lap(self, name: str) -> None:
        t, c = time.perf_counter(), time.process_time()
        self.timing[name], self.cpu[name] = t - self._t, c - self._c
        self._t, self._c = t, c


@dataclass
class _Stages:
    """What one plan's stages produced, handed from :meth:`ImagePlanner._stages` to the result."""

    geom: MapGeometry
    pyr: PyramidImage
    fm: FlatMask
    ef: EllipseField
    sm: SafeMask
    safe: np.ndarray
    path_stats: dict[str, int]
    sel: Selection
    risk: HopRisk | None = None  # planner.risk


class ImagePlanner:
    """Base of the variable-resolution-image planners (paper Sec. III)."""

    needs_cloud = True

    def __init__(self, cfg: PlannerConfig, ctx: PlanContext) -> None:
        self.cfg, self.ctx = cfg, ctx
        self.n_px = max(cfg.pyramid_levels)
        self.half_size_m = cfg.map_margin * cfg.d_max_m
        # The image is rover-centred and goal-up, so these grids are the same for every hop.
        self.polar = polar_grids(self.n_px, self.half_size_m)
        self.static_maps = static_terms(self.polar, cfg)
        self.ring = ring_geometry(self.polar, 2.0 * self.half_size_m / self.n_px, cfg, ctx)
        if cfg.risk.enabled and ctx.bounce is None:
            raise ValueError("planner.risk.enabled needs the landing model: PlanContext.bounce is None "
                             "(plan_context(..., bounce=hopsim.sim.bounce.get_bounce_model(...)))")

    def flat_mask(self, cloud: PointCloud, pyr: PyramidImage, geom: MapGeometry,
                  position: np.ndarray) -> FlatMask:
        raise NotImplementedError

    def geometry(self, position: np.ndarray, goal: np.ndarray) -> MapGeometry:
        return MapGeometry.facing(position, goal, self.half_size_m, self.n_px)

    def plan(self, cloud: PointCloud, position: np.ndarray, goal: np.ndarray,
             attitude: LaunchAttitude | None = None) -> PlanResult:
        """Plan the next landing; ``attitude`` (the rover's sensed resting attitude) gives the launch
        elevation toward every pixel, default level ground (Θ everywhere)."""
        position = np.asarray(position, float)
        clock = _StageClock()
        st = self._stages(cloud, position, goal, attitude, clock)
        result = self._result(cloud, st, clock)
        if st.sel.pixel is None:
            result.reason = ("no safe pixel" if not st.sm.safe.any()
                             else "no safe pixel the flight reaches over the ground on its way" if not st.safe.any()
                             else self._risk_reason(st) or "no safe pixel within 90° of the goal direction")
            if len(cloud) == 0:
                result.reason = "empty cloud"
        else:
            self._fill_target(result, st, position)
        clock.lap("target")
        return result

    def _stages(self, cloud: PointCloud, position: np.ndarray, goal: np.ndarray, attitude: LaunchAttitude | None,
                clock: _StageClock) -> _Stages:
        """Pyramid -> flat mask -> ellipse field -> safe mask (-> flight path) -> selection, each timed."""
        cfg, ctx = self.cfg, self.ctx
        geom = self.geometry(position, goal)
        # Colour is only for the figures: built on demand (figures.plan_colour), not per hop.
        pyr = build_pyramid(cloud, geom, cfg.pyramid_levels, GEOMETRY_CHANNELS)
        clock.lap("pyramid")
        fm = self.flat_mask(cloud, pyr, geom, position)
        clock.lap("flat_mask")
        z_launch = float(position[2]) - ctx.ground_offset_m
        theta = gain = None
        if attitude is not None:  # pixel azimuth in the world = goal heading - bearing (bearing is clockwise)
            bearing = self.polar.bearing_rad.ravel()[self.ring.idx]
            theta = attitude.elevation_for_azimuth(geom.goal_heading_rad - bearing)
            if cfg.ellipse.tilted_azimuth:
                gain = attitude.azimuth_error_gain(geom.goal_heading_rad - bearing)
        ef = ellipse_field(pyr.height, pyr.valid, self.polar, geom.px_m, z_launch, cfg, ctx, self.ring, theta,
                           pyr.n_v, gain)
        clock.lap("ellipse")
        sm = safe_mask(fm.flat, ef)
        clock.lap("safe_mask")
        safe = sm.safe
        path_stats: dict[str, int] = {}
        if cfg.flight_path.enabled:
            fc = flight_clearance(pyr.height, pyr.valid, ef, geom.px_m, float(position[2]), ctx.gravity_mps2, cfg,
                                  check=sm.safe)
            safe = sm.safe & fc.clear
            path_stats = {"checked": fc.n_checked, "blocked": fc.n_blocked}
            clock.lap("flight_path")
        risk = None
        if cfg.risk.enabled:
            assert ctx.bounce is not None
            risk = hop_risk(fm.flat, pyr.valid, pyr.height, pyr.n_v, ef, geom.px_m, cfg, ctx.bounce, where=safe,
                            footprint_m=ctx.footprint_radius_m)
            clock.lap("risk")
        static = self.static_maps
        if cfg.route.mode == "geodesic":  # the angular term along the route through the map (route.py)
            route = geodesic_angular(fm.flat, pyr.valid, self.polar, goal_distance(position, goal),
                                     cfg.d_min_m, cfg.d_max_m, cfg.route)
            static = {k: v for k, v in static.items() if k != "wlog_angular"} | {"angular": route.angular}
            clock.lap("route")
        sel = select(safe, self.polar, cfg, static, None if risk is None else risk.full())
        clock.lap("selection")
        return _Stages(geom, pyr, fm, ef, sm, safe, path_stats, sel, risk)

    def _risk_reason(self, st: _Stages) -> str | None:
        """Why no target when the risk cap removed every safe pixel (planner.risk.fallback off), else None.
        The cap applies to the risk per full hop of progress (selection.per_full_hop_risk)."""
        if st.risk is None:
            return None
        lowest = float(np.min(st.sel.maps["risk_per_full_hop"][st.safe]))
        if lowest <= self.cfg.risk.max_hop_risk:
            return None
        return (f"no safe pixel with hop risk (per full hop of progress) under planner.risk.max_hop_risk = "
                f"{self.cfg.risk.max_hop_risk:g} (the lowest is {lowest:.3g})")

    def _result(self, cloud: PointCloud, st: _Stages, clock: _StageClock) -> PlanResult:
        """The plan without a target yet: every stage's map, the numbers and the figures' sources."""
        cfg, ctx = self.cfg, self.ctx
        pyr, fm, ef, sm, safe, sel = st.pyr, st.fm, st.ef, st.sm, st.safe, st.sel
        maps: dict[str, np.ndarray] = {
            "height": pyr.height, "n_v": pyr.n_v, "count": pyr.count,
            "level": pyr.level, "valid": pyr.valid, "flat": fm.flat, "candidate": ef.candidate,
            "ellipse_major_m": ef.full("major_m"), "ellipse_minor_m": ef.full("minor_m"),
            "safe": safe, "landing_site_safe": sm.safe, "selection": sel.score, **sel.maps,
            # three-valued (masks.SAFE / UNSAFE / UNKNOWN): unknown = no data; the safe mask's: safe_class()
            "flat_class": three_valued(fm.flat, ~pyr.valid),
        }
        diagnostics: dict[str, Any] = {
            "timing_s": clock.timing, "cpu_s": clock.cpu,
            "n_points": len(cloud), "n_points_in_map": pyr.n_points_used,
            "safe_fraction": float(safe.mean()), **fm.info,
            "safe_mask_stats": sm.stats, "flight_path_stats": st.path_stats, "weights": dict(zip(
                TERMS, (cfg.weights.safety, cfg.weights.angular, cfg.weights.distance), strict=True)),
        }
        if fm.plane is not None:
            diagnostics["ground_plane"] = fm.plane.tolist()
        if st.risk is not None:
            maps["pixel_risk"] = st.risk.pixel
            diagnostics["risk_cap"] = cfg.risk.max_hop_risk
            diagnostics["risk_evaluated_px"] = int(st.risk.idx.size)
        return PlanResult(NO_SAFE_TARGET, launch_angle_rad=ctx.launch_angle_rad, maps=maps, diagnostics=diagnostics,
                          ellipse_scale=cfg.ellipse_scale, d_range_m=(cfg.d_min_m, cfg.d_max_m),
                          footprint_radius_m=ctx.footprint_radius_m,
                          geometry=st.geom, details={"ellipse_field": ef, "score_terms": sel.log_terms,
                                                     "color_source": (cloud, st.geom, cfg.pyramid_levels)})

    def _fill_target(self, result: PlanResult, st: _Stages, position: np.ndarray) -> None:
        """The selected pixel as the target: its launch speed, angle, ellipse and the numbers that describe it."""
        cfg, ef, geom = self.cfg, st.ef, st.geom
        assert st.sel.pixel is not None
        r, c = st.sel.pixel
        x, y = geom.pixel_to_world(c + 0.5, r + 0.5)
        target = np.array([float(x), float(y), float(st.pyr.height[r, c])])
        delta = target[:2] - position[:2]
        result.status = OK
        result.target = target
        result.heading_rad = float(np.arctan2(delta[1], delta[0]))
        i = ef.at(r, c)
        result.launch_speed_mps = float(ef.speed_mps[i])
        result.launch_angle_rad = float(ef.theta_rad[i])
        result.ellipse_major_m = float(ef.major_m[i])
        result.ellipse_minor_m = float(ef.minor_m[i])
        result.rest_shift_m = float(ef.rest_shift_m[i])
        result.rest_major_m = float(ef.rest_major_m[i])
        result.rest_minor_m = float(ef.rest_minor_m[i])
        f = geom.forward  # deviation: + = counter-clockwise of the goal direction
        dev = np.degrees(np.arctan2(f[0] * delta[1] - f[1] * delta[0], dot(f, delta)))
        result.target_pixel = (int(r), int(c))
        result.distance_m, result.deviation_deg = float(np.hypot(*delta)), float(dev)
        result.ellipse_axes_px = (float(ef.a_q[i] * ef.axis_step_px), float(ef.b_q[i] * ef.axis_step_px))
        result.diagnostics.update({
            "h_m": float(ef.h_m[i]), "score": float(st.sel.score[r, c]),
            "ellipse_orientation_bin": int(ef.o_q[i]), "ellipse_scale_k": cfg.ellipse_scale,
            "landing_slope_factor": None if ef.slope_factor is None else float(ef.slope_factor[i]),
        })
        if st.risk is not None:  # planner.risk: the hop's expected failure, and whether it is over the cap
            result.diagnostics.update({"hop_risk": st.risk.at(int(ef.idx[i])),
                                       "over_risk_cap": st.sel.over_risk_cap})


def goal_distance(position: np.ndarray, goal: np.ndarray) -> float:
    """Horizontal distance from the rover to the goal, m."""
    return float(np.hypot(*(np.asarray(goal, float)[:2] - np.asarray(position, float)[:2])))


def safe_class(result: PlanResult) -> np.ndarray:
    """(n, n) int8, the three-valued safe mask of an image planner's result (masks.SAFE / UNSAFE / UNKNOWN).

    Unknown: no data, or no known hazard under the pixel's ellipse but ground no flight has seen. It takes
    a second pass of the safe mask (about as long as the first), and only the figures read it, so it is
    computed on demand rather than in every plan.
    """
    m = result.maps
    open_site = safe_mask(m["flat"] | ~m["valid"], result.details["ellipse_field"]).safe
    return three_valued(m["safe"], ~m["landing_site_safe"] & (open_site | ~m["valid"]))
