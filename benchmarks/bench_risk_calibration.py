"""The hop-risk model's calibration without flying again: re-plan the flown hops of dispersion runs.

    python benchmarks/bench_risk_calibration.py RUN_DIR [RUN_DIR ...] [--variant "KEY=VALUE;KEY=VALUE"]... \
        [--json benchmarks/results/risk_calibration.json]

Each RUN_DIR is a `hopsim dispersion` output flown with the risk model computed but not choosing
(`--set planner.risk.enabled=true --set planner.risk.max_hop_risk=1 --set planner.risk.weight=0
--set planner.risk.min_progress_fraction=0`): its targets are the binary planner's whatever the risk
settings, so every variant of the risk model can be scored on the same flown hops. For each flown hop
the start is replayed from its seeded stream (placement, noise, goal), the perfect map rebuilt and the
plan made again with each variant; the variant's predicted failures (the sum of its hop risks) stand
beside the hops that failed (collision, tipped, unsafe landing). The replayed start can differ from the
flown one by millimetres (the world's contact state after earlier hops), so a replayed target may be a
neighbouring pixel: its risk, not the flown one's, is what is summed. Each (run, variant) is replayed in a
fresh process, as a mission's one planner plans.
"""

from __future__ import annotations

import hopsim  # noqa: F401  # before numpy: it pins numpy's SIMD dispatch (hopsim/dispatch.py)

# isort: split

import argparse
import datetime
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

RISK_OUTCOMES = ("collision", "tipped", "unsafe_landing")
SCORING_ONLY = ["planner.risk.enabled=true", "planner.risk.max_hop_risk=1", "planner.risk.weight=0",
                "planner.risk.min_progress_fraction=0"]


def replay(run: Path, variants: list[list[str]]) -> dict[str, Any]:
    """Per flown hop of ``run``: its outcome and the hop risk of the replanned target under each variant."""
    from hopsim.batch import dispersion as disp
    from hopsim.config import load_scenario
    from hopsim.mission.execute import build_mission_world, mission_bounce_model
    from hopsim.planning.base import plan_context
    from hopsim.planning.factory import make_planner

    flown = json.loads((run / "dispersion.json").read_text())
    cfg = load_scenario(str(run / "config.yaml"), SCORING_ONLY)
    mw = build_mission_world(cfg)
    planners = []
    for v in variants:
        c = load_scenario(str(run / "config.yaml"), SCORING_ONLY + v)
        ctx = plan_context(c, footprint_radius_m=mw.world.footprint_radius_m, max_speed_mps=mw.max_speed_mps,
                           bounce=mission_bounce_model(c))
        planners.append(make_planner(c.planner, ctx))
    half_map = cfg.planner.map_margin * cfg.planner.d_max_m
    half_place = mw.terrain.size_m / 2 - half_map - 1.0
    hops = []
    for h in flown["hops"]:  # run_dispersion's stream, up to the plan
        rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 4242, h["index"]]))
        if not disp._place(mw.world, rng, half_place):
            continue
        s = disp.hop_start(cfg, mw, rng, half_map)
        risks = [p.plan(s.cloud, s.ground, s.goal, s.attitude).diagnostics.get("hop_risk") for p in planners]
        hops.append({"index": h["index"], "outcome": h["outcome"], "risks": risks})
    return {"scenario": flown["summary"]["scenario"], "seed": flown["summary"]["seed"], "hops": hops,
            "flown_by": flown.get("code_version")}


def _row(cell: dict[str, Any], n_variants: int) -> list[str]:
    hops = cell["hops"]
    failed = sum(h["outcome"] in RISK_OUTCOMES for h in hops)
    predicted = [sum(h["risks"][k] or 0.0 for h in hops) for k in range(n_variants)]
    return [cell["scenario"], str(cell["seed"]), str(len(hops)), str(failed)] + [f"{p:.1f}" for p in predicted]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path, help="hopsim dispersion output directories")
    ap.add_argument("--variant", action="append", default=None,
                    help="';'-separated --set items of one risk model variant (default: the shipped settings)")
    ap.add_argument("--json", type=Path, help="write the result file the results page renders")
    ap.add_argument("--title", default="The hop-risk model's calibration: predicted against failed hops on the "
                                        "binary planner's own targets (hopsim dispersion, perfect map)")
    ap.add_argument("--order", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--note", action="append", default=[])
    args = ap.parse_args()
    names = args.variant or [""]
    variants = [[kv for kv in v.split(";") if kv] for v in names]
    for run in args.runs:
        if not (run / "dispersion.json").is_file():
            print(f"error: {run / 'dispersion.json'} not found", file=sys.stderr)
            return 2
    # one fresh process per (run, variant): a variant is scored exactly as a mission's single planner plans
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn"), max_tasks_per_child=1) as pool:
        jobs = {(i, k): pool.submit(replay, run, [v])
                for i, run in enumerate(args.runs) for k, v in enumerate(variants)}
        cells = []
        for i in range(len(args.runs)):
            parts = [jobs[i, k].result() for k in range(len(variants))]
            cell = parts[0]
            for h in cell["hops"]:  # the same hops in every part: the replayed starts do not depend on the model
                h["risks"] = [next((g["risks"][0] for g in p["hops"] if g["index"] == h["index"]), None)
                              for p in parts]
            cells.append(cell)
            print(" | ".join(_row(cell, len(variants))), flush=True)
    rows = [_row(c, len(variants)) for c in cells]
    total = ["ALL", "", str(sum(int(r[2]) for r in rows)), str(sum(int(r[3]) for r in rows))] + [
        f"{sum(float(r[4 + k]) for r in rows):.1f}" for k in range(len(variants))]
    rows.append(total)
    print(" | ".join(total))
    if args.json:
        _write(args, names, rows, sorted({c["flown_by"] or "?" for c in cells}))
    return 0


def _write(args: argparse.Namespace, names: list[str], rows: list[list[str]], flown_by: list[str]) -> None:
    from hopsim.machine import machine_facts
    from hopsim.version import code_version

    settings = [n.replace(";", ", ") or "shipped defaults" for n in names]
    labels = [f"predicted ({v})" for v in settings]
    total = rows[-1]
    out = {
        "order": args.order, "title": args.title,
        "summary": f"Over {total[2]} perfectly mapped hops on {len(rows) - 1} (scenario, terrain seed) cells, "
                   f"{total[3]} ended the mission (collision, tipped, unsafe landing); the risk model predicted "
                   + ", ".join(f"{p} ({v})" for p, v in zip(total[4:], settings, strict=True)) + ".",
        "command": "python benchmarks/bench_risk_calibration.py " + " ".join(str(r) for r in args.runs)
                   + "".join(f" --variant '{n}'" for n in names if n) + f" --json {args.json}",
        "seeds": "the terrain seeds of the runs", "code_version": code_version(),
        "date": datetime.date.today().isoformat(), "machine": machine_facts()["cpu_model"],
        "provenance": "measured with the command above; the hops were flown by code " + ", ".join(flown_by)
                      + " (the targets do not depend on the risk settings)",
        "columns": ["scenario", "terrain seed", "hops", "failed hops", *labels],
        "rows": rows, "readme_rows": [], "notes": args.note,
    }
    args.json.write_text(json.dumps(out, indent=1, ensure_ascii=False) + "\n")


if __name__ == "__main__":
    raise SystemExit(main())
