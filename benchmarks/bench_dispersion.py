"""The landing-model table: `hopsim dispersion` on every shipped scenario at two or more terrain seeds
(perfect map, oracle), with coverage, refused starts and per-hop risk by cause.

    python benchmarks/bench_dispersion.py [--hops 200] [--seeds 0,1] [--workers 2] [--out runs/dispersion-v3] \
        [--json benchmarks/results/dispersion_coverage.json]

Each cell is one `hopsim dispersion SCENARIO --seed S --hops N` command (printed), in its own process; a cell
whose dispersion.json exists is read, not re-run. The hops are planned at the scenario's confidence; the
1-σ coverage is read from the same hops (each touchdown's radius is in units of the planned 1-σ axes, so
"inside 1 σ" does not depend on the confidence the target was cleared at).
"""

from __future__ import annotations

import argparse
import datetime
import json
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RISK_OUTCOMES = ("collision", "tipped", "unsafe_landing")
TITLE = "The landing model on every shipped scenario (hopsim dispersion, perfect map)"


def _cells(args: argparse.Namespace) -> list[tuple[str, int, Path, list[str]]]:
    scenarios = args.scenarios or sorted(p.stem for p in (ROOT / "scenarios").glob("*.yaml"))
    jobs = []
    for scenario in scenarios:
        for seed in (int(s) for s in args.seeds.split(",")):
            out = Path(args.out) / f"{scenario}-seed{seed}"
            cmd = [sys.executable, "-m", "hopsim.cli", "dispersion", scenario, "--hops", str(args.hops),
                   "--seed", str(seed), "--out", str(out)] + [a for kv in args.set for a in ("--set", kv)]
            jobs.append((scenario, seed, out, cmd))
    return jobs


def _risk(s: dict[str, Any]) -> str:
    f = s["failures"]
    counts = [s["outcomes"].get(o, 0) for o in RISK_OUTCOMES]
    return f"{sum(counts)} ({100 * sum(counts) / max(s['n_hops'], 1):.1f} %): " + " / ".join(map(str, counts)) + (
        f"; of all {f['n_failed']} failed, touchdown inside the ellipse {f['touchdown_in_ellipse']['inside']}"
        if f["n_failed"] else "")


def _phases(s: dict[str, Any]) -> str:
    parts = []
    for outcome, phases in s["failures"]["by_outcome_and_phase"].items():
        parts.append(f"{outcome}: " + ", ".join(f"{p} {n}" for p, n in sorted(phases.items())))
    return "; ".join(parts) or "–"


def _row(scenario: str, seed: int, s: dict[str, Any]) -> list[str]:
    one = s["touchdown_coverage_by_level"]["0.3935"]
    refused = sum(s["refused"].values())
    return [scenario, str(seed), str(s["n_hops"]), f"{refused} ({100 * (s['refused_fraction'] or 0):.1f} %)",
            f"{s['touchdown_coverage']:.3f}", f"{one:.3f}", f"{s['rest_coverage']:.3f}",
            f"{s['std_along_over_sigma']:.2f} / {s['std_across_over_sigma']:.2f}", _risk(s), _phases(s)]


COLUMNS = ["scenario", "terrain seed", "hops flown", "refused starts", "touchdown coverage (p = 0.9)",
           "1-σ coverage (0.394)", "rest coverage", "spread along / across (σ)",
           "failed hops: collision / tipped / unsafe", "when they failed"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hops", type=int, default=200)
    ap.add_argument("--seeds", default="0,1", help="terrain seeds, comma-separated")
    ap.add_argument("--scenarios", nargs="*", help="default: every shipped scenario")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="runs/dispersion-v3")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a config override for every cell (repeatable), e.g. planner.risk.enabled=true")
    ap.add_argument("--baseline", help="an earlier run's --out: its same cells as extra columns")
    ap.add_argument("--readme-summary-only", action="store_true",
                    help="the README shows the result's summary line only (readme_rows [])")
    ap.add_argument("--title", default=TITLE, help="the result file's title")
    ap.add_argument("--order", type=int, default=3, help="the result file's place on the results page")
    ap.add_argument("--json", type=Path, help="write the result file the results page renders")
    ap.add_argument("--note", action="append", default=[], help="a further note for the result file (repeatable)")
    args = ap.parse_args()
    jobs = _cells(args)

    def run(job: tuple) -> None:
        out, cmd = job[2], job[3]
        if not (out / "dispersion.json").exists():
            print(" ".join(cmd[2:]), flush=True)
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)

    with ThreadPoolExecutor(args.workers) as pool:
        list(pool.map(run, jobs))
    results = [json.loads((out / "dispersion.json").read_text()) for _, _, out, _ in jobs]
    summaries = [r["summary"] for r in results]
    # the code that flew the hops (dispersion.json says since 2026-12-21); else the code reading them
    args.code_versions = sorted({r.get("code_version", "") for r in results} - {""})
    rows = [_row(sc, seed, s) for (sc, seed, _, _), s in zip(jobs, summaries, strict=True)]
    columns = list(COLUMNS)
    if args.baseline:  # the same cells of an earlier run, side by side (same starts' seeds, other code)
        columns += ["mean hop (m)", "predicted failures", "baseline: failed hops, refused, mean hop (m)"]
        for row, r, (sc, seed, _, _) in zip(rows, results, jobs, strict=True):
            base = json.loads((Path(args.baseline) / f"{sc}-seed{seed}" / "dispersion.json").read_text())
            pred = r["summary"].get("predicted_failures")
            row += [f"{_mean_hop(r):.2f}", "–" if pred is None else f"{pred:.1f}",
                    f"{_risk(base['summary']).split(':')[0]}, {sum(base['summary']['refused'].values())}, "
                    f"{_mean_hop(base):.2f}"]
    args.columns = columns
    print("| " + " | ".join(columns) + " |\n|" + "---|" * len(columns))
    for r in rows:
        print("| " + " | ".join(r) + " |")
    if args.json:
        _write(args, rows, summaries, _breakdown(results))
    return 0


def _mean_hop(result: dict[str, Any]) -> float:
    """Mean planned hop distance of the flown hops, m."""
    flown = [h["distance_m"] for h in result["hops"] if h["launched"]]
    return sum(flown) / max(len(flown), 1)


def _breakdown(results: list[dict[str, Any]]) -> str:
    """One line over every cell: failed hops by outcome and phase, touchdown inside the ellipse, and for
    collisions whether the plan's own flat map had called the struck rock flat."""
    from collections import Counter

    phase, inside, rock = Counter(), Counter(), Counter()
    for r in results:
        for h in r["hops"]:
            f = h.get("failure") if h["launched"] else None
            if not f:
                continue
            ph = "bounce k" if f["phase"].startswith("bounce") else f["phase"]
            phase[f"{f['outcome']} ({ph})"] += 1
            inside[f["touchdown_in_ellipse"]] += 1
            if f["outcome"] == "collision" and f.get("planner_map"):
                seen = f["planner_map"]["hit_rock_flat"]
                rock["called flat" if seen else ("marked" if seen is False else "off")] += 1
    return (f"All cells: {sum(phase.values())} failed hops: " + ", ".join(f"{k} {v}" for k, v in phase.most_common())
            + f"; touchdown inside the planned ellipse {inside[True]}, outside {inside[False]}; the rock a collision "
            "struck was, in the plan's own flat map: " + ", ".join(f"{k} {v}" for k, v in rock.most_common()) + ".")


def _write(args: argparse.Namespace, rows: list[list[str]], summaries: list[dict[str, Any]], breakdown: str) -> None:
    from hopsim.machine import machine_facts
    from hopsim.version import code_version

    flown = sum(s["n_hops"] for s in summaries)
    failed = sum(s["outcomes"].get(o, 0) for s in summaries for o in RISK_OUTCOMES)
    starts = sum(s["starts"] for s in summaries)
    refused = sum(sum(s["refused"].values()) for s in summaries)
    td = [s["touchdown_coverage"] for s in summaries]
    predicted = [s.get("predicted_failures") for s in summaries]
    out = {
        "order": args.order, "title": args.title,
        "summary": (f"Over {flown} perfectly mapped hops on {len(summaries)} (scenario, terrain seed) cells, "
                    f"{failed} ({100 * failed / flown:.1f} %) ended the mission (collision, tipped, unsafe "
                    f"landing); {refused} of {starts} starts ({100 * refused / starts:.1f} %) were refused; "
                    f"touchdown coverage {min(td):.3f}–{max(td):.3f} against 0.9."
                    + (f" The planner's risk model predicted {sum(predicted):.1f} failed hops."
                       if predicted and None not in predicted else "")),
        "command": f"python benchmarks/bench_dispersion.py --hops {args.hops} --seeds {args.seeds} "
                   + (f"--scenarios {' '.join(args.scenarios)} " if args.scenarios else "")
                   + "".join(f"--set {kv} " for kv in args.set)
                   + (f"--title {shlex.quote(args.title)} --order {args.order} " if args.title != TITLE else "")
                   + (f"--baseline {args.baseline} " if args.baseline else "")
                   + ("--readme-summary-only " if args.readme_summary_only else "")
                   + f"--workers {args.workers} --out {args.out} --json {args.json}",
        "seeds": f"terrain seeds {args.seeds} of each scenario, {args.hops} flown hops per cell",
        "code_version": ", ".join(args.code_versions) or code_version(), "date": datetime.date.today().isoformat(),
        "machine": machine_facts()["cpu_model"], "provenance": "measured with the command above",
        "columns": args.columns, "rows": rows, **({"readme_rows": []} if args.readme_summary_only else {}),
        "notes": ["Coverage: fraction of flown hops whose touchdown (rest) lies inside the cleared ellipse "
                  "(predicted rest region); 1-σ coverage from the same hops. Refused: starts where the planner "
                  "found no target (not flown, replaced by the next seeded start). Failed hops: outcome counts, "
                  "the number whose touchdown was inside the planned ellipse, and the phase of the failure "
                  "(first impact = the ground phase touchdown began; bounce k = after the k-th bounce; at rest = "
                  "came to rest on a slope over α). Each failed hop's rock, rest slope and tilt are in its "
                  "dispersion.json (hops[].failure).", breakdown, *args.note],
    }
    args.json.write_text(json.dumps(out, indent=2, ensure_ascii=False) + "\n")


if __name__ == "__main__":
    raise SystemExit(main())
