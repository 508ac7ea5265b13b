"""Core throughput: physics steps/s, render ms per 640x480 frame, oracle-mode hops per minute.

    .venv/bin/python benchmarks/bench_core.py [--scenario valley-plateau] [--missions 3] [--set KEY=VALUE ...]

Prints a Markdown table (copied into the README). Single process; run on an idle machine.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from hopsim.render.gl import select_gl_backend


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenario", default="valley-plateau")
    ap.add_argument("--missions", type=int, default=3)
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="scenario override for the missions (e.g. camera.depth_width=320)")
    args = ap.parse_args()
    backend = select_gl_backend()
    import mujoco

    from hopsim.config import load_scenario
    from hopsim.mission.loop import run_mission
    from hopsim.render.camera import BodyCamera
    from hopsim.sim.hop import place_rover
    from hopsim.sim.world import build_world
    from hopsim.terrain.generators import generate_terrain

    cfg = load_scenario(args.scenario)
    terrain = generate_terrain(cfg.terrain, cfg.seed)
    world = build_world(terrain, cfg.rover, cfg.camera, cfg.physics, cfg.gravity_mps2)
    place_rover(world, cfg.start.x_m, cfg.start.y_m, 0.0)

    # Physics: free flight plus ground contact, the mix a hop has.
    n = 20000
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(world.model, world.data)
    steps_per_s = n / (time.perf_counter() - t0)

    cam = BodyCamera(world.model, cfg.camera, with_depth=False)
    cam.capture(world.data, 0, 0.0)
    k = 30
    t0 = time.perf_counter()
    for i in range(k):
        cam.capture(world.data, i, 0.0)
    rgb_ms = (time.perf_counter() - t0) / k * 1000
    cam.close()
    cam = BodyCamera(world.model, cfg.camera, with_depth=True)
    cam.capture(world.data, 0, 0.0)
    t0 = time.perf_counter()
    for i in range(k):
        cam.capture(world.data, i, 0.0)
    rgbd_ms = (time.perf_counter() - t0) / k * 1000
    cam.close()

    hops, secs = 0, 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.missions):
            c = load_scenario(args.scenario, [*args.overrides, f"seed={seed}"])
            t0 = time.perf_counter()
            rec = run_mission(c, Path(tmp) / str(seed), save_artifacts=False)
            secs += time.perf_counter() - t0
            hops += rec["n_hops"]
    print(f"GL backend: {backend}; scenario {args.scenario}; {cfg.camera.width}x{cfg.camera.height}")
    print("| figure | measured | target |")
    print("|---|---|---|")
    dt_ms = cfg.physics.timestep_s * 1000
    print(f"| physics steps/s (rover on terrain, dt={dt_ms:g} ms) | {steps_per_s:,.0f} | >= 100,000 |")
    print(f"| render ms per 640x480 RGB frame | {rgb_ms:.1f} | <= 50 |")
    print(f"| render ms per RGB + depth frame (oracle) | {rgbd_ms:.1f} | - |")
    label = f"oracle-mode hops/min ({args.missions} missions, {hops} hops, no artefacts{', ' if args.overrides else ''}"
    label += " ".join(args.overrides) + ")"
    print(f"| {label} | {hops / secs * 60:.1f} | >= 60 |")


if __name__ == "__main__":
    main()
