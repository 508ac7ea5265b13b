"""The fused map against the last flight's, on the same seeds: success, no_safe_target, annulus cover, cost.

    S="flat-rocky rolling-hills valley-plateau crater-field terraced-hill crater-exit mesa-goal mars-hirise apollo15"
    .venv/bin/hopsim batch $S --planners normal,protrusion --seeds 100-105 --workers 2 --no-artifacts \\
        --set mapping.mode=fused --out runs/map-fused
    .venv/bin/hopsim batch $S --planners normal,protrusion --seeds 100-105 --workers 2 --no-artifacts \\
        --set mapping.mode=last_flight --out runs/map-last
    .venv/bin/python benchmarks/bench_fused_map.py runs/map-last runs/map-fused --seeds 100-105 \\
        --json benchmarks/results/fused_map.json

Per scenario class and planner: successes of each arm (Wilson 95 %), the exact McNemar p of the pairs,
the missions ending ``no_safe_target``; over the fused arm's hops: the next hop's annulus covered by the
fused map against the flight's own cloud (the same hops), the map's size, and the planning time per hop
of both arms (medians; the batch ran two missions at a time, so times compare only with each other).
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path
from typing import Any

from hopsim.batch.spec import parse_seeds
from hopsim.batch.stats import mcnemar_exact, wilson_interval
from hopsim.batch.store import open_run
from hopsim.machine import machine_facts
from hopsim.status import NO_SAFE_TARGET, REACHED_GOAL
from hopsim.version import code_version

CLASSES = {"procedural": ("flat-rocky", "rolling-hills", "valley-plateau", "crater-field"),
           "climbing": ("terraced-hill", "crater-exit", "mesa-goal"), "real DEM": ("mars-hirise", "apollo15")}


def _records(run: Path, seeds: set[int]) -> dict[tuple[str, str, int], dict[str, Any]]:
    with open_run(run) as store:
        return {(r["scenario"], r["planner"], int(r["seed"])): r for r in store.records() if int(r["seed"]) in seeds}


def _rate(k: int, n: int) -> str:
    lo, hi = wilson_interval(k, n)
    return f"{k}/{n} ({100 * lo:.0f}–{100 * hi:.0f} %)"


def _row(label: str, planner: str, last: dict, fused: dict, keys: list) -> list[str]:
    a = [last[k]["status"] == REACHED_GOAL for k in keys]
    b = [fused[k]["status"] == REACHED_GOAL for k in keys]
    test = mcnemar_exact(sum(x and not y for x, y in zip(a, b, strict=True)),
                         sum(y and not x for x, y in zip(a, b, strict=True)), len(keys))
    nst = [sum(d[k]["status"] == NO_SAFE_TARGET for k in keys) for d in (last, fused)]
    return [label, planner, _rate(sum(a), len(keys)), _rate(sum(b), len(keys)),
            f"{test.p_value:.2g} ({test.a_only} / {test.b_only})", f"{nst[0]} → {nst[1]}"]


def _hop_numbers(records: dict) -> dict[str, float]:
    """Medians over the hops that recorded them; the map's largest size."""
    flight, fused, points, mbytes, plan = [], [], [], [], []
    for r in records.values():
        for h in r["hops"]:
            p = h.get("perception") or {}
            if "annulus_coverage_map" in p:
                flight.append(p["annulus_coverage_flight"])
                fused.append(p["annulus_coverage_map"])
                points.append(p["map_points"])
                mbytes.append(p["map_bytes"])
            t = (h.get("timing_s") or {}).get("plan")
            if t is not None and h["planner_used"] != "blind":
                plan.append(t)
    out = {"plan_s_median": statistics.median(plan) if plan else float("nan")}
    if fused:
        out.update(cover_flight=statistics.mean(flight), cover_fused=statistics.mean(fused), hops=len(fused),
                   max_points=max(points), max_mb=max(mbytes) / 1e6)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("last", type=Path, help="the run with mapping.mode=last_flight")
    ap.add_argument("fused", type=Path, help="the run with mapping.mode=fused")
    ap.add_argument("--seeds", required=True, help="the seeds both runs hold, e.g. 100-105")
    ap.add_argument("--json", type=Path, help="write the result file the results page renders")
    args = ap.parse_args()
    seeds = set(parse_seeds(args.seeds))
    last, fused = _records(args.last, seeds), _records(args.fused, seeds)
    rows = []
    for label, scenarios in CLASSES.items():
        for planner in ("normal", "protrusion"):
            keys = sorted(k for k in last if k in fused and k[0] in scenarios and k[1] == planner)
            if keys:
                rows.append(_row(label, planner, last, fused, keys))
    nums_fused, nums_last = _hop_numbers(fused), _hop_numbers(last)
    print("| class | planner | last flight | fused | McNemar p (last only / fused only) | no_safe_target |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print(json.dumps({"fused": nums_fused, "last_flight": nums_last}, indent=1))
    if args.json:
        _write(args, rows, nums_fused, nums_last)


def _write(args: argparse.Namespace, rows: list, nf: dict, nl: dict) -> None:
    notes = [f"Fused arm, over its {nf['hops']} perceived hops: the next hop's annulus (d_min..d_max around "
             f"where the rover came to rest) is {100 * nf['cover_fused']:.1f} % covered by the fused map against "
             f"{100 * nf['cover_flight']:.1f} % by the flight's own cloud, on the same hops.",
             f"The fused map's largest size: {nf['max_points']:,} points, {nf['max_mb']:.1f} MB (84 bytes a point; "
             "bounded by mapping.window_m and mapping.max_points).",
             f"Planning time per planned hop, median: {nl['plan_s_median']:.2f} s on the last flight, "
             f"{nf['plan_s_median']:.2f} s on the fused map (two missions at a time on 2 cores: a ratio, "
             "not an idle figure)."]
    out = {
        "order": 6, "title": "Fused map against the last flight's (oracle), 9 scenarios × 2 planners",
        "summary": "Planning on every flight so far (mapping.mode=fused) against the paper's per-hop map, "
                   "paired seed by seed.",
        "command": __doc__.split("\n\n")[1].strip().replace("    ", ""),
        "seeds": args.seeds, "code_version": code_version(), "date": _today(),
        "machine": machine_facts()["cpu_model"], "provenance": "measured with the commands above",
        "columns": ["class", "planner", "last flight", "fused", "McNemar p (last only / fused only)",
                    "no_safe_target (last → fused)"],
        "rows": rows, "notes": notes,
    }
    args.json.write_text(json.dumps(out, indent=2, ensure_ascii=False) + "\n")


def _today() -> str:
    import datetime

    return datetime.date.today().isoformat()


if __name__ == "__main__":
    main()
