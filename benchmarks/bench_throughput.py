"""Throughput on terrain seeds that no terrain or world cache holds (issue 25): missions run as a batch
runs them (``hopsim batch --workers 1``: one mission process at a time from the forkserver), and
their records give the time per hop by stage and per mission outside the hops.

    python benchmarks/bench_throughput.py [--scenarios valley-plateau rolling-hills] [--seeds 7000-7002]
        [--perception oracle vision] [--json benchmarks/results/throughput.json]

Every run gets a fresh ``HOPSIM_CACHE`` (so terrain and compiled worlds are built for each seed). The
launch calibration and the landing model, shared by every seed of a body and rover, are warmed first by
one throwaway one-hop mission per scenario, whose terrain and world are then removed from the cache.
Run it on an idle machine: the figures are wall times. The physics floor is the MuJoCo stepping a hop
needs: its simulated time (the trajectory's last sample) over the timestep, at the step rate measured
here on the first scenario's world (rover on the ground, as benchmarks/bench_core.py).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

from hopsim.machine import machine_facts
from hopsim.version import code_version

ROOT = Path(__file__).resolve().parents[1]
HOP_STAGES = ("plan", "score", "fly.render", "fly.physics", "perceive", "save")  # fly.physics: fly less render
SETUP_STAGES = ("terrain", "world", "calibration", "bounce_model", "judge", "rover_and_camera")
COLUMNS = ["perception", "missions / hops", "hops/min", *(f"{k} s/hop" for k in HOP_STAGES),
           "terrain / world / other s/mission", "physics floor s/hop", "wall / floor"]
TARGETS = {"oracle": 60.0, "vision": 6.0}  # hops per minute of mission wall time, one worker (issue 25)
WARM_SEED = 987_654  # the throwaway mission's seed (its terrain and world are deleted afterwards)


def _batch(args: list[str], cache: Path, out: Path) -> None:
    env = {**os.environ, "HOPSIM_CACHE": str(cache)}
    cmd = [sys.executable, "-m", "hopsim.cli", "batch", *args, "--workers", "1", "--no-progress", "--out", str(out)]
    proc = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)}: exit {proc.returncode}: {proc.stderr[-1500:]}")


def _warm(cache: Path, scenarios: list[str], perception: str, planner: str, work: Path) -> None:
    """Launch calibration and landing model in ``cache``; no terrain or world of any seed left in it."""
    _batch([*scenarios, "--planners", planner, "--seeds", str(WARM_SEED), "--perception", perception,
            "--set", "max_hops=1", "--no-artifacts"], cache, work / "warm")
    for sub in ("terrain", "world"):
        shutil.rmtree(cache / sub, ignore_errors=True)


def _records(out: Path) -> list[dict[str, Any]]:
    return [json.loads(p.read_text()) for p in sorted(out.glob("missions/*/*/seed_*/record.json"))]


def _step_rate(scenario: str) -> tuple[float, float]:
    """MuJoCo steps per second with the rover on the ground, and the timestep (s)."""
    import mujoco

    from hopsim.config import load_scenario
    from hopsim.sim.hop import place_rover
    from hopsim.sim.world import build_world
    from hopsim.terrain.generators import generate_terrain

    cfg = load_scenario(scenario)
    world = build_world(generate_terrain(cfg.terrain, cfg.seed), cfg.rover, cfg.camera, cfg.physics,
                        cfg.gravity_mps2)
    place_rover(world, cfg.start.x_m, cfg.start.y_m, 0.0)
    n, t0 = 20_000, time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(world.model, world.data)
    return n / (time.perf_counter() - t0), cfg.physics.timestep_s


def summarise(records: list[dict[str, Any]], steps_per_s: float, timestep_s: float) -> dict[str, Any]:
    """Per hop by stage, per mission outside the hops, hops per minute of mission wall time, floor ratio."""
    hops = [h for r in records for h in r["hops"]]
    flown = [h for h in hops if h.get("trajectory")]
    per_hop: dict[str, float] = defaultdict(float)
    for h in hops:
        t = h.get("timing_s") or {}
        for k in ("plan", "score", "perceive", "save", "fly.render"):
            per_hop[k] += t.get(k) or 0.0
        per_hop["fly.physics"] += (t.get("fly") or 0.0) - (t.get("fly.render") or 0.0)
    setup: dict[str, float] = defaultdict(float)
    for r in records:
        for k in SETUP_STAGES:
            setup[k] += (r.get("timing_s") or {}).get(k) or 0.0
    wall = sum(r["wall_time_s"] for r in records)
    in_hops = sum(per_hop.values())
    floor = sum(h["trajectory"][-1][0] / timestep_s / steps_per_s for h in flown)
    n_hops, n_missions = len(hops), len(records)
    return {
        "missions": n_missions, "hops": n_hops, "flown_hops": len(flown), "wall_s": wall,
        "hops_per_min": 60.0 * n_hops / wall,
        "per_hop_s": {k: per_hop[k] / n_hops for k in HOP_STAGES},
        "per_mission_s": {**{k: setup[k] / n_missions for k in SETUP_STAGES},
                          "other": (wall - in_hops - sum(setup.values())) / n_missions},
        "physics_floor_per_hop_s": floor / max(len(flown), 1),
        "wall_over_floor": wall / floor if floor > 0 else None,
    }


def _summary(results: dict[str, Any]) -> str:
    parts = []
    for p, s in results.items():
        target = TARGETS.get(p)
        met = target is not None and s["hops_per_min"] >= target
        verdict = "" if target is None else f" (target >= {target:g}: {'met' if met else 'not met'})"
        stages = {**s["per_hop_s"], **{f"{k} (per hop)": v / s["hops"] * s["missions"]
                                       for k, v in s["per_mission_s"].items()}}
        top = sorted(stages.items(), key=lambda kv: -kv[1])[:3]
        parts.append(f"{p}: {s['hops_per_min']:.1f} hops/min{verdict} over {s['hops']} hops of {s['missions']} "
                     f"missions, {s['wall_over_floor']:.0f}x the physics floor; the largest shares per hop: "
                     + ", ".join(f"{k} {v:.2f} s" for k, v in top))
    return "; ".join(parts) + "."


def _row(perception: str, s: dict[str, Any]) -> list[str]:
    ph, pm = s["per_hop_s"], s["per_mission_s"]
    hop_cells = [f"{ph[k]:.2f}" for k in HOP_STAGES]
    setup = f"{pm['terrain']:.2f} / {pm['world']:.2f} / {pm['other']:.2f}"
    return [perception, f"{s['missions']} / {s['hops']}", f"{s['hops_per_min']:.1f}", *hop_cells, setup,
            f"{s['physics_floor_per_hop_s']:.3f}", f"{s['wall_over_floor']:.0f}×"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenarios", nargs="+", default=["valley-plateau", "rolling-hills"])
    ap.add_argument("--seeds", default="7000-7002")
    ap.add_argument("--planner", default="normal")
    ap.add_argument("--perception", nargs="+", default=["oracle", "vision"])
    ap.add_argument("--max-hops", type=int, default=None, help="max_hops for every mission (default: the scenario's)")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--rerender", type=Path, default=None, metavar="JSON",
                    help="rewrite that result file's summary and table from its own raw figures (no missions)")
    args = ap.parse_args()
    if args.rerender:
        data = json.loads(args.rerender.read_text())
        data.update(summary=_summary(data["raw"]), columns=COLUMNS, rows=[_row(p, s) for p, s in data["raw"].items()])
        args.rerender.write_text(json.dumps(data, indent=1) + "\n")
        return 0
    steps_per_s, timestep_s = _step_rate(args.scenarios[0])
    results: dict[str, Any] = {}
    for perception in args.perception:
        with tempfile.TemporaryDirectory(prefix="hopsim-throughput-") as tmp:
            work, cache = Path(tmp), Path(tmp) / "cache"
            _warm(cache, args.scenarios, perception, args.planner, work)
            grid = [*args.scenarios, "--planners", args.planner, "--seeds", args.seeds, "--perception", perception,
                    "--no-artifacts", *(["--set", f"max_hops={args.max_hops}"] if args.max_hops else [])]
            _batch(grid, cache, work / "run")
            results[perception] = summarise(_records(work / "run"), steps_per_s, timestep_s)
        print(perception, json.dumps(results[perception], indent=1), flush=True)
    columns = COLUMNS
    rows = [_row(p, s) for p, s in results.items()]
    print("| " + " | ".join(columns) + " |")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    if args.json:
        machine = machine_facts()
        out = {
            "order": 4, "title": "Throughput on fresh terrain seeds (one worker, no artefacts)",
            "summary": _summary(results),
            "command": "python " + " ".join(sys.argv),
            "seeds": f"{', '.join(args.scenarios)} seeds {args.seeds} ({args.planner})",
            "code_version": code_version(), "date": dt.date.today().isoformat(),
            "machine": f"{machine['cpu_model']}, {machine['n_cpus']} cores",
            "provenance": "measured with the command above, nothing else running (mission wall time as the batch "
                          "worker records it; terrain and world built per seed, calibration and landing model warm)",
            "columns": columns, "rows": rows, "readme_rows": list(range(len(rows))),
            "notes": [f"Physics floor: {steps_per_s:,.0f} MuJoCo steps/s at dt {timestep_s * 1000:g} ms on "
                      f"{args.scenarios[0]}; fly.physics is the hop's flight and landing less the frames' render; "
                      "other: the mission's time outside its hops and set-up stages (start, records)."],
            "raw": results,
        }
        args.json.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
