"""The closed mission loop: perceive -> plan -> turn -> launch/fly/render -> land -> judge, repeated.

This module only chains stage calls; each stage lives in its own package with a typed entry.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hopsim.config import ScenarioConfig, dump_scenario
from hopsim.errors import disk_full
from hopsim.mapping.config import FUSED
from hopsim.mapping.fused import FusedMap, fuse_flight
from hopsim.mission.artifacts import save_hop_artifacts, write_trajectory_plot
from hopsim.mission.evaluate import map_metrics, score_hop_plan
from hopsim.mission.execute import Execution, MissionWorld, build_mission_world, execute_plan, start_estimator
from hopsim.mission.noise import NoiseStreams
from hopsim.mission.outcomes import status_for_hop_outcome
from hopsim.mission.perceive import PerceivedHop, RestStance, perceive_hop
from hopsim.mission.planners import GoalAwarePlanners, MissionPlan, plan_with_recovery
from hopsim.mission.righting import RightingHop, right_if_lying
from hopsim.numerics import norm
from hopsim.perception.cloud import PointCloud
from hopsim.physics.launch_geometry import LaunchAttitude
from hopsim.planning.factory import NamedPlanner
from hopsim.planning.planners.blind import BlindPlanner
from hopsim.records.schema import (
    RECORD_NAME,
    EllipseRecord,
    FlownHopRecord,
    HopRecord,
    MissionRecord,
    NoiseRecord,
    RightingRecord,
    UnflownHopRecord,
    save_record,
)
from hopsim.render.camera import BodyCamera
from hopsim.sim.sensing import AttitudeEstimator
from hopsim.status import (
    BLIND_PLANNER,
    MAX_HOPS,
    NO_SAFE_TARGET,
    OK,
    ORACLE,
    PERCEPTION_FAILED,
    REACHED_GOAL,
    STUCK,
)
from hopsim.version import code_version


@dataclass
class MissionState:
    """What the rover believes between hops (plus the truth, for the record only)."""

    estimate: np.ndarray  # (3,) CoG position estimate, m
    cloud: PointCloud | None = None  # the map planned on: the last flight's cloud, or the fused map's
    map: FusedMap = field(default_factory=FusedMap.empty)  # every flight so far (mapping.mode=fused)
    cloud_frame_offset: np.ndarray | None = None  # evaluation only: cloud coords = true + this (m)
    hops: list[HopRecord] = field(default_factory=list)
    status: str | None = None


def _hop_record(index: int, start_est: np.ndarray, mp: MissionPlan, ex: Execution, rest_est: np.ndarray,
                perception: dict[str, Any], timing: dict[str, float],
                plan_score: dict[str, Any] | None) -> FlownHopRecord:
    hop, noise, aim, plan = ex.hop, ex.noise, ex.aim, mp.plan
    return FlownHopRecord.build(
        index=index, planner_used=plan.planner, start_true=hop.start_true, start_estimate=start_est,
        launch_estimate=ex.position_est_at_launch,  # after the turns (the rover pivots about its foot)
        target=plan.target,
        heading_deg=float(np.rad2deg(plan.heading_rad)),
        heading_actual_deg=float(np.rad2deg(hop.heading_actual_rad)),
        turn_error_deg=float(aim.turn.heading_error_deg),
        body_heading_deg=float(np.rad2deg(aim.heading_rad)),
        launch_azimuth_est_deg=float(np.rad2deg(aim.launch_azimuth_rad)),
        launch_angle_deg=float(np.rad2deg(aim.launch_elevation_rad)),
        launch_angle_planned_deg=float(np.rad2deg(plan.launch_angle_rad)),
        launch_angle_actual_deg=float(np.rad2deg(hop.launch_angle_actual_rad)),
        speed_planned=plan.launch_speed_mps, speed_commanded=aim.speed_mps, speed_actual=hop.speed_actual,
        reachable=aim.reachable, launch_attempts=ex.attempts,
        yaw_error_at_launch_deg=float(np.rad2deg(ex.yaw_error_at_launch_rad)),
        # 1-σ axes (Eqs. 2-3); the cleared ellipse is scale·σ + footprint
        ellipse=EllipseRecord.build(
            major_m=plan.ellipse_major_m, minor_m=plan.ellipse_minor_m, axes="1-sigma", scale=plan.ellipse_scale,
            footprint_m=plan.footprint_radius_m, rest_shift_m=plan.rest_shift_m, rest_major_m=plan.rest_major_m,
            rest_minor_m=plan.rest_minor_m),
        noise=NoiseRecord.build(
            speed_mps=noise.speed_error_mps, elevation_deg=float(np.rad2deg(noise.elevation_error_rad)),
            azimuth_deg=float(np.rad2deg(noise.azimuth_error_rad)), position_m=noise.position_error_m),
        flight_time_s=hop.flight_time_s, n_bounces=hop.n_bounces, rock_impact_speed_mps=hop.rock_impact_speed_mps,
        resting_on_rock=hop.resting_on_rock, touchdown_true=hop.touchdown_true, rest_true=hop.rest_true,
        rest_estimate=rest_est, rest_slope_deg=hop.rest_slope_deg, rest_tilt_deg=hop.rest_tilt_deg,
        outcome=hop.outcome, plan=plan.record_numbers(), perception=perception, timing_s=timing,
        trajectory=np.round(hop.trajectory, 4), plan_score=plan_score, recovery=mp.recovery, righting=None,
    )


def _righting_record(r: RightingHop) -> RightingRecord:
    hop = r.hop
    return RightingRecord.build(
        tilt_sensed_deg=r.tilt_sensed_deg, speed_commanded=r.speed_mps, speed_actual=hop.speed_actual,
        flight_time_s=hop.flight_time_s, n_bounces=hop.n_bounces, rock_impact_speed_mps=hop.rock_impact_speed_mps,
        rest_true=hop.rest_true, rest_estimate=r.estimate, rest_slope_deg=hop.rest_slope_deg,
        rest_tilt_deg=hop.rest_tilt_deg, outcome=hop.outcome, trajectory=np.round(hop.trajectory, 4))


def _hop_line(h: FlownHopRecord, goal: np.ndarray) -> str:
    rest = np.asarray(h.rest_true, float)
    return (f"hop {h.index:2d} [{h.planner_used:>10s}] heading {h.heading_deg:7.1f} deg  "
            f"v {h.speed_commanded:.2f}->{h.speed_actual:.2f} m/s  rest ({rest[0]:6.2f}, {rest[1]:6.2f}, "
            f"{rest[2]:5.2f})  {norm(rest[:2] - goal):5.1f} m to goal  {h.outcome}")


@dataclass
class _Mission:
    """What one mission flies with, set up once (the steps below share it)."""

    cfg: ScenarioConfig
    out_dir: Path
    save_artifacts: bool
    score_plans: bool  # evaluation: score each plan against the ground-truth safety map
    progress: Callable[[str], None] | None
    mw: MissionWorld
    camera: BodyCamera
    streams: NoiseStreams
    estimator: AttitudeEstimator
    planners: GoalAwarePlanners
    blind: NamedPlanner
    goal: np.ndarray  # (2,) m


def _start(cfg: ScenarioConfig, out_dir: Path, save_artifacts: bool, score_plans: bool,
           progress: Callable[[str], None] | None) -> _Mission:
    """World, rover at its start, camera, noise streams, attitude estimator and planners."""
    from hopsim.sim.hop import place_rover

    # Colour is needed by vision and by the figures; an oracle mission without artefacts renders
    # depth only, over a placeholder albedo (its statuses and positions are unchanged: the oracle
    # reads depth, the planner never reads colour).
    colour = save_artifacts or cfg.perception.mode != ORACLE
    mw = build_mission_world(cfg, with_texture=colour)
    t0 = time.perf_counter()
    place_rover(mw.world, cfg.start.x_m, cfg.start.y_m, np.deg2rad(cfg.start.heading_deg))
    # Depth in vision mode too: the oracle's coverage of the same frames (evaluation).
    camera = BodyCamera(mw.world.model, cfg.camera, with_depth=True, with_rgb=colour)
    mw.timing_s["rover_and_camera"] = time.perf_counter() - t0
    streams = NoiseStreams(cfg.seed, cfg.noise)
    estimator = start_estimator(mw.world, cfg, streams.imu_rng(), np.deg2rad(cfg.start.heading_deg))
    planners = GoalAwarePlanners(cfg, mw.ctx)
    blind = NamedPlanner(BLIND_PLANNER, BlindPlanner(cfg.planner, mw.ctx))  # the bootstrap hop's planner
    goal = np.array([cfg.goal.x_m, cfg.goal.y_m])
    return _Mission(cfg, out_dir, save_artifacts, score_plans, progress, mw, camera, streams, estimator, planners,
                    blind, goal)


def _plan(m: _Mission, state: MissionState, index: int, ground: np.ndarray, attitude: LaunchAttitude) -> MissionPlan:
    """The scenario's planner on the map (with the recovery re-plan); the blind planner for the bootstrap
    hop (it yields the first map)."""
    if index == 0 or not m.planners.base.needs_cloud:
        distance = m.cfg.bootstrap_distance_m if index == 0 else None
        return MissionPlan(m.blind.plan(PointCloud.empty(), ground, m.goal, attitude=attitude, distance=distance))
    assert state.cloud is not None
    return plan_with_recovery(m.planners, state.cloud, ground, m.goal, attitude)


def _fly_hop(m: _Mission, state: MissionState, index: int) -> str | None:
    """One hop: plan, score the plan (evaluation), then fly it; the status it ends the mission with, or None."""
    from hopsim.sim.aim import sensed_launch_attitude

    world = m.mw.world
    timing: dict[str, float] = {}
    t0 = time.perf_counter()
    ground = state.estimate - np.array([0.0, 0.0, world.standing_cog_height])
    attitude = sensed_launch_attitude(world, m.estimator)  # IMU at rest: the launch's elevation per azimuth
    mp = _plan(m, state, index, ground, attitude)
    plan = mp.plan
    timing["plan"] = time.perf_counter() - t0
    plan_score = None
    if m.score_plans:
        t0 = time.perf_counter()
        plan_score = score_hop_plan(plan, m.mw.terrain, m.cfg, world.footprint_radius_m, state.cloud_frame_offset)
        timing["score"] = time.perf_counter() - t0
    hop_dir = m.out_dir / f"hop_{index:02d}"
    if plan.status != OK:
        state.hops.append(UnflownHopRecord.build(
            index=index, planner_used=plan.planner, start_estimate=state.estimate, outcome=NO_SAFE_TARGET,
            reason=plan.reason, plan=plan.record_numbers(), timing_s=timing, plan_score=plan_score))
        if m.save_artifacts:
            save_hop_artifacts(hop_dir, plan=plan, cloud=state.cloud, frames=None, position=ground, goal=m.goal)
        return NO_SAFE_TARGET
    return _execute_hop(m, state, index, mp, attitude, ground, hop_dir, timing, plan_score)


def _execute_hop(m: _Mission, state: MissionState, index: int, mp: MissionPlan, attitude: LaunchAttitude,
                 ground: np.ndarray, hop_dir: Path, timing: dict[str, float],
                 plan_score: dict[str, Any] | None) -> str | None:
    """Fly the plan, perceive the flight (unless the hop ended the mission), record the hop, judge it."""
    cfg, plan = m.cfg, mp.plan
    noise = m.streams.draw()
    t0, render0 = time.perf_counter(), m.camera.render_time_s
    ex = execute_plan(m.mw.world, m.camera, plan, state.estimate, noise, m.streams, m.estimator, attitude, cfg,
                      m.mw.max_speed_mps, m.mw.judge_slope)
    start_est = state.estimate
    state.estimate = ex.position_est_at_launch  # dead-reckoned through the turns
    timing["fly"] = time.perf_counter() - t0
    timing["fly.render"] = m.camera.render_time_s - render0  # the frames' share of "fly"
    fatal = status_for_hop_outcome(ex.hop.outcome)
    perceived = None
    if fatal is None:
        t0 = time.perf_counter()
        stance = RestStance(m.mw.world.standing_cog_height, m.mw.world.footprint_radius_m)
        perceived = perceive_hop(cfg, ex.frames, ex.hop, state, noise, ex.yaw_estimate_at_launch_rad, m.mw.terrain,
                                 hop_dir, ex.yaw_error_at_launch_rad, stance=stance)
        timing["perceive"] = time.perf_counter() - t0
        timing.update({f"perceive.{k}": v for k, v in perceived.result.timing_s.items()})
    rest_est = perceived.estimate if perceived is not None else state.estimate
    record = _hop_record(index, start_est, mp, ex, rest_est, perceived.metrics if perceived else {}, timing,
                         plan_score)
    state.hops.append(record)
    if m.progress is not None:
        m.progress(_hop_line(record, m.goal))
    if m.save_artifacts:
        t0 = time.perf_counter()
        save_hop_artifacts(hop_dir, plan=plan, cloud=perceived.result.cloud if perceived else None, frames=ex.frames,
                           position=ground, goal=m.goal, comparison=(cfg, m.mw.ctx, state.cloud, ground, m.goal))
        record.timing_s["save"] = time.perf_counter() - t0
    status = fatal or _judge(m, ex, perceived)
    if status is None:
        _adopt(m, state, perceived, index)
        if cfg.mapping.mode == FUSED:  # evaluation: what the fused map adds to the flight's own
            record.perception.update(map_metrics(cfg, state.map, perceived.result.cloud, perceived.frame_offset,
                                                 ex.hop.rest_true))
        if cfg.mission.righting.enabled:
            status = _right(m, state, record)
    return status


def _right(m: _Mission, state: MissionState, record: FlownHopRecord) -> str | None:
    """Righting hops from a rest lying on the shell (none if the rover stands); the status the last one
    ends the mission with (judged like any hop: a failed push is no end), or None."""
    t0 = time.perf_counter()
    hops = right_if_lying(m.mw.world, state.estimate, m.streams, m.estimator, m.cfg, m.mw.judge_slope)
    if not hops:
        return None
    record.timing_s["righting"] = time.perf_counter() - t0
    record.righting = [_righting_record(r) for r in hops]
    state.estimate = hops[-1].estimate
    last = hops[-1].hop
    if m.progress is not None:
        m.progress(f"       righting: {len(hops)} hop(s) from {hops[0].tilt_sensed_deg:.0f} deg, "
                   f"rest tilt {last.rest_tilt_deg:.0f} deg  {last.outcome}")
    fatal = None if last.outcome == STUCK else status_for_hop_outcome(last.outcome)
    if fatal is None and norm(last.rest_true[:2] - m.goal) <= m.cfg.goal.radius_m:
        return REACHED_GOAL  # judged on the truth, as after any hop
    return fatal


def _judge(m: _Mission, ex: Execution, perceived: PerceivedHop | None) -> str | None:
    """After a hop that landed: the goal is judged on the truth, whatever the rover now believes."""
    if norm(ex.hop.rest_true[:2] - m.goal) <= m.cfg.goal.radius_m:
        return REACHED_GOAL
    if perceived is None or perceived.result.status != OK:
        return PERCEPTION_FAILED
    return None


def _adopt(m: _Mission, state: MissionState, perceived: PerceivedHop | None, index: int) -> None:
    """The rover's new belief: the perceived position, heading correction and map."""
    assert perceived is not None
    state.estimate = perceived.estimate
    m.estimator.correct_yaw(perceived.yaw_correction_rad)
    # evaluation only: the map frame of the newest flight (the fused map's other flights sit where
    # their own placement put them, within their sigma_m of it)
    state.cloud_frame_offset = perceived.frame_offset
    if m.cfg.mapping.mode != FUSED:
        state.cloud = perceived.result.cloud
        return
    # The rover's own 1-σ position figure for this placement: Δs per landing, accumulated since the
    # start (a stand-in for a filter's covariance; ICP's corrections are not credited).
    sigma = m.cfg.noise.position_m * float(np.sqrt(index + 1))
    state.map = fuse_flight(state.map, perceived.result.cloud, index, sigma, state.estimate[:2], m.cfg.mapping)
    state.cloud = state.map.cloud


def _fly(m: _Mission, state: MissionState) -> str:
    """Hop until one ends the mission, or ``max_hops`` hops have flown."""
    for index in range(m.cfg.max_hops):
        status = _fly_hop(m, state, index)
        if status is not None:
            return status
    return MAX_HOPS


def _mission_record(m: _Mission, state: MissionState, start_true: np.ndarray, wall_time_s: float) -> MissionRecord:
    cfg, goal, final = m.cfg, m.goal, m.mw.world.cog_position()
    return MissionRecord.new(
        code_version=code_version(),  # source + data hash: the regression suite reuses results only of its own
        status=state.status, scenario=cfg.name, planner=cfg.planner.name, perception=cfg.perception.mode,
        seed=cfg.seed, terrain_key=m.mw.terrain.cache_key, goal=goal, goal_radius_m=cfg.goal.radius_m,
        start=start_true, final_position=final, final_distance_to_goal=norm(final[:2] - goal),
        progress_m=norm(start_true[:2] - goal) - norm(final[:2] - goal),
        n_hops=len(state.hops), wall_time_s=wall_time_s, hops=state.hops, timing_s=m.mw.timing_s,
    )


def run_mission(cfg: ScenarioConfig, out_dir: Path, *, save_artifacts: bool = True,
                score_plans: bool | None = None,
                progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run one mission to its end and write ``record.json`` and ``config.yaml`` under ``out_dir``.

    ``score_plans`` (default: as ``save_artifacts``) scores each plan against the ground-truth safety
    map (``plan_score`` in the hop records, 0.2-0.4 s a hop); it is evaluation only and changes
    nothing the rover does. ``save_artifacts`` False also skips ``trajectory.png``.

    Returns the record as written (a :class:`~hopsim.records.schema.MissionRecord` dumped to JSON types).
    """
    t_start = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "config.yaml").write_text(dump_scenario(cfg))
    m = _start(cfg, out_dir, save_artifacts, save_artifacts if score_plans is None else score_plans, progress)
    state = MissionState(estimate=m.mw.world.cog_position().copy())
    start_true = state.estimate.copy()
    try:
        state.status = _fly(m, state)
    finally:
        m.camera.close()
    record = _mission_record(m, state, start_true, time.perf_counter() - t_start)
    save_record(record, out_dir / RECORD_NAME)
    data = record.to_json()
    if not save_artifacts:
        return data
    try:
        write_trajectory_plot(m.mw.terrain, data, out_dir / "trajectory.png")
    except Exception as exc:  # a figure must never turn a finished mission into a crash
        if disk_full(exc):
            raise  # a full disk is not a figure's failure: the batch stops and re-runs the mission
        (out_dir / "trajectory_error.txt").write_text(f"{type(exc).__name__}: {exc}\n")
    return data
