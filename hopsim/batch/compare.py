"""``hopsim compare RUN_DIR``: success rates with Wilson intervals, hops, progress, failure modes, McNemar.

Every number is computed from the store's mission rows, so compare works on a half-finished run
(the batch may still be writing: WAL) and gives the same table whatever order missions finished in.
"""

from __future__ import annotations

import csv
import io
import math
from collections import Counter
from dataclasses import asdict, dataclass, field
from itertools import combinations
from pathlib import Path
from typing import Any

from hopsim.batch.stats import McNemarResult, mcnemar_from_outcomes, wilson_interval
from hopsim.batch.store import SUCCESS, open_run

ALL = "ALL"  # pooled over scenarios (pairs are then (scenario, seed))
STATUS_ORDER = ("reached_goal", "collision", "unsafe_landing", "tipped", "no_safe_target", "max_hops",
                "perception_failed", "out_of_bounds", "physics_error", "crashed", "timeout")


@dataclass
class PlannerStats:
    scenario: str
    planner: str
    n: int
    successes: int
    success_rate: float
    ci_low: float  # Wilson 95 %
    ci_high: float
    mean_hops_to_goal: float | None  # over successful missions
    mean_progress_m: float | None  # start distance − final distance, over missions that report it
    mean_final_distance_m: float | None
    failures: dict[str, int] = field(default_factory=dict)  # status -> count (reached_goal excluded)


@dataclass
class PairStats:
    scenario: str
    planner_a: str
    planner_b: str
    result: McNemarResult
    pairing_mismatches: int = 0  # pairs whose terrain/noise signatures differ (should be 0)


@dataclass
class Comparison:
    run_dir: Path
    planners: list[str]
    scenarios: list[str]
    rows: list[PlannerStats]
    pairs: list[PairStats]
    statuses: list[str]  # failure statuses present, in canonical order


def _mean(values: list[float]) -> float | None:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return sum(vals) / len(vals) if vals else None


def pairing_signature(record: dict[str, Any]) -> str | None:
    """What two planners must share on one seed: terrain identity and hop-0 injected noise.

    Looked up under the names the mission record uses; None when the record carries neither.
    """
    parts: list[str] = []
    for key in ("terrain_hash", "terrain_key"):
        if record.get(key):
            parts.append(str(record[key]))
    terrain = record.get("terrain")
    if isinstance(terrain, dict):
        for key in ("hash", "cache_key"):
            if terrain.get(key):
                parts.append(str(terrain[key]))
    hops = record.get("hops") or []
    if hops:
        for key in ("noise", "injected_noise", "errors"):
            if hops[0].get(key) is not None:
                parts.append(repr(hops[0][key]))
    return "|".join(parts) or None


def _stats(scenario: str, planner: str, rows: list[dict[str, Any]]) -> PlannerStats:
    n = len(rows)
    k = sum(int(r["success"]) for r in rows)
    lo, hi = wilson_interval(k, n)
    fails = Counter(r["status"] for r in rows if r["status"] != SUCCESS)
    return PlannerStats(
        scenario, planner, n, k, k / n if n else float("nan"), lo, hi,
        _mean([r["n_hops"] for r in rows if r["success"]]),
        _mean([r["progress_m"] for r in rows]), _mean([r["final_distance_to_goal"] for r in rows]),
        dict(sorted(fails.items(), key=lambda kv: _status_rank(kv[0]))),
    )


def _status_rank(s: str) -> tuple[int, str]:
    return (STATUS_ORDER.index(s) if s in STATUS_ORDER else len(STATUS_ORDER), s)


def compare_store(run_dir: str | Path) -> Comparison:
    """Compute the comparison of a run directory (no files written)."""
    with open_run(run_dir) as store:
        meta = store.meta()
        missions = store.missions()
        # keyed by the record's own identity: a batch may be adding rows while we read (WAL)
        sigs = {(rec.get("scenario"), rec.get("planner"), rec.get("seed")): pairing_signature(rec)
                for rec in store.records()}
    planners = [p for p in meta.get("planners", []) if any(m["planner"] == p for m in missions)]
    planners += sorted({m["planner"] for m in missions} - set(planners))
    scenarios = [s for s in meta.get("scenarios", []) if any(m["scenario"] == s for m in missions)]
    scenarios += sorted({m["scenario"] for m in missions} - set(scenarios))
    groups = [*scenarios, ALL] if len(scenarios) > 1 else scenarios
    rows: list[PlannerStats] = []
    pairs: list[PairStats] = []
    for scen in groups:
        sel = [m for m in missions if scen in (ALL, m["scenario"])]
        by_planner = {p: [m for m in sel if m["planner"] == p] for p in planners}
        rows += [_stats(scen, p, by_planner[p]) for p in planners if by_planner[p]]
        outcomes = {p: {(m["scenario"], m["seed"]): bool(m["success"]) for m in by_planner[p]} for p in planners}
        for a, b in combinations(planners, 2):
            common = set(outcomes[a]) & set(outcomes[b])
            mism = 0
            for s, seed in common:
                sa, sb = sigs.get((s, a, seed)), sigs.get((s, b, seed))
                mism += int(bool(sa and sb and sa != sb))
            pairs.append(PairStats(scen, a, b, mcnemar_from_outcomes(outcomes[a], outcomes[b]), mism))
    statuses = sorted({s for r in rows for s in r.failures}, key=_status_rank)
    return Comparison(Path(run_dir), planners, scenarios, rows, pairs, statuses)


def _fmt(v: float | None, spec: str = ".2f") -> str:
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def table_rows(c: Comparison) -> tuple[list[str], list[list[str]]]:
    """The per-planner table as strings (shared by the console, Markdown and HTML)."""
    head = ["scenario", "planner", "n", "success", "95% CI", "hops to goal", "progress m", *c.statuses]
    body = [[r.scenario, r.planner, str(r.n), f"{r.successes}/{r.n} ({100 * r.success_rate:.0f}%)"
             if r.n else "–", f"{100 * r.ci_low:.0f}–{100 * r.ci_high:.0f}%", _fmt(r.mean_hops_to_goal, ".1f"),
             _fmt(r.mean_progress_m, ".1f"), *(str(r.failures.get(s, 0)) for s in c.statuses)] for r in c.rows]
    return head, body


def pair_rows(c: Comparison) -> tuple[list[str], list[list[str]]]:
    head = ["scenario", "A", "B", "pairs", "A only", "B only", "McNemar p", "pairing"]
    body = [[p.scenario, p.planner_a, p.planner_b, str(p.result.n_pairs), str(p.result.a_only),
             str(p.result.b_only), f"{p.result.p_value:.4g}",
             "ok" if not p.pairing_mismatches else f"{p.pairing_mismatches} MISMATCHED"] for p in c.pairs]
    return head, body


def format_text(c: Comparison) -> str:
    out = io.StringIO()
    for head, body in (table_rows(c), pair_rows(c)):
        widths = [max(len(x) for x in col) for col in zip(head, *body, strict=True)]
        out.write("  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)).rstrip() + "\n")
        out.write("  ".join("-" * w for w in widths) + "\n")
        for row in body:
            out.write("  ".join(x.ljust(w) for x, w in zip(row, widths, strict=True)).rstrip() + "\n")
        out.write("\n")
    return out.getvalue().rstrip() + "\n"


def format_markdown(c: Comparison) -> str:
    parts = [f"# Planner comparison: {c.run_dir.name}\n",
             "Success = status `reached_goal`; 95 % Wilson interval; hops to goal over successful missions; "
             "McNemar: exact two-sided binomial test on discordant seeds.\n"]
    for title, (head, body) in (("Success rates", table_rows(c)), ("Paired tests", pair_rows(c))):
        parts.append(f"\n## {title}\n\n| " + " | ".join(head) + " |\n|" + "---|" * len(head) + "\n")
        parts += ["| " + " | ".join(row) + " |\n" for row in body]
    return "".join(parts)


def write_csv(c: Comparison, path: Path) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["scenario", "planner", "n", "successes", "success_rate", "ci_low", "ci_high",
                    "mean_hops_to_goal", "mean_progress_m", "mean_final_distance_m",
                    *(f"n_{s}" for s in c.statuses)])
        for r in c.rows:
            d = asdict(r)
            w.writerow([*(d[k] if d[k] is not None else "" for k in list(d)[:10]),
                        *(r.failures.get(s, 0) for s in c.statuses)])
    with path.with_name(path.stem + "_pairs.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["scenario", "planner_a", "planner_b", "n_pairs", "a_only", "b_only", "p_value",
                    "pairing_mismatches"])
        for p in c.pairs:
            w.writerow([p.scenario, p.planner_a, p.planner_b, p.result.n_pairs, p.result.a_only,
                        p.result.b_only, p.result.p_value, p.pairing_mismatches])


def compare_run(run_dir: str | Path, *, quiet: bool = False) -> Comparison:
    """The ``hopsim compare`` command: print the table; write comparison.md/.csv (+ _pairs.csv) in RUN_DIR."""
    c = compare_store(run_dir)
    run = Path(run_dir)
    (run / "comparison.md").write_text(format_markdown(c))
    write_csv(c, run / "comparison.csv")
    if not quiet:
        print(format_text(c), end="")
    return c
