"""Missions with and without the hop-risk planner on the same seeds (oracle perception), paired by seed.

    python benchmarks/bench_risk_missions.py [--seeds 0-9] [--workers 2] [--out /tmp/runs/risk-missions]
        [--json benchmarks/results/risk_missions.json]

Runs (or resumes) two `hopsim batch` runs of one planner (``--planner``, default normal) on the regression
batch's scenarios (or ``--scenarios``),
one with the shipped defaults (the binary safe region) and one with `--set planner.risk.enabled=true`,
then pairs them with `hopsim compare` (exact McNemar per scenario) and writes the result file the
results page renders.
"""

from __future__ import annotations

import argparse
import datetime
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("flat-rocky", "rolling-hills", "valley-plateau", "crater-field", "terraced-hill", "mars-hirise",
             "apollo15")
ARMS = {"binary": [], "risk": ["--set", "planner.risk.enabled=true"]}


def _batch(out: Path, scenarios: list[str], planner: str, seeds: str, workers: int, extra: list[str]) -> None:
    cmd = [sys.executable, "-m", "hopsim.cli", "batch", *scenarios, "--planners", planner, "--seeds", seeds,
           "--perception", "oracle", "--workers", str(workers), "--no-artifacts", "--no-progress", "--out", str(out),
           *extra]
    print(" ".join(cmd[2:]), flush=True)
    subprocess.run(cmd, check=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), help="default: the regression batch's 7")
    ap.add_argument("--planner", default="normal", help="the planner both arms run")
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="/tmp/runs/risk-missions")
    ap.add_argument("--order", type=int, default=12, help="position of the section in the results page")
    ap.add_argument("--title", default="The hop-risk planner in missions: normal planner, oracle perception, "
                                       "paired by seed", help="section title in the results page")
    ap.add_argument("--json", type=Path, help="write the result file the results page renders")
    ap.add_argument("--note", action="append", default=[], help="a further note for the result file (repeatable)")
    args = ap.parse_args()
    from hopsim.batch.compare import compare_stores

    dirs = {arm: Path(args.out) / arm for arm in ARMS}
    for arm, extra in ARMS.items():
        _batch(dirs[arm], args.scenarios, args.planner, args.seeds, args.workers, extra)
    c = compare_stores(dirs["binary"], dirs["risk"], ("binary", "risk"))
    rows = []
    for p in c.pairs:
        a, b = c.row(p.scenario, p.planner, "binary"), c.row(p.scenario, p.planner, "risk")
        fail = [s for s in c.statuses if a.failures.get(s, 0) or b.failures.get(s, 0)]
        rows.append([p.scenario, f"{a.successes}/{a.n}", f"{b.successes}/{b.n}",
                     f"{p.result.a_only} / {p.result.b_only}", f"{p.result.p_value:.3g}",
                     ", ".join(f"{s} {a.failures.get(s, 0)}" for s in fail) or "–",
                     ", ".join(f"{s} {b.failures.get(s, 0)}" for s in fail) or "–",
                     f"{a.mean_hops_to_goal or 0:.1f} / {b.mean_hops_to_goal or 0:.1f}"])
        print(" | ".join(rows[-1]))
    if args.json:
        _write(args, rows, c)
    return 0


def _write(args: argparse.Namespace, rows: list[list[str]], c) -> None:
    from hopsim.machine import machine_facts

    total = next(r for r in rows if r[0] == "ALL")
    versions = sorted({json.loads(f.read_text()).get("code_version") or "" for d in c.run_dirs
                       for f in Path(d).rglob("record.json")} - {""})  # the code that flew the missions
    out = {
        "order": args.order, "title": args.title,
        "summary": f"On {_which(args.scenarios)} × seeds {args.seeds} the {args.planner} planner reached the goal "
                   f"in {total[1]} missions with the binary rule and in {total[2]} with the risk model (discordant "
                   f"pairs {total[3]}, "
                   f"McNemar p {total[4]}).",
        "command": f"python benchmarks/bench_risk_missions.py{_scenario_args(args.scenarios)}"
                   + (f" --planner {args.planner}" if args.planner != "normal" else "") + f" --seeds {args.seeds} "
                   f"--workers {args.workers} --out {args.out} --json {args.json}"
                   + (f" --order {args.order} --title '{args.title}'" if args.order != 12 else ""),
        "seeds": f"{args.seeds} of each scenario", "code_version": ", ".join(versions) or _code_version(),
        "date": datetime.date.today().isoformat(), "machine": machine_facts()["cpu_model"],
        "provenance": "measured with the command above",
        "columns": ["scenario", "binary: goals", "risk: goals", "binary only / risk only", "exact McNemar p",
                    "binary failures", "risk failures", "hops to goal (binary / risk)"],
        "rows": rows, "readme_rows": [],
        "notes": ["planner.risk as of this code version (docs/usage.md): the risk per metre of progress, cap 1 %, "
                  "fallback, a target keeps half the best progress. The binary arm is the shipped default "
                  "(its code version may be an earlier one where the default path is the same).", *args.note],
    }
    args.json.write_text(json.dumps(out, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    print(f"wrote {args.json}")


def _which(scenarios: list[str]) -> str:
    if list(scenarios) == list(SCENARIOS):
        return "the regression batch's 7 scenarios"
    return f"{len(scenarios)} scenarios ({', '.join(scenarios)})"


def _scenario_args(scenarios: list[str]) -> str:
    return "" if list(scenarios) == list(SCENARIOS) else " --scenarios " + " ".join(scenarios)


def _code_version() -> str:
    from hopsim.version import code_version

    return code_version()


if __name__ == "__main__":
    raise SystemExit(main())
