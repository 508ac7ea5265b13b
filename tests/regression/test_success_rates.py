"""Success rates of the fixed regression batch stay above the recorded thresholds (marker: regression).

Runs with the whole suite (``make test``), or alone: ``pytest tests/regression``;
set HOPSIM_REGRESSION_RUN_DIR to reuse (resume)
a run directory between invocations. Thresholds come from benchmarks/set_thresholds.py.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from hopsim.batch.regression import load_definition, run_definition
from hopsim.batch.spec import parse_seeds

pytestmark = pytest.mark.regression
DEF = load_definition()


@pytest.fixture(scope="module")
def comparison(tmp_path_factory: pytest.TempPathFactory):
    if not DEF.get("min_success_rate"):
        pytest.skip("thresholds not set yet: run `python benchmarks/set_thresholds.py`")
    from hopsim.batch.compare import compare_store

    out = Path(os.environ.get("HOPSIM_REGRESSION_RUN_DIR") or tmp_path_factory.mktemp("regression") / "run")
    run_definition(DEF, out)
    c = compare_store(out)
    rows = {(r.scenario, r.planner): r for r in c.rows}
    pairs = {("pairs", pr.scenario): pr.result for pr in c.pairs
             if (pr.planner_a, pr.planner_b) == ("normal", "protrusion")}
    return {**rows, **pairs}


@pytest.mark.parametrize("scenario", DEF["batch"]["scenarios"])
@pytest.mark.parametrize("planner", DEF["batch"]["planners"])
def test_success_rate_above_threshold(comparison, scenario: str, planner: str) -> None:
    threshold = (DEF["min_success_rate"] or {}).get(scenario, {}).get(planner)
    if threshold is None:
        pytest.skip(f"no threshold for {scenario}/{planner}")
    row = comparison[(scenario, planner)]
    assert row.n == len(parse_seeds(str(DEF["batch"]["seeds"])))
    assert row.success_rate >= threshold, (
        f"{scenario}/{planner}: success {row.successes}/{row.n} = {row.success_rate:.2f} < {threshold:.2f}; "
        f"failures {row.failures}")


@pytest.mark.parametrize("scenario", DEF["rugged"])
def test_normal_not_worse_than_protrusion_on_rugged(comparison, scenario: str) -> None:
    """The paper's claim, as a paired test: fails when protrusion beats normal significantly (exact
    one-sided McNemar on the seeds where exactly one of them reached the goal, p < not_worse_alpha)."""
    from hopsim.batch.stats import one_sided_worse_p

    normal, protrusion = comparison[(scenario, "normal")], comparison[(scenario, "protrusion")]
    pair = comparison[("pairs", scenario)]
    p = one_sided_worse_p(pair.a_only, pair.b_only)
    assert p >= float(DEF["not_worse_alpha"]), (
        f"{scenario}: normal {normal.successes}/{normal.n} significantly worse than protrusion "
        f"{protrusion.successes}/{protrusion.n} (normal only {pair.a_only}, protrusion only {pair.b_only}, "
        f"p = {p:.3f})")
