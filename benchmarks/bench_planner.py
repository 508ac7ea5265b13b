"""Benchmark of the landing-site planners on a 1 M-point cloud with an 800x800 top level.

    .venv/bin/python benchmarks/bench_planner.py [--points 1000000] [--repeats 5] [--no-naive]

Prints per-stage timings (min and median over the repeats, after one warm-up hop that fills the
kernel cache) for both planners, and the safe-mask stage against the naive per-pixel reference
on the same input (the outputs must be identical).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

from hopsim.planning.base import PlanContext, make_planner
from hopsim.planning.config import PlannerConfig
from hopsim.planning.ellipse import kernel, safe_mask, safe_mask_naive
from hopsim.planning.synthetic import rocky_field, terrain_cloud

CTX = PlanContext(np.radians(45.0), 1.62, np.radians(2.0), 0.05, 0.1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-naive", action="store_true", help="skip the naive safe-mask reference")
    args = ap.parse_args()

    t = time.perf_counter()
    cloud = terrain_cloud(rocky_field(300, 12.0, seed=1), args.points, radius=12.0, seed=1)
    print(f"cloud: {len(cloud)} points, generated in {time.perf_counter() - t:.1f} s")
    pos, goal = np.array([0.0, 0.0, 0.0]), np.array([20.0, 5.0])

    for name in ("normal", "protrusion"):
        planner = make_planner(PlannerConfig(name=name), CTX)
        kernel.cache_clear()
        t = time.perf_counter()
        res = planner.plan(cloud, pos, goal)
        cold = time.perf_counter() - t
        rows: dict[str, list[float]] = {}
        totals, cpu = [], []
        for _ in range(args.repeats):
            t, c = time.perf_counter(), time.process_time()
            res = planner.plan(cloud, pos, goal)
            totals.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
            for k, v in res.extras["timing_s"].items():
                rows.setdefault(k, []).append(v)
        print(f"\n{name}: status={res.status} target={np.round(res.target, 2) if res.target is not None else None} "
              f"d={res.extras.get('distance_m', 0):.2f} m dev={res.extras.get('deviation_deg', 0):+.1f} deg "
              f"safe-mask stats={res.extras['safe_mask_stats']}")
        print(f"  {'stage':12s} {'min ms':>8s} {'median ms':>10s}")
        for k, v in rows.items():
            print(f"  {k:12s} {1e3 * min(v):8.1f} {1e3 * float(np.median(v)):10.1f}")
        print(f"  {'TOTAL':12s} {1e3 * min(totals):8.1f} {1e3 * float(np.median(totals)):10.1f}"
              f"   (CPU time min {1e3 * min(cpu):.1f} ms; first hop, cold kernel cache: {1e3 * cold:.0f} ms)")

    if args.no_naive:
        return
    # Safe-mask stage against the naive reference, on the normal planner's last inputs.
    res = make_planner(PlannerConfig(name="normal"), CTX).plan(cloud, pos, goal)
    ef, flat = res.extras["ellipse_field"], res.maps["flat"]
    fast_t = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        fast = safe_mask(flat, ef)
        fast_t.append(time.perf_counter() - t)
    t = time.perf_counter()
    ref = safe_mask_naive(flat, ef)
    naive_t = time.perf_counter() - t
    same = bool(np.array_equal(fast.safe, ref))
    print(f"load average while measuring: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"\nsafe mask on {ef.idx.size} candidate pixels: fast {1e3 * min(fast_t):.1f} ms, "
          f"naive {naive_t:.2f} s, speed-up {naive_t / min(fast_t):.0f}x, identical={same}")
    if not same:
        raise SystemExit("safe mask differs from the naive reference")


if __name__ == "__main__":
    main()
