"""Speed levers of the vision pipeline, side by side on the same rendered flights (ratios and accuracy).

    .venv/bin/python benchmarks/bench_vision_levers.py --flights 4 --out runs/bench_vision_levers \
        --lever base= --lever feat2048=sfm.sift_max_features=2048 --lever planes32=dense.planes=32

Each synthetic flight (hopsim.testing.vision_scenes, exact truth, 640x480) is perceived once per lever,
the lever order rotated from flight to flight so that a drifting machine load favours none. Times
are reported as the median ratio to the first lever (valid on a loaded machine; absolute seconds are
only meaningful on an idle one); accuracy as medians of the same metrics as bench_vision.py.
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

from hopsim.machine import machine_facts
from hopsim.perception.config import PerceptionConfig, VisionConfig
from hopsim.perception.metrics import vision_metrics
from hopsim.perception.vision import perceive_vision
from hopsim.testing.vision_scenes import FlightSpec, make_terrain, render_flight

METRICS = ("scale_error_pct", "gravity_error_deg", "dense_median_m_near", "slope_agreement_near", "completeness_near")
STAGES = ("sfm", "dense_depth_maps", "dense_fusion", "dense_normals", "total")


def _lever(spec: str) -> tuple[str, dict]:
    name, _, sets = spec.partition("=")
    kv: dict = {}
    for item in filter(None, sets.split(",")):  # section.key=value (VisionConfig's sections)
        k, _, v = item.partition("=")
        section, _, key = k.rpartition(".")
        (kv.setdefault(section, {}) if section else kv)[key] = json.loads(v)
    return name, kv


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=4)
    ap.add_argument("--lever", action="append", default=[], help="NAME=section.key=value,... (VisionConfig fields)")
    ap.add_argument("--out", type=Path, default=Path("runs/bench_vision_levers"))
    args = ap.parse_args()
    levers = [_lever(s) for s in (args.lever or ["base="])]
    g = 1.62
    rng = np.random.default_rng(0)
    rows: dict[str, list[dict]] = {name: [] for name, _ in levers}
    for k in range(args.flights):
        terrain = make_terrain(seed=k)
        spec = FlightSpec(heading_rad=float(rng.uniform(-0.4, 0.4)), speed_mps=float(rng.uniform(2.6, 3.2)),
                          spin_dps=tuple(rng.uniform(-8, 8, 3)), width=640, height=480, gravity_mps2=g)
        frames, p0, _ = render_flight(terrain, spec, seed=k)
        order = levers[k % len(levers):] + levers[: k % len(levers)]
        for name, kv in order:
            cfg = PerceptionConfig(mode="vision", vision=VisionConfig(**kv))
            work = args.out / f"flight_{k}" / name
            t0 = time.perf_counter()
            res = perceive_vision(frames, p0, spec.heading_rad, cfg, g, work)
            wall = time.perf_counter() - t0
            m = vision_metrics(res, frames, work, terrain.height, ground_normal=terrain.normal, true_launch=p0)
            row = {"status": res.status, "wall_s": wall, **{s: res.timing_s.get(s, np.nan) for s in STAGES}}
            row.update({c: m.get(c, np.nan) for c in METRICS})
            rows[name].append(row)
            print(f"flight {k} {name:10s} {res.status} wall {wall:5.1f}s "
                  + " ".join(f"{c}={row[c]:.4g}" for c in METRICS), flush=True)
    base = levers[0][0]
    table = {}
    header = " ".join(f"{s + ' ratio':>16s}" for s in STAGES) + " " + " ".join(f"{c:>20s}" for c in METRICS)
    print(f"\n{'lever':10s} {header}")
    for name, _ in levers:
        entry = {}
        for s in STAGES:
            ratios = [r[s] / b[s] for r, b in zip(rows[name], rows[base], strict=True) if b[s] > 0]
            entry[f"{s}_ratio"] = float(np.median(ratios)) if ratios else float("nan")
        for c in METRICS:
            vals = [r[c] for r in rows[name] if np.isfinite(r[c])]
            entry[c] = float(np.median(vals)) if vals else float("nan")
        entry["ok"] = sum(r["status"] == "ok" for r in rows[name])
        table[name] = entry
        print(f"{name:10s} " + " ".join(f"{entry[f'{s}_ratio']:16.2f}" for s in STAGES) + " "
              + " ".join(f"{entry[c]:20.4g}" for c in METRICS))
    args.out.mkdir(parents=True, exist_ok=True)
    result = {"machine": machine_facts(), "levers": dict(levers), "table": table, "rows": rows}
    (args.out / "levers.json").write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
