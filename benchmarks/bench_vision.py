"""Benchmark the vision perception stage over chained rendered hops (synthetic scene, exact truth).

    .venv/bin/python benchmarks/bench_vision.py --hops 10 --out runs/bench_vision

Each chain of hops runs on one synthetic terrain: hop k+1 launches where hop k truly landed, but the
rover's launch estimate is off by a simulated bounce error, which ICP against hop k's cloud corrects.
Prints a per-hop table and the medians against the targets; writes ``summary.json`` to --out.
With ``--missions scenario:seed ...`` it benchmarks the closed mission loop instead
(benchmarks/bench_vision_missions.py).
"""

from __future__ import annotations

import hopsim  # noqa: F401  # before numpy: it pins numpy's SIMD dispatch (hopsim/dispatch.py)

# isort: split

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from hopsim.config import apply_overrides
from hopsim.machine import machine_facts
from hopsim.perception.config import DenseConfig, PerceptionConfig, VisionConfig
from hopsim.perception.metrics import vision_metrics
from hopsim.perception.vision import perceive_vision
from hopsim.testing.vision_scenes import FlightSpec, make_terrain, render_flight

TARGETS = {"scale_error_pct": 0.5, "gravity_error_deg": 0.5, "dense_median_m_near": 0.03, "slope_agreement_near": 0.95}
COLS = (
    "scale_error_pct",
    "gravity_error_deg",
    "camera_rmse_m",
    "dense_median_m_near",
    "dense_p90_m_near",
    "slope_agreement_near",
    "completeness_near",
    "dense_median_m",
    "slope_agreement",
    "landing_error_m",
    "landing_error_after_icp_m",
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hops", type=int, default=10)
    ap.add_argument("--per-chain", type=int, default=5, help="hops per terrain (chained, ICP between them)")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--bounce-m", type=float, default=0.3, help="launch-estimate error of chained hops")
    ap.add_argument("--dense-stride", type=int, default=DenseConfig().stride)
    ap.add_argument("--out", type=Path, default=Path("runs/bench_vision"))
    ap.add_argument("--missions", nargs="*", help="scenario:seed items: benchmark real missions instead")
    ap.add_argument("--max-hops", type=int, default=10, help="hops per mission (--missions)")
    ap.add_argument("--no-icp-runs", action="store_true", help="also fly each mission with ICP off (--missions)")
    ap.add_argument("--set", nargs="*", default=[],
                    help="KEY=VALUE: scenario overrides per mission (--missions), else VisionConfig fields")
    args = ap.parse_args()
    if args.missions:
        import sys

        sys.path.insert(0, str(Path(__file__).parent))
        from bench_vision_missions import run_missions

        run_missions(args.missions, args.max_hops, args.out, args.no_icp_runs, args.set)
        return
    # Chained mode: --set takes VisionConfig fields (perception.vision.KEY=VALUE or KEY=VALUE), values as YAML.
    prefix = "perception.vision."
    sets = [item if item.startswith(prefix) else prefix + item for item in args.set]
    overrides = apply_overrides({}, sets).get("perception", {}).get("vision", {})
    overrides.setdefault("dense", {}).setdefault("stride", args.dense_stride)
    cfg = PerceptionConfig(mode="vision", vision=VisionConfig(**overrides))
    g = 1.62
    rows = []
    rng = np.random.default_rng(0)
    for hop in range(args.hops):
        chain, k = divmod(hop, args.per_chain)
        if k == 0:
            terrain = make_terrain(seed=chain)
            start, prev_cloud, heading = (-6.0, 0.0), None, 0.0
        heading = float(rng.uniform(-0.4, 0.4))
        spec = FlightSpec(
            start_xy=start,
            heading_rad=heading,
            speed_mps=float(rng.uniform(2.6, 3.2)),
            spin_dps=tuple(rng.uniform(-8, 8, 3)),
            width=args.width,
            height=args.height,
            gravity_mps2=g,
        )
        frames, p0, t_end = render_flight(terrain, spec, seed=chain)
        th = np.deg2rad(spec.launch_angle_deg)
        v0 = spec.speed_mps * np.array([np.cos(th) * np.cos(heading), np.cos(th) * np.sin(heading), np.sin(th)])
        landing = p0 + v0 * t_end + 0.5 * np.array([0, 0, -g]) * t_end**2
        err = np.zeros(3)
        if prev_cloud is not None:
            a = rng.uniform(0, 2 * np.pi)
            err = args.bounce_m * np.array([np.cos(a), np.sin(a), 0.0])
        work = args.out / f"hop_{hop:02d}"
        t0 = time.perf_counter()
        res = perceive_vision(frames, p0 + err, heading, cfg, g, work, prev_cloud=prev_cloud)
        wall = time.perf_counter() - t0
        met = vision_metrics(
            res,
            frames,
            work,
            terrain.height,
            ground_normal=terrain.normal,
            alpha_deg=20.0,
            d_max_m=5.0,
            true_landing=landing,
            true_launch=p0,
        )
        met.update(
            hop=hop,
            wall_s=wall,
            frames=len(frames.frames),
            reason=res.reason,
            icp_applied=res.icp_applied,
            icp_reason=res.metrics.get("icp_reason"),
        )
        met.setdefault("launch_error_m", float(np.linalg.norm(err)))
        rows.append(met)
        print(
            f"hop {hop:2d} {res.status:6s} {len(frames.frames):2d}f reg {met['num_registered']:2d} "
            f"wall {wall:5.1f}s "
            + " ".join(f"{c}={met.get(c, float('nan')):.4g}" for c in COLS)
            + f" launch_err {met['launch_error_m']:.2f}->{met.get('launch_error_after_icp_m', float('nan')):.3f}"
            + f" timing {json.dumps({k: round(v, 2) for k, v in res.timing_s.items()})}",
            flush=True,
        )
        prev_cloud = res.cloud if res.status == "ok" else None
        start = (float(landing[0]), float(landing[1]))
    ok = [r for r in rows if r["status"] == "ok"]
    summary = {"hops": len(rows), "ok": len(ok)}
    for c in (*COLS, "wall_s", "launch_error_after_icp_m"):
        vals = [r[c] for r in ok if c in r and np.isfinite(r[c])]
        if vals:
            summary[f"median_{c}"] = float(np.median(vals))
            summary[f"max_{c}"] = float(np.max(vals))
    for k in ("sfm", "dense_depth_maps", "dense_fusion", "dense_normals", "icp", "total"):
        vals = [r["timing_s"][k] for r in ok if k in r.get("timing_s", {})]
        if vals:
            summary[f"median_time_{k}_s"] = float(np.median(vals))
    summary["targets"] = {k: {"target": v, "median": summary.get(f"median_{k}")} for k, v in TARGETS.items()}
    args.out.mkdir(parents=True, exist_ok=True)
    result = {"machine": machine_facts(), "summary": summary, "hops": rows}
    (args.out / "summary.json").write_text(json.dumps(result, indent=1, default=str))
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
