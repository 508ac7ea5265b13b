"""The map and last-hop rules against the behaviour before them (legacy), on the same seeds, paired.

    S="flat-rocky rolling-hills valley-plateau crater-field terraced-hill crater-exit mesa-goal mars-hirise apollo15"
    B="--planners normal,protrusion --seeds 100-105 --workers 2 --no-artifacts"
    .venv/bin/hopsim batch $S $B --set mission.preset=legacy --out runs/map-last
    .venv/bin/hopsim batch $S $B --set mission.preset=legacy --set mapping.mode=fused --out runs/map-fused-clean
    .venv/bin/hopsim batch $S $B --out runs/goal-disk
    .venv/bin/python benchmarks/bench_fused_map.py --seeds 100-105 --json benchmarks/results/fused_map.json \\
        "legacy=runs/map-last" "legacy + fused map=runs/map-fused-clean" "default=runs/goal-disk"

Per scenario class and planner: each arm's successes (Wilson 95 %) and missions ending ``no_safe_target``,
and the exact McNemar p of each arm against the first, seed by seed; over the fused arms' hops: the next
hop's annulus covered by the fused map against the flight's own cloud (the same hops), the map's size,
and the planning time per hop (medians, printed only: batches run beside other work are no timing).
"""

from __future__ import annotations

import hopsim  # noqa: F401  # before numpy: it pins numpy's SIMD dispatch (hopsim/dispatch.py)

# isort: split

import argparse
import json
import statistics
from pathlib import Path
from typing import Any

import numpy as np

from hopsim.batch.spec import parse_seeds
from hopsim.batch.stats import mcnemar_exact, wilson_interval
from hopsim.batch.store import open_run
from hopsim.machine import machine_facts
from hopsim.status import NO_SAFE_TARGET, REACHED_GOAL

CLASSES = {"procedural": ("flat-rocky", "rolling-hills", "valley-plateau", "crater-field"),
           "climbing": ("terraced-hill", "crater-exit", "mesa-goal"), "real DEM": ("mars-hirise", "apollo15")}


def _records(run: Path, seeds: set[int]) -> dict[tuple[str, str, int], dict[str, Any]]:
    """A batch's records, or (a folder of ``hopsim run`` output folders, no batch.json) their record.json."""
    if not (run / "batch.json").is_file():
        found = (json.loads(f.read_text()) for f in sorted(run.glob("*/record.json")))
        return {(r["scenario"], r["planner"], int(r["seed"])): r for r in found if int(r["seed"]) in seeds}
    with open_run(run) as store:
        return {(r["scenario"], r["planner"], int(r["seed"])): r for r in store.records() if int(r["seed"]) in seeds}


def _arm_records(dirs: str, seeds: set[int]) -> dict[tuple[str, str, int], dict[str, Any]]:
    """One arm's records from one run directory or several (comma-separated; the first holding a mission wins)."""
    out: dict[tuple[str, str, int], dict[str, Any]] = {}
    for d in reversed([p for p in dirs.split(",") if p]):
        out.update(_records(Path(d), seeds))
    return out


def _rate(k: int, n: int) -> str:
    lo, hi = wilson_interval(k, n)
    return f"{k}/{n} ({100 * lo:.0f}–{100 * hi:.0f} %)"


def _row(label: str, planner: str, arms: list[dict], keys: list) -> list[str]:
    ok = [[arm[k]["status"] == REACHED_GOAL for k in keys] for arm in arms]
    cells = [label, planner]
    for i, arm in enumerate(arms):
        nst = sum(arm[k]["status"] == NO_SAFE_TARGET for k in keys)
        cell = f"{_rate(sum(ok[i]), len(keys))}, {nst} nst"
        if i:
            t = mcnemar_exact(sum(a and not b for a, b in zip(ok[0], ok[i], strict=True)),
                              sum(b and not a for a, b in zip(ok[0], ok[i], strict=True)), len(keys))
            cell += f", p {t.p_value:.2g} ({t.a_only}/{t.b_only})"
        cells.append(cell)
    return cells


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
    out.update(_position_numbers(records))
    if fused:
        out.update(cover_flight=statistics.mean(flight), cover_fused=statistics.mean(fused), hops=len(fused),
                   max_points=max(points), max_mb=max(mbytes) / 1e6)
    return out


def _position_numbers(records: dict) -> dict[str, float]:
    """The rover's position error against the truth (vision: the estimate after each landing, ICP
    included), over all perceived hops and at each mission's last landing; and the hops where ICP left
    the launch position more than 5 cm worse than dead reckoning."""
    per_hop, last, worse, icp = [], [], 0, 0
    for r in records.values():
        errs = [h["perception"]["position_error_m"] for h in r["hops"]
                if (h.get("perception") or {}).get("position_error_m") is not None]
        per_hop += errs
        if errs:
            last.append(errs[-1])
        for h in r["hops"]:
            p = h.get("perception") or {}
            if p.get("icp_applied") and p.get("launch_error_after_icp_m") is not None:
                icp += 1
                worse += p["launch_error_after_icp_m"] > p["launch_error_before_icp_m"] + 0.05
    if not per_hop:
        return {}
    return {"pos_err_median_m": statistics.median(per_hop), "pos_err_p90_m": float(np.percentile(per_hop, 90)),
            "pos_err_last_mean_m": statistics.mean(last), "icp_hops": icp, "icp_worse_5cm": worse}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("arms", nargs="+", help="LABEL=RUN_DIR[,RUN_DIR...], the baseline first (an arm may "
                                            "span several runs: each mission is read from the first that has it)")
    ap.add_argument("--seeds", required=True, help="the seeds every run holds, e.g. 100-105")
    ap.add_argument("--json", type=Path, help="write the result file the results page renders")
    ap.add_argument("--provenance", default="measured with the commands above", help="for the result file")
    ap.add_argument("--command", help="the commands that made the runs (default: the oracle ones above)")
    ap.add_argument("--order", type=int, default=6, help="the result file's place on the page")
    ap.add_argument("--title", default="The fused map and the last hop into the goal disk, against legacy (oracle)")
    ap.add_argument("--summary", default=(
        "Against the behaviour before 2026-12-21 (legacy), paired seed by seed on 9 scenarios: the default's "
        "last hop into the goal disk (mission.goal_approach=disk) removed every no_safe_target of the normal "
        "planner on the procedural scenarios; the fused map (mapping.mode=fused) gained nothing for normal and "
        "cost protrusion 6 missions."))
    ap.add_argument("--readme-rows", type=int, nargs="*", default=[0, 1], help="rows the README shows")
    ap.add_argument("--note", action="append", default=[], help="a note to add after the measured ones")
    args = ap.parse_args()
    seeds = set(parse_seeds(args.seeds))
    labels = [a.split("=", 1)[0] for a in args.arms]
    arms = [_arm_records(a.split("=", 1)[1], seeds) for a in args.arms]
    rows = []
    for label, scenarios in CLASSES.items():
        for planner in ("normal", "protrusion"):
            keys = sorted(k for k in arms[0] if all(k in a for a in arms) and k[0] in scenarios and k[1] == planner)
            if keys:
                rows.append(_row(label, planner, arms, keys))
    nums = {lab: _hop_numbers(a) for lab, a in zip(labels, arms, strict=True)}
    columns = ["class", "planner", *labels]
    print("| " + " | ".join(columns) + " |\n|" + "---|" * len(columns))
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print(json.dumps(nums, indent=1))
    if args.json:
        _write(args, columns, rows, labels, nums, arms)


def _write(args: argparse.Namespace, columns: list[str], rows: list, labels: list[str], nums: dict,
           arms: list[dict]) -> None:
    # the code that made the runs (their records say), not the code that reads them
    versions = ", ".join(sorted({r["code_version"] for a in arms for r in a.values()}))
    notes = ["Each cell: successes (95 % Wilson interval), missions ending no_safe_target (nst), and against "
             f"the first arm ({labels[0]}) the exact McNemar p (first only / this only)."]
    for lab in labels:
        n = nums[lab]
        if "cover_fused" in n:
            notes.append(f"{lab}, over its {n['hops']} perceived hops: the next hop's annulus (d_min..d_max "
                         f"around where the rover came to rest) is {100 * n['cover_fused']:.1f} % covered by the "
                         f"fused map against {100 * n['cover_flight']:.1f} % by the flight's own cloud; the map's "
                         f"largest: {n['max_points']:,} points, {n['max_mb']:.1f} MB.")
    for lab in labels:
        n = nums[lab]
        if "pos_err_median_m" in n:
            notes.append(f"{lab}: position error against the truth after each landing, median "
                         f"{100 * n['pos_err_median_m']:.1f} cm, p90 {100 * n['pos_err_p90_m']:.1f} cm, at the "
                         f"missions' last landing {100 * n['pos_err_last_mean_m']:.1f} cm on average; ICP left the "
                         f"launch position > 5 cm worse than dead reckoning on {n['icp_worse_5cm']} of its "
                         f"{n['icp_hops']} hops.")
    notes.append("Planning time is not compared here: the arms ran at different times beside other work "
                 "(benchmarks/bench_planner.py times the planner alone).")
    notes.extend(args.note)
    out = {
        "order": args.order, "title": args.title, "summary": args.summary, "readme_rows": args.readme_rows,
        "command": args.command or __doc__.split("\n\n")[1].strip().replace("    ", ""),
        "seeds": args.seeds, "code_version": versions, "date": _today(),
        "machine": machine_facts()["cpu_model"], "provenance": args.provenance,
        "columns": columns, "rows": rows, "notes": notes,
    }
    args.json.write_text(json.dumps(out, indent=2, ensure_ascii=False) + "\n")


def _today() -> str:
    import datetime

    return datetime.date.today().isoformat()


if __name__ == "__main__":
    main()
