"""``hopsim dispersion``: Monte Carlo validation of the landing model against the simulator.

The hazard-detection check landers get: fly N planned hops from varied rest positions of a scenario
with the injected noise and measure where the rover comes down against the ellipse the planner
promised. Each hop is independent:

1. place the rover at a seeded random position and heading, let it settle (a rover lying on its side
   is re-placed);
2. give it a perfect map (ground truth: the surface, rocks included, sampled on a grid around it, with
   normals at the perception's scale) in the true frame, and a position estimate off by a Δs draw
   (the error of the position relative to the map, as in a mission);
3. plan with the scenario's planner toward a seeded random goal direction, from the attitude the IMU
   senses, and execute exactly as a mission does (:func:`hopsim.mission.execute.execute_plan`);
4. express touchdown and rest in the planned ellipse's frame (along / across the range direction,
   in units of its 1-σ axes): the normalised Mahalanobis radius r; a point is inside the cleared
   region of confidence p when r <= k(p) = sqrt(-2 ln(1 - p)).

``--no-noise`` zeroes every injected σ (launch, position, IMU): what remains is the model's bias.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hopsim.batch.dispersion_failures import failure_entry, summarise_failures
from hopsim.config import ScenarioConfig, dump_scenario
from hopsim.machine import machine_facts
from hopsim.numerics import dot, norm
from hopsim.perception.cloud import PointCloud
from hopsim.planning.config import ellipse_scale
from hopsim.status import COLLISION, LANDED, NO_SAFE_TARGET, OK, TIPPED, UNSAFE_LANDING
from hopsim.version import code_version

COVERAGE_LEVELS = (0.3935, 0.5, 0.9, 0.95, 0.99)  # 0.3935 = the paper's 1-σ ellipse
MAP_SPACING_M = 0.04  # grid of the perfect map (the planner's top level is ~2 cm; levels fill the rest)
PLACEMENT_TRIES = 20
MAX_ATTEMPTS_PER_HOP = 3  # a run stops after 3 N attempts (placements and starts) even when fewer than N flew


def no_noise_overrides() -> list[str]:
    """``--set`` items that zero every injected σ (every field of the noise section is one)."""
    from hopsim.sim.config import NoiseConfig

    return [f"noise.{name}=0" for name in NoiseConfig.model_fields]


def perfect_map(terrain: Any, center_xy: np.ndarray, half_size_m: float, normal_radius_m: float) -> PointCloud:
    """The true surface (ground and rock tops) on a grid, normals from its slope over the radius."""
    from scipy import ndimage

    from hopsim.terrain.groundtruth import surface_height

    n = int(np.ceil(2 * half_size_m / MAP_SPACING_M)) + 1
    xs = center_xy[0] + np.linspace(-half_size_m, half_size_m, n)
    ys = center_xy[1] + np.linspace(-half_size_m, half_size_m, n)
    X, Y = np.meshgrid(xs, ys)
    lim = terrain.size_m / 2 - 0.05
    Z = surface_height(terrain, np.clip(X, -lim, lim), np.clip(Y, -lim, lim))
    size = max(1, round(2 * normal_radius_m / MAP_SPACING_M))
    gy, gx = np.gradient(ndimage.uniform_filter(Z, size=size, mode="nearest"), MAP_SPACING_M)
    normals = np.stack([-gx, -gy, np.ones_like(Z)], axis=-1)
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    inside = (np.abs(X) < lim) & (np.abs(Y) < lim)
    pts = np.stack([X, Y, Z], axis=-1)[inside]
    return PointCloud(pts, normals[inside], np.full((len(pts), 3), 0.5))


def _ellipse_frame(start: np.ndarray, target: np.ndarray, point: np.ndarray, major: float,
                   minor: float) -> tuple[float, float, float]:
    """(along, across, r): offsets of ``point`` from ``target`` along/across the range direction in m,
    and the normalised Mahalanobis radius in units of the 1-σ axes."""
    u = np.asarray(target[:2], float) - np.asarray(start[:2], float)
    u /= max(norm(u), 1e-9)
    dlt = np.asarray(point[:2], float) - np.asarray(target[:2], float)
    along, across = float(dot(dlt, u)), float(-dlt[0] * u[1] + dlt[1] * u[0])
    return along, across, float(np.hypot(along / max(major, 1e-9), across / max(minor, 1e-9)))


def _place(world: Any, rng: np.random.Generator, half_place: float) -> bool:
    """Stand the rover at a seeded random position and heading; False when it kept lying on its side."""
    from hopsim.sim.readouts import tilt_deg
    from hopsim.sim.stance import place_rover

    for _ in range(PLACEMENT_TRIES):
        x, y = rng.uniform(-half_place, half_place, 2)
        place_rover(world, float(x), float(y), float(rng.uniform(-np.pi, np.pi)))
        if tilt_deg(world) < 30.0:
            return True
    return False


@dataclass
class HopStart:
    """What a dispersion hop's plan is made from, drawn from its seeded stream after the placement."""

    start_true: np.ndarray
    estimate: np.ndarray  # CoG estimate, off the map by Δs
    ground: np.ndarray  # the ground point under the estimate
    noise: Any
    streams: Any
    estimator: Any
    cloud: PointCloud
    goal: np.ndarray
    attitude: Any


def hop_start(cfg: ScenarioConfig, mw: Any, rng: np.random.Generator, half_map: float) -> HopStart:
    """The perfect map, the goal and the sensed attitude at the rover's placed rest (the stream continues
    from the placement: noise seed, goal direction)."""
    from hopsim.mission.execute import start_estimator
    from hopsim.mission.noise import NoiseStreams
    from hopsim.sim.aim import sensed_launch_attitude
    from hopsim.sim.readouts import heading_rad

    world = mw.world
    streams = NoiseStreams(int(rng.integers(2**31)), cfg.noise)
    start_true = world.cog_position()
    noise = streams.draw()
    estimate = start_true + noise.position_error_m  # off its map by Δs, as after a landing
    estimator = start_estimator(world, cfg, streams.imu_rng(), heading_rad(world))  # knows its start heading
    ground = estimate - np.array([0.0, 0.0, world.standing_cog_height])
    cloud = perfect_map(mw.terrain, start_true[:2], half_map, cfg.perception.normal_radius_m)
    goal_dir = float(rng.uniform(-np.pi, np.pi))
    goal = ground[:2] + 30.0 * np.array([np.cos(goal_dir), np.sin(goal_dir)])
    attitude = sensed_launch_attitude(world, estimator)
    return HopStart(start_true, estimate, ground, noise, streams, estimator, cloud, goal, attitude)


def _fly_planned_hop(cfg: ScenarioConfig, mw: Any, planner: Any, rng: np.random.Generator,
                     half_map: float) -> tuple[Any, Any, Any, np.ndarray, np.ndarray, np.ndarray] | None:
    """Plan from a perfect map and fly it as a mission does: (plan, execution, attitude, true start, CoG
    estimate, ground estimate), or None when the planner found no target."""
    from hopsim.mission.execute import execute_plan

    h = hop_start(cfg, mw, rng, half_map)
    plan = planner.plan(h.cloud, h.ground, h.goal, h.attitude)
    if plan.status != OK or plan.target is None:
        return None
    ex = execute_plan(mw.world, None, plan, h.estimate, h.noise, h.streams, h.estimator, h.attitude, cfg,
                      mw.max_speed_mps, mw.judge_slope)
    return plan, ex, h.attitude, h.start_true, h.estimate, h.ground


def _hop_entry(index: int, flown: tuple[Any, ...], mw: Any, cfg: ScenarioConfig) -> dict[str, Any]:
    """One flown hop's line of ``dispersion.json``: touchdown and rest in the planned ellipse's frame, and
    for a failed hop its ``failure`` (:mod:`hopsim.batch.dispersion_failures`)."""
    plan, ex, attitude, start_true, estimate, ground = flown
    scale_k, footprint_m = cfg.planner.ellipse_scale, mw.ctx.footprint_radius_m
    hop = ex.hop
    target = plan.target  # the map is in the true frame: the target is a true ground point
    major, minor = plan.ellipse_major_m, plan.ellipse_minor_m
    td_along, td_across, td_r = _ellipse_frame(ground, target, hop.touchdown_true, major, minor)
    rs_along, rs_across, _ = _ellipse_frame(ground, target, hop.rest_true, major, minor)
    # the predicted rest region: the touchdown distribution moved by the mean bounce, widened by its
    # spread (bounce-aware planner); without the model, the touchdown ellipse itself
    u = (target[:2] - ground[:2]) / max(float(np.hypot(*(target[:2] - ground[:2]))), 1e-9)
    rest_centre = np.r_[target[:2] + plan.rest_shift_m * u, target[2]]
    rest_major, rest_minor = (plan.rest_major_m, plan.rest_minor_m) if plan.rest_major_m > 0 else (major, minor)
    _, _, rs_r = _ellipse_frame(ground, rest_centre, hop.rest_true, rest_major, rest_minor)
    return {
        "index": index, "start": start_true.tolist(), "start_estimate": estimate.tolist(),
        "target": target.tolist(), "touchdown": hop.touchdown_true.tolist(), "rest": hop.rest_true.tolist(),
        "distance_m": float(np.hypot(*(target[:2] - ground[:2]))),
        "launch_elevation_deg": float(np.degrees(ex.aim.launch_elevation_rad)),
        "launch_elevation_actual_deg": float(np.degrees(hop.launch_angle_actual_rad)),
        "target_azimuth_deg": float(np.degrees(np.arctan2(*(target[:2] - ground[:2])[::-1]))),
        "launch_azimuth_est_deg": float(np.degrees(ex.aim.launch_azimuth_rad)),
        "launch_azimuth_actual_deg": float(np.degrees(hop.heading_actual_rad)),
        "turn_error_deg": float(ex.aim.turn.heading_error_deg),
        "start_tilt_deg": float(np.degrees(attitude.tilt_rad)),
        "ellipse": {"major_m": major, "minor_m": minor, "axes": "1-sigma", "scale": scale_k,
                    "footprint_m": footprint_m, "rest_shift_m": plan.rest_shift_m,
                    "rest_major_m": rest_major, "rest_minor_m": rest_minor},
        "touchdown_along_m": td_along, "touchdown_across_m": td_across, "touchdown_r": td_r,
        "rest_along_m": rs_along, "rest_across_m": rs_across, "rest_r": rs_r,
        "rest_minus_touchdown_m": float(np.hypot(*(hop.rest_true[:2] - hop.touchdown_true[:2]))),
        "outcome": hop.outcome, "launch_attempts": ex.attempts, "launched": hop.launched,
        "speed_commanded": ex.aim.speed_mps, "speed_actual": hop.speed_actual, "n_bounces": hop.n_bounces,
        "noise": {"speed_mps": ex.noise.speed_error_mps,
                  "elevation_deg": float(np.degrees(ex.noise.elevation_error_rad)),
                  "azimuth_deg": float(np.degrees(ex.noise.azimuth_error_rad)),
                  "position_m": ex.noise.position_error_m[:2].tolist()},
        "liftoff_time_s": hop.liftoff_time_s, "compression_m": hop.compression_m,
        # the planner's own expected failure of this hop (planner.risk; None without the risk model)
        "predicted_risk": plan.diagnostics.get("hop_risk"),
        "plan_time_s": float(sum(plan.diagnostics.get("timing_s", {}).values())),
        "failure": failure_entry(hop, plan=plan, terrain=mw.terrain, model=mw.world.model,
                                 max_tip_deg=mw.world.rover.max_tip_deg, scale_k=scale_k, touchdown_r=td_r,
                                 rest_r=rs_r, judge_slope=mw.judge_slope,
                                 in_ellipse_r=lambda xyz: _ellipse_frame(ground, target, xyz, major, minor)[2]),
    }


def run_dispersion(cfg: ScenarioConfig, n_hops: int, out_dir: Path,
                   progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Fly ``n_hops`` independent planned hops; write ``dispersion.json`` and ``dispersion.png``.

    ``n_hops`` counts hops flown. A start where the planner found no target is refused, counted in
    ``summary.refused`` and replaced by the next seeded start, up to ``MAX_ATTEMPTS_PER_HOP`` attempts per
    requested hop (a planner that refuses most starts ends the run short, and the summary says so).
    """
    from hopsim.mission.execute import build_mission_world
    from hopsim.planning.factory import make_planner

    t0 = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "config.yaml").write_text(dump_scenario(cfg))
    mw = build_mission_world(cfg)
    planner = make_planner(cfg.planner, mw.ctx)
    half_map = cfg.planner.map_margin * cfg.planner.d_max_m
    half_place = mw.terrain.size_m / 2 - half_map - 1.0
    if half_place <= 0:
        raise ValueError(f"terrain.size_m = {mw.terrain.size_m} m is too small for a {2 * half_map:.1f} m map")
    hops: list[dict[str, Any]] = []
    refused = {NO_SAFE_TARGET: 0}
    placement_failures, starts, attempt = 0, 0, 0
    while len(hops) < n_hops and attempt < MAX_ATTEMPTS_PER_HOP * n_hops:
        # one seeded stream per attempt: the first N attempts are the same whatever N is
        rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 4242, attempt]))
        attempt += 1
        if not _place(mw.world, rng, half_place):
            placement_failures += 1
            continue
        starts += 1
        flown = _fly_planned_hop(cfg, mw, planner, rng, half_map)
        if flown is None:
            refused[NO_SAFE_TARGET] += 1
            continue
        hops.append(_hop_entry(attempt - 1, flown, mw, cfg))
        if progress is not None and (len(hops) % 25 == 0):
            progress(f"{len(hops)} hops flown ({starts} starts, {sum(refused.values())} refused)")
    summary = summarise(hops, cfg.planner.ellipse.confidence)
    summary.update({"requested_hops": n_hops, "hops_executed": len(hops), "starts": starts, "refused": refused,
                    "refused_fraction": sum(refused.values()) / starts if starts else None,
                    "placement_failures": placement_failures, "scenario": cfg.name, "planner": cfg.planner.name,
                    "seed": cfg.seed, "wall_time_s": time.perf_counter() - t0})
    result = {"code_version": code_version(), "machine": machine_facts(), "summary": summary, "hops": hops}
    (out_dir / "dispersion.json").write_text(json.dumps(result, indent=1))
    try:
        plot_dispersion(hops, cfg.planner.ellipse.confidence, out_dir / "dispersion.png")
    except Exception as exc:  # a figure must never cost the measurement
        (out_dir / "dispersion_plot_error.txt").write_text(f"{type(exc).__name__}: {exc}\n")
    return result


def summarise(hops: list[dict[str, Any]], confidence: float) -> dict[str, Any]:
    """Coverage at the nominal confidence and at the standard levels, biases, bounce distances."""
    flown = [h for h in hops if h["launched"]]
    n = len(flown)
    td = np.array([h["touchdown_r"] for h in flown]) if n else np.zeros(0)
    rs = np.array([h["rest_r"] for h in flown]) if n else np.zeros(0)

    def cov(r: np.ndarray, p: float) -> float | None:
        return float(np.mean(r <= ellipse_scale(p))) if len(r) else None

    bounce = np.array([h["rest_minus_touchdown_m"] for h in flown]) if n else np.zeros(0)
    along = np.array([h["touchdown_along_m"] for h in flown]) if n else np.zeros(0)
    across = np.array([h["touchdown_across_m"] for h in flown]) if n else np.zeros(0)
    outcomes: dict[str, int] = {}
    for h in hops:
        outcomes[h["outcome"]] = outcomes.get(h["outcome"], 0) + 1
    return {
        "n_hops": n,
        "nominal_coverage": confidence,
        "touchdown_coverage": cov(td, confidence),
        "rest_coverage": cov(rs, confidence),
        "touchdown_coverage_by_level": {f"{p:g}": cov(td, p) for p in COVERAGE_LEVELS},
        "rest_coverage_by_level": {f"{p:g}": cov(rs, p) for p in COVERAGE_LEVELS},
        "bias_along_m": float(along.mean()) if n else None,
        "bias_across_m": float(across.mean()) if n else None,
        "std_along_m": float(along.std()) if n else None,
        "std_across_m": float(across.std()) if n else None,
        # spread in units of the planned 1-σ axes: 1 when the model is calibrated (None without noise)
        "std_along_over_sigma": float(np.std([h["touchdown_along_m"] / h["ellipse"]["major_m"] for h in flown]))
        if n and min(h["ellipse"]["major_m"] for h in flown) > 0 else None,
        "std_across_over_sigma": float(np.std([h["touchdown_across_m"] / h["ellipse"]["minor_m"] for h in flown]))
        if n and min(h["ellipse"]["minor_m"] for h in flown) > 0 else None,
        "rest_minus_touchdown_m": {f"p{q}": float(np.percentile(bounce, q)) for q in (50, 90, 99)}
        | {"max": float(bounce.max())} if n else {},
        "failed_launches": int(sum(h["launch_attempts"] - 1 for h in hops) + sum(not h["launched"] for h in hops)),
        "outcomes": outcomes,
        "failures": summarise_failures(hops),
        # the risk model's calibration: the sum of the planner's predicted hop risks against the failures
        "predicted_failures": float(sum(h["predicted_risk"] for h in flown))
        if n and all(h.get("predicted_risk") is not None for h in flown) else None,
        "plan_time_s_median": float(np.median([h["plan_time_s"] for h in flown]))
        if n and all("plan_time_s" in h for h in flown) else None,
    }


FAILURE_COLOURS = {COLLISION: "tab:red", TIPPED: "tab:orange", UNSAFE_LANDING: "tab:purple"}


def plot_dispersion(hops: list[dict[str, Any]], confidence: float, path: Path) -> None:
    """Touchdowns and rests in ellipse-normalised coordinates (failed hops coloured by outcome), and the
    failed hops by cause (outcome, phase, touchdown inside or outside the ellipse)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    flown = [h for h in hops if h["launched"]]
    # without injected noise (--no-noise) the 1-σ axes are 0: offsets are drawn in metres instead
    sigma = all(h["ellipse"]["major_m"] > 0 and h["ellipse"]["minor_m"] > 0 for h in flown)
    unit_a, unit_c = ("σ_major", "σ_minor") if sigma else ("m", "m")
    fig, axes = plt.subplots(1, 3, figsize=(16, 5), gridspec_kw={"width_ratios": [1, 1, 1.3]})
    for ax, key, title in ((axes[0], "touchdown", "touchdowns"), (axes[1], "rest", "rests")):
        for outcome in (None, *FAILURE_COLOURS, "other"):
            sel = [h for h in flown if _failure_group(h) == outcome]
            if not sel:
                continue
            a = [h[f"{key}_along_m"] / (h["ellipse"]["major_m"] if sigma else 1.0) for h in sel]
            c = [h[f"{key}_across_m"] / (h["ellipse"]["minor_m"] if sigma else 1.0) for h in sel]
            ax.scatter(c, a, s=6 if outcome is None else 22, alpha=0.6 if outcome is None else 0.9,
                       color="tab:blue" if outcome is None else FAILURE_COLOURS.get(outcome, "k"),
                       marker="o" if outcome is None else "x", label=LANDED if outcome is None else outcome)
        t = np.linspace(0, 2 * np.pi, 200)
        for p, style in ((0.3935, "--"), (confidence, "-")) if sigma else ():
            kk = ellipse_scale(p)
            ax.plot(kk * np.cos(t), kk * np.sin(t), style, color="k", lw=1, label=f"p = {p:g} (k = {kk:.2f})")
        ax.set_title(f"{title} in ellipse-normalised coordinates" if sigma else f"{title}, offsets (no noise)")
        ax.set_xlabel(f"across range / {unit_c}")
        ax.set_aspect("equal")
        ax.set_xlim(-6, 6)
        ax.set_ylim(-6, 6)
    axes[0].set_ylabel(f"along range / {unit_a}")
    axes[0].legend(loc="upper right", fontsize=7)
    _plot_causes(axes[2], flown)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _failure_group(hop: dict[str, Any]) -> str | None:
    f = hop.get("failure")
    if not f:
        return None
    return f["outcome"] if f["outcome"] in FAILURE_COLOURS else "other"


def _plot_causes(ax: Any, flown: list[dict[str, Any]]) -> None:
    causes = summarise_failures(flown)["causes"]
    n_failed = sum(causes.values())
    risk = 100 * n_failed / max(len(flown), 1)
    ax.set_title(f"failed hops by cause: {n_failed} of {len(flown)} flown ({risk:.1f} %)")
    if not causes:
        ax.text(0.5, 0.5, "no failed hop", ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
        return
    labels = list(causes)[::-1]
    colours = [FAILURE_COLOURS.get(label.split(",")[0], "0.4") for label in labels]
    ax.barh(range(len(labels)), [causes[label] for label in labels], color=colours, height=0.6)
    ax.set_yticks(range(len(labels)), [label.replace(", touchdown", ",\ntouchdown").replace(", rock", ",\nrock")
                                       for label in labels], fontsize=7)
    ax.set_ylim(-0.5, max(len(labels), 6) - 0.5)
    ax.set_xlabel("hops")
