"""``hopsim compare``: success rates with Wilson intervals, hops, progress, failure modes, McNemar.

Two forms, with the same statistics:

* ``hopsim compare RUN_DIR`` compares the planners of one run, paired by (scenario, seed)
  (:func:`compare_store`, :func:`compare_run`; files ``comparison.md``/``.csv``/``_pairs.csv``).
* ``hopsim compare RUN_A RUN_B [--labels A,B]`` treats two runs as two arms (e.g. a ``--set`` flag off
  and on, or oracle vs vision perception) and compares them per (scenario, planner) present in both,
  paired by seed (:func:`compare_stores`, :func:`compare_runs`; files ``comparison_runs.md``/``.csv``/
  ``_pairs.csv``).

Every number is computed from the store's mission rows, so compare works on a half-finished run
(the batch may still be writing: WAL) and gives the same table whatever order missions finished in.
"""

from __future__ import annotations

import csv
import json
import math
import sys
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import combinations
from pathlib import Path
from typing import Any

from hopsim.batch.stats import McNemarResult, mcnemar_from_outcomes, wilson_interval
from hopsim.batch.store import open_run
from hopsim.errors import UserError
from hopsim.machine import machine_differences
from hopsim.records.schema import FlownHopRecord, MissionRecord
from hopsim.status import OK, STATUS_ORDER, SUCCESS

ALL = "ALL"  # pooled over scenarios (pairs are then (scenario, seed))
RUNS_STEM = "comparison_runs"  # file stem of the two-run form (the one-run form writes comparison.*)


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
    machine_warning: str | None = None  # the records were written on machines whose bits may differ


@dataclass
class ArmPair:
    """Arm A vs arm B for one (scenario, planner): McNemar over the seeds both runs have."""

    scenario: str
    planner: str
    result: McNemarResult  # a_only / b_only: paired seeds on which only run A / only run B reached the goal
    unpaired_a: int  # missions run in arm A only (no partner seed in B): left out of the pairing
    unpaired_b: int
    pairing_mismatches: int = 0  # pairs whose terrain/noise signatures differ between the runs


@dataclass
class RunsComparison:
    """Two runs as two arms, per (scenario, planner) present in both."""

    run_dirs: tuple[Path, Path]
    labels: tuple[str, str]
    metas: tuple[dict[str, Any], dict[str, Any]]  # each store's meta (perception, overrides, ...)
    planners: list[str]
    scenarios: list[str]
    rows: list[tuple[str, PlannerStats]]  # (arm label, stats): arm A then arm B for each (scenario, planner)
    pairs: list[ArmPair]
    statuses: list[str]  # failure statuses present, in canonical order
    one_run_only: tuple[list[tuple[str, str]], list[tuple[str, str]]]  # (scenario, planner) in A only, B only
    machine_warning: str | None = None  # the two runs' records came from machines whose bits may differ

    def row(self, scenario: str, planner: str, arm: str) -> PlannerStats:
        return next(r for a, r in self.rows if (r.scenario, r.planner, a) == (scenario, planner, arm))

    def pair(self, scenario: str, planner: str) -> ArmPair:
        return next(p for p in self.pairs if (p.scenario, p.planner) == (scenario, planner))


def _mean(values: list[float]) -> float | None:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return sum(vals) / len(vals) if vals else None


def pairing_signature(record: MissionRecord) -> str | None:
    """What two planners must share on one seed: terrain identity and hop-0 injected noise.

    None when the record carries neither (a crashed mission).
    """
    parts: list[str] = [record.terrain_key] if record.terrain_key else []
    first = record.hops[0] if record.hops else None
    if isinstance(first, FlownHopRecord) and first.noise is not None:  # a hop that never flew drew no noise
        parts.append(repr(first.noise.to_json()))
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


Sigs = dict[tuple[Any, Any, Any], str | None]  # (scenario, planner, seed) -> pairing signature


def _load(run_dir: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]], Sigs, list[dict[str, Any] | None]]:
    """(meta, mission rows, pairing signatures, the distinct machine facts of its records) of a run
    directory (one-line UserError if it is not one)."""
    sigs: Sigs = {}
    machines: dict[str, dict[str, Any] | None] = {}
    with open_run(run_dir) as store:
        meta = store.meta()
        missions = store.missions()
        # keyed by the record's own identity: a batch may be adding rows while we read (WAL)
        for rec in store.iter_records():
            sigs[(rec.scenario, rec.planner, rec.seed)] = pairing_signature(rec)
            machines.setdefault(json.dumps(rec.machine, sort_keys=True), rec.machine)
    return meta, missions, sigs, list(machines.values())


def machine_warning(machines: list[dict[str, Any] | None], what: str) -> str | None:
    """One line when records of differing machines are paired (:func:`hopsim.machine.machine_differences`)."""
    diffs = sorted({d for a, b in combinations(machines, 2) for d in machine_differences(a, b)})
    if not diffs:
        return None
    return (f"warning: {what} come from {len(machines)} machines differing in {', '.join(diffs)}; a mission's "
            "outcome can depend on them, so a per-seed pairing mixes machine effects with the planners'")


def _present(declared: list[str], missions: list[dict[str, Any]], column: str) -> list[str]:
    """Names in ``column`` that have missions: the run's declared order first, then any others sorted."""
    names = [x for x in declared if any(m[column] == x for m in missions)]
    return names + sorted({m[column] for m in missions} - set(names))


def _groups(scenarios: list[str]) -> list[str]:
    return [*scenarios, ALL] if len(scenarios) > 1 else list(scenarios)


def _outcomes(rows: list[dict[str, Any]]) -> dict[tuple[str, int], bool]:
    """Success keyed by (scenario, seed): the unit of pairing."""
    return {(m["scenario"], m["seed"]): bool(m["success"]) for m in rows}


def _mismatches(keys: set[tuple[str, int]], sigs_a: Sigs, planner_a: str, sigs_b: Sigs, planner_b: str) -> int:
    """Paired (scenario, seed) keys whose two missions carry different terrain/noise signatures."""
    n = 0
    for s, seed in keys:
        sa, sb = sigs_a.get((s, planner_a, seed)), sigs_b.get((s, planner_b, seed))
        n += int(bool(sa and sb and sa != sb))
    return n


def compare_store(run_dir: str | Path) -> Comparison:
    """Compute the comparison of a run directory (no files written)."""
    meta, missions, sigs, machines = _load(run_dir)
    planners = _present(meta.get("planners", []), missions, "planner")
    scenarios = _present(meta.get("scenarios", []), missions, "scenario")
    rows: list[PlannerStats] = []
    pairs: list[PairStats] = []
    for scen in _groups(scenarios):
        sel = [m for m in missions if scen in (ALL, m["scenario"])]
        by_planner = {p: [m for m in sel if m["planner"] == p] for p in planners}
        rows += [_stats(scen, p, by_planner[p]) for p in planners if by_planner[p]]
        outcomes = {p: _outcomes(by_planner[p]) for p in planners}
        for a, b in combinations(planners, 2):
            common = set(outcomes[a]) & set(outcomes[b])
            pairs.append(PairStats(scen, a, b, mcnemar_from_outcomes(outcomes[a], outcomes[b]),
                                   _mismatches(common, sigs, a, sigs, b)))
    statuses = sorted({s for r in rows for s in r.failures}, key=_status_rank)
    return Comparison(Path(run_dir), planners, scenarios, rows, pairs, statuses,
                      machine_warning(machines, f"the records of {run_dir}"))


def default_labels(run_a: str | Path, run_b: str | Path) -> tuple[str, str]:
    """Each run directory's name; "A"/"B" when the names are equal (runs/x/off vs runs/y/off) or empty."""
    na, nb = Path(run_a).resolve().name, Path(run_b).resolve().name
    return (na, nb) if na and nb and na != nb else ("A", "B")


def parse_labels(text: str) -> tuple[str, str]:
    """``--labels off,on`` -> ("off", "on"): two different, non-empty names."""
    parts = [x.strip() for x in text.split(",")]
    if len(parts) != 2 or not all(parts) or parts[0] == parts[1]:
        raise UserError(f"--labels: expected two different comma-separated names (e.g. off,on), got {text!r}")
    return parts[0], parts[1]


def compare_stores(run_a: str | Path, run_b: str | Path, labels: tuple[str, str] | None = None) -> RunsComparison:
    """Compare two run directories as two arms (no files written).

    For each (scenario, planner) both runs have: each arm's stats over all its missions of that cell,
    and an exact McNemar over the seeds both arms ran; seeds run in one arm only are counted in
    ``unpaired_a``/``unpaired_b`` and left out of the pairing. The ALL row of a planner pools the
    scenarios both runs have for it (pairs are then (scenario, seed)). (scenario, planner) cells of
    one run only are listed in ``one_run_only`` and take no part.
    """
    if Path(run_a).resolve() == Path(run_b).resolve():
        raise UserError(f"{run_a}: the two run directories are the same")
    la, lb = labels or default_labels(run_a, run_b)
    meta_a, miss_a, sigs_a, machines_a = _load(run_a)
    meta_b, miss_b, sigs_b, machines_b = _load(run_b)
    cells_a = {(m["scenario"], m["planner"]) for m in miss_a}
    cells_b = {(m["scenario"], m["planner"]) for m in miss_b}
    common = cells_a & cells_b
    if not common:
        raise UserError(f"{run_a} and {run_b} have no (scenario, planner) in common: nothing to pair")
    planners = [p for p in _present(meta_a.get("planners", []), miss_a, "planner") if any(c[1] == p for c in common)]
    scenarios = [s for s in _present(meta_a.get("scenarios", []), miss_a, "scenario")
                 if any(c[0] == s for c in common)]
    rows: list[tuple[str, PlannerStats]] = []
    pairs: list[ArmPair] = []
    for scen in _groups(scenarios):
        for p in planners:
            cells = {(s, p) for s in scenarios if scen in (ALL, s)} & common
            if not cells:
                continue
            sel_a = [m for m in miss_a if (m["scenario"], m["planner"]) in cells]
            sel_b = [m for m in miss_b if (m["scenario"], m["planner"]) in cells]
            rows += [(la, _stats(scen, p, sel_a)), (lb, _stats(scen, p, sel_b))]
            out_a, out_b = _outcomes(sel_a), _outcomes(sel_b)
            both = set(out_a) & set(out_b)
            pairs.append(ArmPair(scen, p, mcnemar_from_outcomes(out_a, out_b), len(out_a) - len(both),
                                 len(out_b) - len(both), _mismatches(both, sigs_a, p, sigs_b, p)))
    statuses = sorted({s for _, r in rows for s in r.failures}, key=_status_rank)
    return RunsComparison((Path(run_a), Path(run_b)), (la, lb), (meta_a, meta_b), planners, scenarios, rows,
                          pairs, statuses, (sorted(cells_a - common), sorted(cells_b - common)),
                          machine_warning(machines_a + machines_b, f"the records of {run_a} and {run_b}"))


# ---- tables (shared by the console, Markdown, HTML and both forms) ---------------------------------
STATS_HEAD = ("n", "success", "95% CI", "hops to goal", "progress m")
MCNEMAR_HEAD = ("pairs", "A only", "B only", "McNemar p", "pairing")


def _fmt(v: float | None, spec: str = ".2f") -> str:
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def _stats_cells(r: PlannerStats, statuses: list[str]) -> list[str]:
    return [str(r.n), f"{r.successes}/{r.n} ({100 * r.success_rate:.0f}%)" if r.n else "–",
            f"{100 * r.ci_low:.0f}–{100 * r.ci_high:.0f}%", _fmt(r.mean_hops_to_goal, ".1f"),
            _fmt(r.mean_progress_m, ".1f"), *(str(r.failures.get(s, 0)) for s in statuses)]


def _mcnemar_cells(res: McNemarResult, mismatches: int) -> list[str]:
    return [str(res.n_pairs), str(res.a_only), str(res.b_only), f"{res.p_value:.4g}",
            OK if not mismatches else f"{mismatches} MISMATCHED"]


def table_rows(c: Comparison) -> tuple[list[str], list[list[str]]]:
    """The per-planner table as strings (shared by the console, Markdown and HTML)."""
    head = ["scenario", "planner", *STATS_HEAD, *c.statuses]
    body = [[r.scenario, r.planner, *_stats_cells(r, c.statuses)] for r in c.rows]
    return head, body


def pair_rows(c: Comparison) -> tuple[list[str], list[list[str]]]:
    head = ["scenario", "A", "B", *MCNEMAR_HEAD]
    body = [[p.scenario, p.planner_a, p.planner_b, *_mcnemar_cells(p.result, p.pairing_mismatches)]
            for p in c.pairs]
    return head, body


def runs_table_rows(c: RunsComparison) -> tuple[list[str], list[list[str]]]:
    """The per-arm table of a two-run comparison: one row per (scenario, planner, run)."""
    head = ["scenario", "planner", "run", *STATS_HEAD, *c.statuses]
    body = [[r.scenario, r.planner, arm, *_stats_cells(r, c.statuses)] for arm, r in c.rows]
    return head, body


def runs_pair_rows(c: RunsComparison) -> tuple[list[str], list[list[str]]]:
    """Paired tests of a two-run comparison; "<label> only" columns count paired seeds only that run won."""
    la, lb = c.labels
    head = ["scenario", "planner", "pairs", f"{la} only", f"{lb} only", *MCNEMAR_HEAD[3:],
            f"unpaired {la}", f"unpaired {lb}"]
    body = [[p.scenario, p.planner, *_mcnemar_cells(p.result, p.pairing_mismatches), str(p.unpaired_a),
             str(p.unpaired_b)] for p in c.pairs]
    return head, body


def _text_table(head: list[str], body: list[list[str]]) -> str:
    widths = [max(len(x) for x in col) for col in zip(head, *body, strict=True)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)).rstrip(),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(x.ljust(w) for x, w in zip(row, widths, strict=True)).rstrip() for row in body]
    return "".join(line + "\n" for line in lines)


def _markdown(title: str, intro: list[str], tables: list[tuple[str, tuple[list[str], list[list[str]]]]]) -> str:
    parts = [f"# {title}\n", *(line + "\n" for line in intro)]
    for name, (head, body) in tables:
        parts.append(f"\n## {name}\n\n| " + " | ".join(head) + " |\n|" + "---|" * len(head) + "\n")
        parts += ["| " + " | ".join(row) + " |\n" for row in body]
    return "".join(parts)


MD_LEGEND = ("Success = status `reached_goal`; 95 % Wilson interval; hops to goal over successful missions; "
             "McNemar: exact two-sided binomial test on discordant seeds.")


def format_text(c: Comparison) -> str:
    return "\n".join(_text_table(*t) for t in (table_rows(c), pair_rows(c))).rstrip() + "\n"


def format_markdown(c: Comparison) -> str:
    return _markdown(f"Planner comparison: {c.run_dir.name}", [MD_LEGEND],
                     [("Success rates", table_rows(c)), ("Paired tests", pair_rows(c))])


def _runs_header(c: RunsComparison) -> list[str]:
    """Which directory each arm is, with the settings that may differ between them."""
    return [f"{label}: {run} (perception {meta.get('perception', '?')}; overrides "
            f"{' '.join(meta.get('overrides', [])) or 'none'})"
            for label, run, meta in zip(c.labels, c.run_dirs, c.metas, strict=True)]


def _runs_notes(c: RunsComparison) -> list[str]:
    """What the pairing left out: seeds of one arm only, and (scenario, planner) cells of one run only."""
    la, lb = c.labels
    notes = [f"{la} only / {lb} only: paired seeds on which only that run reached the goal "
             "(the discordant pairs McNemar tests)."]
    per_scen = [p for p in c.pairs if p.scenario != ALL]
    ua, ub = sum(p.unpaired_a for p in per_scen), sum(p.unpaired_b for p in per_scen)
    if ua or ub:
        notes.append(f"note: {ua} mission(s) of {la} and {ub} of {lb} have no same-seed partner in the other "
                     "run; they count in the success rates but are left out of the pairing.")
    for label, cells in zip(c.labels, c.one_run_only, strict=True):
        if cells:
            notes.append(f"note: in {label} only, left out: " + ", ".join(f"{s}/{p}" for s, p in cells))
    if c.machine_warning:
        notes.append(f"note: {c.machine_warning}.")
    return notes


def format_runs_text(c: RunsComparison) -> str:
    tables = "\n".join(_text_table(*t) for t in (runs_table_rows(c), runs_pair_rows(c)))
    return "\n".join([*_runs_header(c), "", tables.rstrip(), "", *_runs_notes(c)]) + "\n"


def format_runs_markdown(c: RunsComparison) -> str:
    intro = ["", *(f"- {line}" for line in _runs_header(c)), "", MD_LEGEND, "", *_runs_notes(c)]
    return _markdown(f"Run comparison: {c.labels[0]} vs {c.labels[1]}", intro,
                     [("Success rates", runs_table_rows(c)), ("Paired tests", runs_pair_rows(c))])


# ---- CSV ---------------------------------------------------------------------------------------
CSV_STATS = ("n", "successes", "success_rate", "ci_low", "ci_high", "mean_hops_to_goal", "mean_progress_m",
             "mean_final_distance_m")
CSV_MCNEMAR = ("n_pairs", "a_only", "b_only", "p_value", "pairing_mismatches")


def _csv_stats(r: PlannerStats, statuses: list[str]) -> list[Any]:
    return [*("" if getattr(r, k) is None else getattr(r, k) for k in CSV_STATS),
            *(r.failures.get(s, 0) for s in statuses)]


def _csv_mcnemar(res: McNemarResult, mismatches: int) -> list[Any]:
    return [res.n_pairs, res.a_only, res.b_only, res.p_value, mismatches]


def _write_csv_pair(path: Path, head: list[str], body: list[list[Any]], pair_head: list[str],
                    pair_body: list[list[Any]]) -> None:
    """``path`` and its ``<stem>_pairs.csv`` sibling."""
    for p, h, b in ((path, head, body), (path.with_name(path.stem + "_pairs.csv"), pair_head, pair_body)):
        with p.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(h)
            w.writerows(b)


def write_csv(c: Comparison, path: Path) -> None:
    _write_csv_pair(
        path, ["scenario", "planner", *CSV_STATS, *(f"n_{s}" for s in c.statuses)],
        [[r.scenario, r.planner, *_csv_stats(r, c.statuses)] for r in c.rows],
        ["scenario", "planner_a", "planner_b", *CSV_MCNEMAR],
        [[p.scenario, p.planner_a, p.planner_b, *_csv_mcnemar(p.result, p.pairing_mismatches)] for p in c.pairs])


def write_runs_csv(c: RunsComparison, path: Path) -> None:
    """Per-arm rows (with a ``run`` label column) and ``<stem>_pairs.csv`` (run_a, run_b, unpaired_a/_b)."""
    la, lb = c.labels
    _write_csv_pair(
        path, ["scenario", "planner", "run", *CSV_STATS, *(f"n_{s}" for s in c.statuses)],
        [[r.scenario, r.planner, arm, *_csv_stats(r, c.statuses)] for arm, r in c.rows],
        ["scenario", "planner", "run_a", "run_b", *CSV_MCNEMAR, "unpaired_a", "unpaired_b"],
        [[p.scenario, p.planner, la, lb, *_csv_mcnemar(p.result, p.pairing_mismatches), p.unpaired_a,
          p.unpaired_b] for p in c.pairs])


# ---- commands ----------------------------------------------------------------------------------
def _out_dir(out: str | Path | None, default: Path) -> Path:
    if out is None:
        return default
    d = Path(out)
    if d.exists() and not d.is_dir():
        raise UserError(f"--out {d}: not a directory")
    d.mkdir(parents=True, exist_ok=True)
    return d


def compare_run(run_dir: str | Path, *, out: str | Path | None = None, quiet: bool = False) -> Comparison:
    """The ``hopsim compare RUN_DIR`` command: print the table; write comparison.md/.csv (+ _pairs.csv).

    The files go into ``out`` (created if needed), by default RUN_DIR itself.
    """
    c = compare_store(run_dir)
    if c.machine_warning:
        print(f"hopsim compare: {c.machine_warning}", file=sys.stderr)
    d = _out_dir(out, Path(run_dir))
    (d / "comparison.md").write_text(format_markdown(c))
    write_csv(c, d / "comparison.csv")
    if not quiet:
        print(format_text(c), end="")
    return c


def compare_runs(run_a: str | Path, run_b: str | Path, *, labels: tuple[str, str] | None = None,
                 out: str | Path | None = None, quiet: bool = False) -> RunsComparison:
    """The ``hopsim compare RUN_A RUN_B`` command: print the tables; write comparison_runs.md/.csv (+ _pairs.csv).

    The files go into ``out`` (created if needed), by default RUN_B (the arm compared against RUN_A),
    under their own names so RUN_B's within-run comparison.* files are left alone. ``labels`` name
    the arms (default: :func:`default_labels`).
    """
    c = compare_stores(run_a, run_b, labels)
    if c.machine_warning:
        print(f"hopsim compare: {c.machine_warning}", file=sys.stderr)
    d = _out_dir(out, Path(run_b))
    (d / f"{RUNS_STEM}.md").write_text(format_runs_markdown(c))
    write_runs_csv(c, d / f"{RUNS_STEM}.csv")
    if not quiet:
        print(format_runs_text(c), end="")
    return c


def compare_command(run_dirs: Sequence[str | Path], *, labels: str | None = None, out: str | Path | None = None,
                    quiet: bool = False) -> Comparison | RunsComparison:
    """``hopsim compare``: one run directory (planners within it) or two (the runs as arms)."""
    if len(run_dirs) == 1:
        if labels is not None:
            raise UserError("--labels names the two runs of `hopsim compare RUN_A RUN_B`; one run was given")
        return compare_run(run_dirs[0], out=out, quiet=quiet)
    if len(run_dirs) == 2:
        return compare_runs(run_dirs[0], run_dirs[1], labels=parse_labels(labels) if labels is not None else None,
                            out=out, quiet=quiet)
    raise UserError(f"compare takes RUN_DIR or RUN_A RUN_B, got {len(run_dirs)} directories")
