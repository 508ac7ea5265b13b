"""Vision against the oracle on the same seeds: success (Wilson 95 %), failures, paired McNemar, cost.

    .venv/bin/python benchmarks/vision_vs_oracle.py ORACLE_RUN VISION_RUN [VISION_RUN ...] [--seeds 0-9]

Prints a Markdown table per (scenario, planner) for the seeds both runs hold (``--seeds`` restricts
them), plus, inside each run, normal against protrusion. "Cost" is the success-rate difference
oracle − vision and the vision failures that the oracle did not have on the same seed.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

from hopsim.batch.spec import parse_seeds
from hopsim.batch.stats import mcnemar_exact, wilson_interval
from hopsim.batch.store import open_run
from hopsim.machine import machine_facts
from hopsim.status import REACHED_GOAL


def outcomes(run: Path) -> dict[tuple[str, str, int], str]:
    with open_run(run) as store:
        return {(r["scenario"], r["planner"], int(r["seed"])): r["status"] for r in store.records()}


def _rate(statuses: list[str]) -> str:
    k, n = sum(s == REACHED_GOAL for s in statuses), len(statuses)
    lo, hi = wilson_interval(k, n)
    return f"{k}/{n} ({100 * lo:.0f}–{100 * hi:.0f} %)"


def _failures(statuses: list[str]) -> str:
    c = Counter(s for s in statuses if s != REACHED_GOAL)
    return ", ".join(f"{k} {v}" for k, v in c.most_common()) or "–"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("oracle", type=Path)
    ap.add_argument("vision", type=Path, nargs="+", help="vision runs (their missions are pooled)")
    ap.add_argument("--seeds", default=None)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    o = outcomes(args.oracle)
    v = {k: s for run in args.vision for k, s in outcomes(run).items()}
    keep = set(parse_seeds(args.seeds)) if args.seeds else None
    keys = sorted(k for k in v if k in o and (keep is None or k[2] in keep))
    cells = sorted({(s, p) for s, p, _ in keys})
    print("| scenario | planner | oracle | vision | McNemar p (oracle only / vision only) | vision failures |")
    print("|---|---|---|---|---|---|")
    rows = []
    for scen, planner in [*cells, *[("all", p) for p in sorted({p for _, p in cells})]]:
        ks = [k for k in keys if (scen == "all" or k[0] == scen) and k[1] == planner]
        so, sv = [o[k] for k in ks], [v[k] for k in ks]
        a = sum(x == REACHED_GOAL and y != REACHED_GOAL for x, y in zip(so, sv, strict=True))
        b = sum(y == REACHED_GOAL and x != REACHED_GOAL for x, y in zip(so, sv, strict=True))
        p = mcnemar_exact(a, b, len(ks)).p_value
        print(f"| {scen} | {planner} | {_rate(so)} | {_rate(sv)} | {p:.2g} ({a} / {b}) | {_failures(sv)} |")
        rows.append({"scenario": scen, "planner": planner, "oracle": so, "vision": sv, "p": p})
    print("\nnormal vs protrusion inside each run (paired by scenario, seed):")
    for label, run in (("oracle", o), ("vision", v)):
        seeds = {(s, seed) for s, _, seed in keys}
        a = sum(run.get((s, "normal", x)) == REACHED_GOAL and run.get((s, "protrusion", x)) != REACHED_GOAL
                for s, x in seeds)
        b = sum(run.get((s, "protrusion", x)) == REACHED_GOAL and run.get((s, "normal", x)) != REACHED_GOAL
                for s, x in seeds)
        print(f"  {label}: normal only {a}, protrusion only {b}, exact McNemar p = {mcnemar_exact(a, b).p_value:.2g}")
    if args.json:
        args.json.write_text(json.dumps({"machine": machine_facts(), "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
