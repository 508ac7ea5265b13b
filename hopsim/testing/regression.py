"""The success regression: a fixed batch, each seed's reference outcome, and rate tests against it.

Shared by tests/regression/test_success_rates.py and benchmarks/set_thresholds.py, so the suite
checks exactly the batch the reference was recorded on. The reference is the outcome of every
(scenario, planner, seed) of one run, with the code version (:func:`hopsim.version.code_version`)
and the machine (:mod:`hopsim.machine`) it came from.

The checks are on success *rates*, never on which seeds succeeded: a mission is chaotic, so another
build of MuJoCo or another code change can turn one seed's success into a failure and another's
failure into a success at an unchanged rate (on a machine whose OpenBLAS picked other kernels, 55 of
140 seeds changed outcome with the totals better than the reference's: issue 28). Each test is exact
and one-sided, conditional on the pooled successes (Fisher's exact test: the successes "now" are
hypergeometric under "same rate"). A batch fails when

* a (scenario, planner) cell's successes are significantly below its reference's: p < ``cell_alpha``
  (0.005; with 10 seeds this catches a collapse, e.g. 10 -> 4),
* the whole batch's successes are significantly below the reference's: p < ``batch_alpha`` (0.01;
  every cell losing two successes fails it, on the oracle and on the vision batch: tested),
* for a scenario in ``difference_checked``, normal − protrusion successes fell significantly below the
  reference's difference: p < ``difference_alpha`` (0.05; the two planners' hypergeometric counts
  convolved: the paper's claim, where a scenario is built to test it),
* or a cell/seed has no reference or no result (a missing reference fails, never skips).

With every seed redrawn at unchanged rates the batch fails by chance in under 2 % of runs (simulated
in tests/test_regression_rules.py); the seeds that changed are listed as information in every message.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hopsim.status import NORMAL_PLANNER, PROTRUSION_PLANNER, SUCCESS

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


RULE_DEFAULTS = {"cell_alpha": 0.005, "batch_alpha": 0.01, "difference_alpha": 0.05, "not_worse_alpha": 0.05}
_RETIRED_RULES = {"max_cell_loss": "cell_alpha", "max_total_loss": "batch_alpha",
                  "max_difference_drop": "difference_alpha"}


def rule_alphas(definition: dict[str, Any]) -> dict[str, float]:
    """The definition's significance levels; a retired per-seed-count key is a one-line error naming its successor."""
    for old, new in _RETIRED_RULES.items():
        if old in definition:
            raise ValueError(f"regression definition: {old!r} was replaced by {new!r} (rules test rates, not seeds)")
    out = {k: float(definition.get(k, v)) for k, v in RULE_DEFAULTS.items()}
    bad = [k for k, v in out.items() if not 0.0 < v < 1.0]
    if bad:
        raise ValueError(f"regression definition: {bad[0]} must be in (0, 1), got {out[bad[0]]}")
    return out


def fewer_successes_p(reference: int, now: int, n_reference: int, n_now: int) -> float:
    """Exact one-sided p that ``now`` successes of ``n_now`` come from a lower rate than ``reference`` of
    ``n_reference`` (Fisher): P(X <= now) for X ~ Hypergeom(pool n_reference + n_now, successes
    reference + now, draws n_now). 1.0 when nothing was drawn."""
    from scipy.stats import hypergeom

    if n_now <= 0 or n_reference <= 0:
        return 1.0
    return float(min(1.0, hypergeom.cdf(now, n_reference + n_now, reference + now, n_now)))


@dataclass(frozen=True)
class CellCheck:
    """One (scenario, planner) cell against its reference."""

    scenario: str
    planner: str
    reference_successes: int
    successes: int
    n: int = 0  # seeds with both a reference and a result
    lost: list[int] = field(default_factory=list)  # information: reached the goal in the reference, not now
    gained: list[int] = field(default_factory=list)
    missing: list[int] = field(default_factory=list)  # seeds of the batch without a reference or a result

    @property
    def n_lost(self) -> int:
        return len(self.lost)

    @property
    def p_fewer(self) -> float:
        """Exact one-sided p that this cell's rate fell (:func:`fewer_successes_p`)."""
        return fewer_successes_p(self.reference_successes, self.successes, self.n, self.n)

    def line(self) -> str:
        return (f"{self.scenario}/{self.planner}: {self.successes}/{self.n} successes vs reference "
                f"{self.reference_successes}/{self.n}, p = {self.p_fewer:.4f} (seeds lost {self.lost}, "
                f"gained {self.gained}" + (f", missing {self.missing})" if self.missing else ")"))


def check_cell(scenario: str, planner: str, seeds: list[int], ref: Outcomes, now: Outcomes) -> CellCheck:
    r = ref.get(scenario, {}).get(planner, {})
    n = now.get(scenario, {}).get(planner, {})
    missing = [s for s in seeds if s not in r or s not in n]
    both = [s for s in seeds if s in r and s in n]
    lost = [s for s in both if r[s] == SUCCESS and n[s] != SUCCESS]
    gained = [s for s in both if r[s] != SUCCESS and n[s] == SUCCESS]
    return CellCheck(scenario, planner, sum(r[s] == SUCCESS for s in both), sum(n[s] == SUCCESS for s in both),
                     len(both), lost, gained, missing)


def cell_failures(cells: list[CellCheck], definition: dict[str, Any]) -> list[str]:
    """Why the batch fails against its reference (empty: it passes)."""
    alpha = rule_alphas(definition)
    out = [f"no reference or result for {c.line()}" for c in cells if c.missing]
    out += [f"cell rate fell (p < cell_alpha {alpha['cell_alpha']}): {c.line()}" for c in cells
            if c.p_fewer < alpha["cell_alpha"]]
    ref_total, now_total, n_total = (sum(c.reference_successes for c in cells), sum(c.successes for c in cells),
                                     sum(c.n for c in cells))
    p = fewer_successes_p(ref_total, now_total, n_total, n_total)
    if p < alpha["batch_alpha"]:
        out.append(f"the batch's rate fell: {now_total}/{n_total} successes vs reference {ref_total}/{n_total}, "
                   f"p = {p:.2g} < batch_alpha {alpha['batch_alpha']}; "
                   + "; ".join(c.line() for c in cells if c.lost or c.gained))
    return out


def _difference_p(ref_a: int, now_a: int, ref_b: int, now_b: int, n: int) -> float:
    """P(D <= now_a − now_b), D the difference of two independent conditional (hypergeometric) counts."""
    from scipy.stats import hypergeom

    ks = np.arange(n + 1)
    pa = hypergeom.pmf(ks, 2 * n, ref_a + now_a, n)
    pb = hypergeom.pmf(ks, 2 * n, ref_b + now_b, n)
    joint = pa[:, None] * pb[None, :]
    return float(min(1.0, joint[(ks[:, None] - ks[None, :]) <= now_a - now_b].sum()))


def difference_failure(scenario: str, ref: Outcomes, now: Outcomes, seeds: list[int], definition: dict[str, Any],
                       a: str = NORMAL_PLANNER, b: str = PROTRUSION_PLANNER) -> str | None:
    """Why ``a`` − ``b`` successes on ``scenario`` fell significantly below the reference difference (None: fine)."""
    alpha = rule_alphas(definition)["difference_alpha"]
    ca, cb = check_cell(scenario, a, seeds, ref, now), check_cell(scenario, b, seeds, ref, now)
    n = min(ca.n, cb.n)
    d_ref, d_now = ca.reference_successes - cb.reference_successes, ca.successes - cb.successes
    p = _difference_p(ca.reference_successes, ca.successes, cb.reference_successes, cb.successes, n)
    if p < alpha:
        return (f"{scenario}: {a} - {b} successes fell from {d_ref:+d} (reference) to {d_now:+d} "
                f"(p = {p:.3f} < difference_alpha {alpha})")
    return None


MIN_REFERENCE_DIFFERENCE = 2  # a difference_checked scenario's normal - protrusion successes in the reference


def difference_check_problem(scenario: str, ref: Outcomes, seeds: list[int], definition: dict[str, Any],
                             a: str = NORMAL_PLANNER, b: str = PROTRUSION_PLANNER) -> str | None:
    """Why the difference check on ``scenario`` cannot bite (None: it can): a reference difference under
    ``MIN_REFERENCE_DIFFERENCE``, or one that no outcome of these seeds could take significantly lower
    (the worst case, ``a`` losing every success and ``b`` winning every seed, not below difference_alpha)."""
    alpha = rule_alphas(definition)["difference_alpha"]
    ra = _successes({k: v for k, v in ref.get(scenario, {}).get(a, {}).items() if k in seeds})
    rb = _successes({k: v for k, v in ref.get(scenario, {}).get(b, {}).items() if k in seeds})
    if ra - rb < MIN_REFERENCE_DIFFERENCE:
        return (f"{scenario}: reference {a} - {b} successes are {ra - rb:+d}, under +{MIN_REFERENCE_DIFFERENCE}: "
                f"a drop could never show")
    worst = _difference_p(ra, 0, rb, len(seeds), len(seeds))
    if worst >= alpha:
        return (f"{scenario}: with {len(seeds)} seeds even the worst outcome has p = {worst:.3f} >= "
                f"difference_alpha {alpha}: the check cannot fire (add seeds)")
    return None


def paired_check_problem(n_seeds: int, definition: dict[str, Any]) -> str | None:
    """Why the paired "normal not worse" check cannot fire with ``n_seeds`` seeds (None: it can: protrusion
    alone reaching the goal on every seed gives p = 0.5^n < not_worse_alpha)."""
    alpha = rule_alphas(definition)["not_worse_alpha"]
    if 0.5 ** n_seeds >= alpha:
        return (f"with {n_seeds} seeds the paired test's smallest p is {0.5 ** n_seeds:.3f} >= not_worse_alpha "
                f"{alpha}: it cannot fire (add seeds)")
    return None


def reference_from(now: Outcomes, definition: dict[str, Any]) -> dict[str, Any]:
    """The ``reference.outcomes`` section recorded from a run of the batch."""
    from hopsim.batch.spec import parse_seeds

    b = definition["batch"]
    seeds = parse_seeds(str(b["seeds"]))
    return {s: {p: {int(k): now.get(s, {}).get(p, {}).get(k, "missing") for k in seeds} for p in b["planners"]}
            for s in b["scenarios"]}
