"""Vision perception benchmarked on real missions (the closed loop, shipped scenarios, 640x480).

    .venv/bin/python benchmarks/bench_vision.py --missions valley-plateau:0 rolling-hills:0 \
        --max-hops 10 --out runs/bench_vision_missions [--no-icp-runs] [--set planner.d_max_m=3 ...]

Each mission runs through :func:`hopsim.mission.loop.run_mission` with ``perception.mode=vision``.
The position error without ICP is measured twice: by dead reckoning on the very same hops (the
pipeline is translation-equivariant, so start + the sum of the per-hop displacements before ICP is
exactly what an ICP-less rover would estimate for these flights), and, with ``--no-icp-runs``, by
flying the mission again with ICP off (the flights then differ, since the planner sees other maps).
"""

from __future__ import annotations

import hopsim  # noqa: F401  # before numpy: it pins numpy's SIMD dispatch (hopsim/dispatch.py)

# isort: split

import json
from pathlib import Path
from typing import Any

import numpy as np

from hopsim.machine import machine_facts

TARGETS = {"scale_error_pct": 0.5, "gravity_error_deg": 0.5, "dense_median_cm": 3.0, "slope_agreement_pct": 95.0}
STAGES = ("sfm", "scale", "dense_depth_maps", "dense_fusion", "dense_normals", "landing", "icp", "total")


def _run(name: str, seed: int, max_hops: int, out: Path, icp: bool, extra: list[str]) -> dict[str, Any]:
    from hopsim.config import load_scenario
    from hopsim.mission.loop import run_mission

    sets = [f"seed={seed}", f"max_hops={max_hops}", "perception.mode=vision", "camera.width=640",
            "camera.height=480", f"perception.vision.icp.enabled={str(icp).lower()}", *extra]
    cfg = load_scenario(name, sets)
    return run_mission(cfg, out, save_artifacts=False, progress=lambda line: print("   ", line, flush=True))


def _position_errors(record: dict[str, Any]) -> dict[str, float]:
    """Final position error of the rover's estimate, with ICP and by dead reckoning (no ICP), m."""
    hops = [h for h in record["hops"] if h.get("perception", {}).get("status") == "ok"]
    if not hops:
        return {}
    last = hops[-1]
    dead = np.asarray(record["hops"][0]["start_estimate"], float).copy()
    for h in hops:
        dead += np.asarray(h["perception"]["displacement_before_icp"], float)
    rest = np.asarray(last["rest_true"], float)
    # The last hop's bounce is unobservable until the next flight, so the fairer figure is the last
    # launch point: after ICP (the last hop's corrected launch) vs dead reckoning up to it.
    dead_launch = dead - np.asarray(last["perception"]["displacement_before_icp"], float)
    launch_true = np.asarray(last["start_true"], float)
    return {
        "last_launch_error_icp_m": float(last["perception"]["launch_error_after_icp_m"]),
        "last_launch_error_dead_reckoning_m": float(np.linalg.norm(dead_launch - launch_true)),
        "final_error_icp_m": float(np.linalg.norm(np.asarray(last["rest_estimate"], float) - rest)),
        "final_error_dead_reckoning_m": float(np.linalg.norm(dead - rest)),
        # The launch estimates after ICP: the previous rest point as ICP recovered it (bounces included).
        "median_launch_error_after_icp_m": float(
            np.median([h["perception"]["launch_error_after_icp_m"] for h in hops[1:]] or [np.nan])
        ),
        "median_launch_error_before_icp_m": float(
            np.median([h["perception"]["launch_error_before_icp_m"] for h in hops[1:]] or [np.nan])
        ),
        "n_ok_hops": len(hops),
        "n_bounce_hops": sum(1 for h in hops if h.get("n_bounces", 0) > 0),
    }


def _hop_rows(record: dict[str, Any]) -> list[dict[str, float]]:
    rows = []
    for h in record["hops"]:
        p = h.get("perception", {})
        if p.get("status") != "ok":
            continue
        row = {
            "scale_error_pct": p.get("scale_error_pct", np.nan),
            "gravity_error_deg": p.get("gravity_error_deg", np.nan),
            "heading_error_deg": p.get("heading_error_deg", np.nan),
            "dense_median_cm": 100 * p.get("dense_median_m_near", np.nan),
            "slope_agreement_pct": 100 * p.get("slope_agreement_near", np.nan),
            "completeness_pct": 100 * p.get("completeness_near", np.nan),
            "landing_error_m": p.get("landing_error_m", np.nan),
        }
        t = h.get("timing_s", {})
        row.update({f"t_{k}_s": t.get(f"perceive.{k}", np.nan) for k in STAGES})
        rows.append(row)
    return rows


def _median(rows: list[dict[str, float]], key: str) -> float:
    vals = [r[key] for r in rows if key in r and np.isfinite(r[key])]
    return float(np.median(vals)) if vals else float("nan")


def run_missions(
    specs: list[str], max_hops: int, out: Path, no_icp_runs: bool, extra: list[str] | None = None
) -> dict[str, Any]:
    """Run the missions ``specs`` ("scenario:seed"), print per-mission lines and the median table."""
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, float]] = []
    missions = []
    for spec in specs:
        name, _, seed_s = spec.partition(":")
        seed = int(seed_s or 0)
        print(f"{name} seed {seed} (ICP on)", flush=True)
        rec = _run(name, seed, max_hops, out / f"{name}-s{seed}", icp=True, extra=extra or [])
        m: dict[str, Any] = {"mission": f"{name}:{seed}", "status": rec["status"], "n_hops": rec["n_hops"]}
        m.update(_position_errors(rec))
        rows += _hop_rows(rec)
        if no_icp_runs:
            print(f"{name} seed {seed} (ICP off)", flush=True)
            rec0 = _run(name, seed, max_hops, out / f"{name}-s{seed}-noicp", icp=False, extra=extra or [])
            m["final_error_no_icp_run_m"] = _position_errors(rec0).get("final_error_icp_m", float("nan"))
            m["n_hops_no_icp_run"] = rec0["n_hops"]
        missions.append(m)
        print("  ", json.dumps({k: round(v, 3) if isinstance(v, float) else v for k, v in m.items()}), flush=True)

    table = {k: _median(rows, k) for k in rows[0]} if rows else {}
    print(f"\nmedians over {len(rows)} perceived hops of {len(missions)} missions (640x480):")
    print(f"{'metric':28s} {'median':>9s} {'target':>8s}")
    for k, v in table.items():
        tgt = TARGETS.get(k)
        print(f"{k:28s} {v:9.3f} {'' if tgt is None else f'{tgt:8.1f}'}")
    for key in ("last_launch_error_icp_m", "last_launch_error_dead_reckoning_m", "final_error_icp_m",
                "final_error_dead_reckoning_m", "final_error_no_icp_run_m"):
        vals = [m[key] for m in missions if key in m and np.isfinite(m[key])]
        if vals:
            print(f"{key:28s} {np.median(vals):9.3f}   (per mission: {', '.join(f'{v:.2f}' for v in vals)})")
    summary = {"medians": table, "missions": missions, "hops": rows}
    result = {"machine": machine_facts(), **summary}
    (out / "summary_missions.json").write_text(json.dumps(result, indent=1, default=float))
    return summary
