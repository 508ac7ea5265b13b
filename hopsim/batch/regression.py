"""The success regression: a fixed batch, each seed's reference outcome, and the checks against it.

Shared by tests/regression/test_success_rates.py and benchmarks/set_thresholds.py, so the suite
checks exactly the batch the reference was recorded on. Missions are deterministic, so the
reference is the outcome of every (scenario, planner, seed) of one run of the current code, with the
code version (:func:`hopsim.version.code_version`) it came from. A check fails when

* a (scenario, planner) cell loses ``max_cell_loss`` (2) or more successes against its reference,
* the whole batch loses ``max_total_loss`` (3) or more (successes gained elsewhere do not offset them),
* for a scenario in ``difference_checked``, normal − protrusion successes falls ``max_difference_drop``
  (2) or more below the reference difference (the paper's claim, where a scenario is built to test it),
* or a cell/seed has no reference (a missing reference fails, never skips).

One seed flipping is tolerated: MuJoCo and BLAS builds on other machines may round differently and
a chaotic bounce can end another way.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hopsim.status import SUCCESS

DEFAULT_FILE = Path(__file__).resolve().parents[2] / "tests" / "regression" / "thresholds.yaml"

Outcomes = dict[str, dict[str, dict[int, str]]]  # scenario -> planner -> seed -> status


def load_definition(path: Path = DEFAULT_FILE) -> dict[str, Any]:
    return yaml.safe_load(Path(path).read_text())


def run_dir_for(base: Path, version: str) -> Path:
    """Where a reusable regression run of code ``version`` lives under ``base``: results of other
    code versions are never mixed in (each version gets its own directory)."""
    return Path(base) / f"code-{version}"


def run_definition(definition: dict[str, Any], out: Path, *, workers: int | None = None,
                   progress: bool = False) -> Path:
    """Run (or resume) the regression batch into ``out``; returns the run directory."""
    from hopsim.batch.runner import run_batch

    b = definition["batch"]
    workers = workers or int(os.environ.get("HOPSIM_REGRESSION_WORKERS", os.cpu_count() or 1))
    run_batch(b["scenarios"], b["planners"], str(b["seeds"]), perception=b["perception"],
              overrides=b.get("overrides") or [], timeout_s=float(b.get("timeout_s", 900)), out=out,
              workers=workers, save_artifacts=False, progress=progress)
    return out


def outcomes_from_run(run_dir: Path) -> tuple[Outcomes, set[str]]:
    """(each mission's status, the code versions its records carry) of a run directory."""
    from hopsim.batch.store import open_run

    out: Outcomes = {}
    versions: set[str] = set()
    with open_run(run_dir) as store:
        for rec in store.records():
            out.setdefault(rec["scenario"], {}).setdefault(rec["planner"], {})[int(rec["seed"])] = rec["status"]
            versions.add(str(rec.get("code_version")))
    return out, versions


def reference_outcomes(definition: dict[str, Any]) -> Outcomes:
    ref = (definition.get("reference") or {}).get("outcomes") or {}
    return {s: {p: {int(k): str(v) for k, v in seeds.items()} for p, seeds in planners.items()}
            for s, planners in ref.items()}


def _successes(seeds: dict[int, str]) -> int:
    return sum(status == SUCCESS for status in seeds.values())


@dataclass(frozen=True)
class CellCheck:
    """One (scenario, planner) cell against its reference."""

    scenario: str
    planner: str
    reference_successes: int
    successes: int
    lost: list[int] = field(default_factory=list)  # seeds that reached the goal in the reference, not now
    gained: list[int] = field(default_factory=list)
    missing: list[int] = field(default_factory=list)  # seeds of the batch without a reference or a result

    @property
    def n_lost(self) -> int:
        return len(self.lost)

    def line(self) -> str:
        return (f"{self.scenario}/{self.planner}: {self.successes} successes vs reference {self.reference_successes}"
                f" (lost seeds {self.lost}, gained {self.gained}" + (f", missing {self.missing})" if self.missing
                                                                     else ")"))


def check_cell(scenario: str, planner: str, seeds: list[int], ref: Outcomes, now: Outcomes) -> CellCheck:
    r = ref.get(scenario, {}).get(planner, {})
    n = now.get(scenario, {}).get(planner, {})
    missing = [s for s in seeds if s not in r or s not in n]
    both = [s for s in seeds if s in r and s in n]
    lost = [s for s in both if r[s] == SUCCESS and n[s] != SUCCESS]
    gained = [s for s in both if r[s] != SUCCESS and n[s] == SUCCESS]
    return CellCheck(scenario, planner, sum(r.get(s) == SUCCESS for s in seeds),
                     sum(n.get(s) == SUCCESS for s in seeds), lost, gained, missing)


def cell_failures(cells: list[CellCheck], definition: dict[str, Any]) -> list[str]:
    """Why the batch fails against its reference (empty: it passes)."""
    max_cell = int(definition.get("max_cell_loss", 2))
    max_total = int(definition.get("max_total_loss", 3))
    out = [f"no reference or result for {c.line()}" for c in cells if c.missing]
    out += [f"lost {c.n_lost} >= {max_cell}: {c.line()}" for c in cells if c.n_lost >= max_cell]
    total = sum(c.n_lost for c in cells)
    if total >= max_total:
        out.append(f"the batch lost {total} >= {max_total} successes: "
                   + "; ".join(c.line() for c in cells if c.n_lost))
    return out


def difference_failure(scenario: str, ref: Outcomes, now: Outcomes, seeds: list[int], definition: dict[str, Any],
                       a: str = "normal", b: str = "protrusion") -> str | None:
    """Why ``a`` − ``b`` successes on ``scenario`` fell too far below the reference difference (None: fine)."""
    drop_limit = int(definition.get("max_difference_drop", 2))

    def diff(o: Outcomes) -> int:
        ca, cb = o.get(scenario, {}).get(a, {}), o.get(scenario, {}).get(b, {})
        return _successes({s: ca.get(s, "") for s in seeds}) - _successes({s: cb.get(s, "") for s in seeds})

    d_ref, d_now = diff(ref), diff(now)
    if d_ref - d_now >= drop_limit:
        return (f"{scenario}: {a} - {b} successes fell from {d_ref:+d} (reference) to {d_now:+d} "
                f"(a drop of {d_ref - d_now} >= {drop_limit})")
    return None


def reference_from(now: Outcomes, definition: dict[str, Any]) -> dict[str, Any]:
    """The ``reference.outcomes`` section recorded from a run of the batch."""
    from hopsim.batch.spec import parse_seeds

    b = definition["batch"]
    seeds = parse_seeds(str(b["seeds"]))
    return {s: {p: {int(k): now.get(s, {}).get(p, {}).get(k, "missing") for k in seeds} for p in b["planners"]}
            for s in b["scenarios"]}
