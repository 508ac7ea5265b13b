"""The fixed regression batch keeps each seed's reference outcome (marker: regression).

Runs with the whole suite (``make test``), or alone: ``pytest tests/regression``. Set
HOPSIM_REGRESSION_RUN_DIR to reuse results between invocations: they are kept under a directory
named after the code version (hopsim.version), so results of other code are never reused.
The reference is recorded by ``python benchmarks/set_thresholds.py`` (rules: hopsim.batch.regression).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from hopsim.batch.regression import (
    cell_failures,
    check_cell,
    difference_failure,
    load_definition,
    outcomes_from_run,
    reference_outcomes,
    run_definition,
    run_dir_for,
)
from hopsim.batch.spec import parse_seeds
from hopsim.version import code_version

pytestmark = pytest.mark.regression
DEF = load_definition()
SEEDS = parse_seeds(str(DEF["batch"]["seeds"]))


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory):
    base = os.environ.get("HOPSIM_REGRESSION_RUN_DIR")
    out = run_dir_for(Path(base), code_version()) if base else tmp_path_factory.mktemp("regression") / "run"
    run_definition(DEF, out)
    now, versions = outcomes_from_run(out)
    assert versions == {code_version()}, f"{out}: records of other code versions {sorted(versions)}"
    return now


def test_reference_is_recorded() -> None:
    ref = reference_outcomes(DEF)
    b = DEF["batch"]
    missing = [f"{s}/{p}" for s in b["scenarios"] for p in b["planners"]
               if set(ref.get(s, {}).get(p, {})) != set(SEEDS)]
    assert not missing, f"no reference outcomes for {missing}: run `python benchmarks/set_thresholds.py`"


def test_no_cell_and_not_the_batch_lost_successes(run) -> None:
    ref = reference_outcomes(DEF)
    b = DEF["batch"]
    cells = [check_cell(s, p, SEEDS, ref, run) for s in b["scenarios"] for p in b["planners"]]
    failures = cell_failures(cells, DEF)
    assert not failures, "\n".join(failures)


@pytest.mark.parametrize("scenario", DEF.get("difference_checked") or [])
def test_normal_minus_protrusion_holds(run, scenario: str) -> None:
    msg = difference_failure(scenario, reference_outcomes(DEF), run, SEEDS, DEF)
    assert msg is None, msg


@pytest.mark.parametrize("scenario", DEF["rugged"])
def test_normal_not_worse_than_protrusion_on_rugged(run, scenario: str) -> None:
    """The paper's claim, as a paired test: fails when protrusion beats normal significantly (exact
    one-sided McNemar on the seeds where exactly one of them reached the goal, p < not_worse_alpha)."""
    from hopsim.batch.stats import one_sided_worse_p

    normal, protrusion = run[scenario]["normal"], run[scenario]["protrusion"]
    a_only = sum(normal[s] == "reached_goal" and protrusion[s] != "reached_goal" for s in SEEDS)
    b_only = sum(protrusion[s] == "reached_goal" and normal[s] != "reached_goal" for s in SEEDS)
    p = one_sided_worse_p(a_only, b_only)
    assert p >= float(DEF["not_worse_alpha"]), (
        f"{scenario}: normal significantly worse than protrusion (normal only {a_only}, protrusion only "
        f"{b_only}, p = {p:.3f})")
