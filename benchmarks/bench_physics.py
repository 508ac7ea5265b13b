"""Physics throughput of the hopper: raw steps/s (flight, on the ground) and wall time per hop.

    .venv/bin/python benchmarks/bench_physics.py [--scenario valley-plateau] [--hops 20]

Uses the scenario's generated terrain (rocks included). Prints a Markdown table. Single process.
"""

from __future__ import annotations

import argparse
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenario", default="valley-plateau")
    ap.add_argument("--hops", type=int, default=20)
    args = ap.parse_args()
    import mujoco
    import numpy as np

    from hopsim.config import load_scenario
    from hopsim.physics.ballistics import launch_speed
    from hopsim.sim.calibration import world_calibration
    from hopsim.sim.hop import execute_hop, place_rover, turn_to
    from hopsim.sim.world import build_world
    from hopsim.terrain.generators import generate_terrain

    cfg = load_scenario(args.scenario)
    terrain = generate_terrain(cfg.terrain, cfg.seed)
    t0 = time.perf_counter()
    world = build_world(terrain, cfg.rover, cfg.camera, cfg.physics, cfg.gravity_mps2)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    world_calibration(world)
    t_cal = time.perf_counter() - t0
    m, d = world.model, world.data
    place_rover(world, cfg.start.x_m, cfg.start.y_m, 0.0)

    n = 20000
    t0 = time.perf_counter()
    mujoco.mj_step(m, d, nstep=n)
    ground = n / (time.perf_counter() - t0)
    snapshot = d.qpos.copy()
    d.qpos[world.ids.free_qpos + 2] += 1e4  # far above the ground: free flight
    d.qvel[:] = 0.0
    t0 = time.perf_counter()
    mujoco.mj_step(m, d, nstep=n)
    flight = n / (time.perf_counter() - t0)
    d.qpos[:] = snapshot
    d.qvel[:] = 0.0

    rng = np.random.default_rng(0)
    theta = np.deg2rad(cfg.rover.launch_angle_deg)
    place_rover(world, cfg.start.x_m, cfg.start.y_m, 0.0)
    wall_turn, wall_hop, sim_s, steps, outcomes = [], [], [], [], {}
    for _ in range(args.hops):
        heading = float(rng.uniform(-0.6, 0.6))
        t_sim0 = d.time
        t0 = time.perf_counter()
        turn_to(world, heading)
        t1 = time.perf_counter()
        v = float(launch_speed(rng.uniform(cfg.planner.d_min_m, cfg.planner.d_max_m), theta, cfg.gravity_mps2, 0.0))
        r = execute_hop(world, v, frame_interval_s=cfg.camera.frame_interval_s, on_frame=None,
                        max_slope_deg=cfg.planner.max_slope_deg)
        t2 = time.perf_counter()
        wall_turn.append(t1 - t0)
        wall_hop.append(t2 - t1)
        sim_s.append(d.time - t_sim0)
        steps.append((d.time - t_sim0) / m.opt.timestep)
        outcomes[r.outcome] = outcomes.get(r.outcome, 0) + 1
        if r.outcome != "landed" or np.hypot(*r.rest_true[:2]) > cfg.terrain.size_m / 2 - 10:
            place_rover(world, cfg.start.x_m, cfg.start.y_m, 0.0)

    total = np.array(wall_turn) + np.array(wall_hop)
    rows = [
        ("world build (s)", f"{t_build:.3f}"),
        ("launch calibration, cached after the first run (s)", f"{t_cal:.3f}"),
        ("mj_step/s, rover on the ground", f"{ground:,.0f}"),
        ("mj_step/s, rover in flight", f"{flight:,.0f}"),
        ("sim time per turn+hop (s)", f"{np.mean(sim_s):.2f}"),
        ("effective steps/s in hops", f"{np.sum(steps) / total.sum():,.0f}"),
        ("wall per turn (s, mean)", f"{np.mean(wall_turn):.3f}"),
        ("wall per hop (s, mean / max)", f"{np.mean(wall_hop):.3f} / {np.max(wall_hop):.3f}"),
        ("wall per turn+hop (s, mean)", f"{total.mean():.3f}"),
        ("outcomes", ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items()))),
    ]
    print(f"| {args.scenario}: {args.hops} hops | value |\n|---|---|")
    for k, v in rows:
        print(f"| {k} | {v} |")


if __name__ == "__main__":
    main()
