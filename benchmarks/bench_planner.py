"""Benchmark of the landing-site planners on a 1 M-point cloud with an 800x800 top level.

    .venv/bin/python benchmarks/bench_planner.py [--points 1000000] [--repeats 5] [--no-naive] [--risk]

Prints per-stage timings (min and median over the repeats, after one warm-up hop that fills the
kernel cache) for both planners, and the safe-mask stage against the naive per-pixel reference
on the same input (the outputs must be identical). ``--risk`` times each planner a second time with
planner.risk.enabled (the landing model measured on the simulator at this context's gravity, cached),
side by side in the same process.
"""

from __future__ import annotations

import hopsim  # noqa: F401  # before numpy: it pins numpy's SIMD dispatch (hopsim/dispatch.py)

# isort: split

import argparse
import dataclasses
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

from hopsim.planning.base import PlanContext
from hopsim.planning.config import PlannerConfig
from hopsim.planning.ellipse import kernel, safe_mask, safe_mask_naive
from hopsim.planning.factory import make_planner
from hopsim.testing.clouds import rocky_field, terrain_cloud

CTX = PlanContext(np.radians(45.0), 1.62, np.radians(2.0), np.radians(2.0), 0.05, 0.1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-naive", action="store_true", help="skip the naive safe-mask reference")
    ap.add_argument("--risk", action="store_true", help="also time each planner with planner.risk.enabled")
    args = ap.parse_args()
    ctx_risk = None
    if args.risk:
        from hopsim.robot.config import RoverConfig
        from hopsim.sim.bounce import get_bounce_model
        from hopsim.sim.config import PhysicsConfig

        t = time.perf_counter()
        model = get_bounce_model(RoverConfig(), PhysicsConfig(), CTX.gravity_mps2, 0.05, 4.0)
        print(f"landing model (cached, or measured now) in {time.perf_counter() - t:.1f} s")
        ctx_risk = dataclasses.replace(CTX, bounce=model)

    t = time.perf_counter()
    cloud = terrain_cloud(rocky_field(300, 12.0, seed=1), args.points, radius=12.0, seed=1)
    print(f"cloud: {len(cloud)} points, generated in {time.perf_counter() - t:.1f} s")
    pos, goal = np.array([0.0, 0.0, 0.0]), np.array([20.0, 5.0])

    runs = [(name, False) for name in ("normal", "protrusion")]
    if ctx_risk is not None:
        runs = [(name, risk) for name in ("normal", "protrusion") for risk in (False, True)]
    for name, risk in runs:
        planner = make_planner(PlannerConfig(name=name, risk={"enabled": risk}), ctx_risk if risk else CTX)
        kernel.cache_clear()
        t = time.perf_counter()
        res = planner.plan(cloud, pos, goal)
        cold = time.perf_counter() - t
        rows: dict[str, list[float]] = {}
        cpu_rows: dict[str, list[float]] = {}
        totals, cpu = [], []
        for _ in range(args.repeats):
            t, c = time.perf_counter(), time.process_time()
            res = planner.plan(cloud, pos, goal)
            totals.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
            for k, v in res.diagnostics["timing_s"].items():
                rows.setdefault(k, []).append(v)
                cpu_rows.setdefault(k, []).append(res.diagnostics["cpu_s"][k])
        target = np.round(res.target, 2) if res.target is not None else None
        print(f"\n{name}{' + risk' if risk else ''}: status={res.status} target={target} "
              f"d={res.distance_m or 0:.2f} m dev={res.deviation_deg or 0:+.1f} deg "
              f"safe-mask stats={res.diagnostics['safe_mask_stats']}")
        print(f"  {'stage':12s} {'wall min ms':>12s} {'wall median':>12s} {'CPU min ms':>11s}")
        for k, v in rows.items():
            print(f"  {k:12s} {1e3 * min(v):12.1f} {1e3 * float(np.median(v)):12.1f} {1e3 * min(cpu_rows[k]):11.1f}")
        print(f"  {'TOTAL':12s} {1e3 * min(totals):12.1f} {1e3 * float(np.median(totals)):12.1f} "
              f"{1e3 * min(cpu):11.1f}   (first hop, cold kernel cache: {1e3 * cold:.0f} ms wall)")

    import tempfile
    from pathlib import Path

    from hopsim.planning.figures import plan_colour, write_plan_figures

    t = time.perf_counter()
    plan_colour(res)
    t_col = time.perf_counter() - t
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        write_plan_figures(res, Path(tmp))
        t_fig = time.perf_counter() - t
    print(f"\nfigures (not part of planning): colour image on demand {1e3 * t_col:.0f} ms, "
          f"7 PNGs {1e3 * t_fig:.0f} ms")
    if args.no_naive:
        return
    # Safe-mask stage against the naive reference, on the normal planner's last inputs.
    res = make_planner(PlannerConfig(name="normal"), CTX).plan(cloud, pos, goal)
    ef, flat = res.details["ellipse_field"], res.maps["flat"]
    fast_t, fast_c = [], []
    for _ in range(args.repeats):
        t, c = time.perf_counter(), time.process_time()
        fast = safe_mask(flat, ef)
        fast_t.append(time.perf_counter() - t)
        fast_c.append(time.process_time() - c)
    print(f"\nload average while measuring: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"safe mask on {ef.idx.size} candidate pixels: fast {1e3 * min(fast_t):.1f} ms wall / "
          f"{1e3 * min(fast_c):.1f} ms CPU (min of {args.repeats})")
    for label, cached in (("naive, cached bin kernels", True), ("naive, ellipse rebuilt per pixel", False)):
        t, c = time.perf_counter(), time.process_time()
        ref = safe_mask_naive(flat, ef, cached_kernels=cached)
        naive_t, naive_c = time.perf_counter() - t, time.process_time() - c
        same = bool(np.array_equal(fast.safe, ref))
        print(f"  {label}: {naive_t:.2f} s wall / {naive_c:.2f} s CPU -> speed-up {naive_t / min(fast_t):.0f}x wall, "
              f"{naive_c / max(min(fast_c), 1e-9):.0f}x CPU, identical={same}")
        if not same:
            raise SystemExit("safe mask differs from the naive reference")


if __name__ == "__main__":
    main()
