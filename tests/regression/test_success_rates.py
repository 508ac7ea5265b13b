"""The fixed regression batches keep each seed's reference outcome (marker: regression).

One definition file per batch, one mechanism and one pass rule for all (hopsim.testing.regression):
``thresholds.yaml`` (oracle: procedural, climbing and real terrain) and ``vision.yaml`` (the camera
pipeline). Runs with the whole suite (``make test``), or alone: ``pytest tests/regression``. Set
HOPSIM_REGRESSION_RUN_DIR to reuse results between invocations: they are kept under a directory named
after the batch and the code version (hopsim.version), so results of other code are never reused.
The references are recorded by ``python benchmarks/set_thresholds.py [--file F]``.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from hopsim.batch.spec import parse_seeds
from hopsim.testing.regression import (
    cell_failures,
    check_cell,
    difference_check_problem,
    difference_failure,
    load_definition,
    outcomes_from_run,
    paired_check_problem,
    reference_outcomes,
    run_definition,
    run_dir_for,
)
from hopsim.version import code_version

pytestmark = pytest.mark.regression
FILES = sorted(Path(__file__).parent.glob("*.yaml"))
DEFS = {f.stem: load_definition(f) for f in FILES}


def _seeds(name: str) -> list[int]:
    return parse_seeds(str(DEFS[name]["batch"]["seeds"]))


@pytest.fixture(scope="module", params=sorted(DEFS))
def batch(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """(definition name, this code's outcomes of its batch)."""
    name = request.param
    base = os.environ.get("HOPSIM_REGRESSION_RUN_DIR")
    out = (run_dir_for(Path(base) / name, code_version()) if base
           else tmp_path_factory.mktemp(f"regression-{name}") / "run")
    run_definition(DEFS[name], out)
    now, versions = outcomes_from_run(out)
    assert versions == {code_version()}, f"{out}: records of other code versions {sorted(versions)}"
    return name, now


def test_both_batches_are_defined() -> None:
    assert {"thresholds", "vision"} <= set(DEFS), f"definition files: {[f.name for f in FILES]}"
    assert DEFS["vision"]["batch"]["perception"] == "vision"


@pytest.mark.parametrize("name", sorted(DEFS))
def test_reference_is_recorded(name: str) -> None:
    ref = reference_outcomes(DEFS[name])
    b = DEFS[name]["batch"]
    missing = [f"{s}/{p}" for s in b["scenarios"] for p in b["planners"]
               if set(ref.get(s, {}).get(p, {})) != set(_seeds(name))]
    assert not missing, (f"{name}: no reference outcomes for {missing}: "
                         f"run `python benchmarks/set_thresholds.py --file tests/regression/{name}.yaml`")


CHECK_LISTS = ("difference_checked", "rugged")


def _checked(name: str, key: str) -> list[str]:
    """The scenarios a definition lists under ``key``; an empty list fails loudly unless the definition
    says why under ``unchecked.<key>`` (then the test is skipped with that reason, never passed)."""
    scenarios = list(DEFS[name].get(key) or [])
    if not scenarios:
        reason = (DEFS[name].get("unchecked") or {}).get(key)
        if not reason:
            pytest.fail(f"{name}.yaml: {key} is empty, so this test would check nothing: list a scenario or "
                        f"state why under unchecked.{key}")
        pytest.skip(f"{name}.yaml: nothing under {key}: {reason}")
    return scenarios


@pytest.mark.parametrize("name", sorted(DEFS))
@pytest.mark.parametrize("key", CHECK_LISTS)
def test_every_listed_check_can_fire(name: str, key: str) -> None:
    """A listed scenario whose check no outcome of the batch's seeds could fail is a test that cannot fail."""
    ref, seeds = reference_outcomes(DEFS[name]), _seeds(name)
    problems = [difference_check_problem(s, ref, seeds, DEFS[name]) if key == "difference_checked"
                else paired_check_problem(len(seeds), DEFS[name]) for s in _checked(name, key)]
    problems = [p for p in problems if p]
    assert not problems, f"{name}.yaml {key}: " + "; ".join(problems)


def test_no_cell_and_not_the_batch_lost_successes(batch) -> None:
    name, run = batch
    definition = DEFS[name]
    ref = reference_outcomes(definition)
    b = definition["batch"]
    cells = [check_cell(s, p, _seeds(name), ref, run) for s in b["scenarios"] for p in b["planners"]]
    assert cells, f"{name}.yaml: the batch has no (scenario, planner) cell to check"
    failures = cell_failures(cells, definition)
    assert not failures, f"{name}:\n" + "\n".join(failures)


def test_normal_minus_protrusion_holds(batch) -> None:
    name, run = batch
    for scenario in _checked(name, "difference_checked"):
        msg = difference_failure(scenario, reference_outcomes(DEFS[name]), run, _seeds(name), DEFS[name])
        assert msg is None, f"{name}: {msg}"


def test_normal_not_worse_than_protrusion_on_rugged(batch) -> None:
    """The paper's claim, as a paired test: fails when protrusion beats normal significantly (exact
    one-sided McNemar on the seeds where exactly one of them reached the goal, p < not_worse_alpha)."""
    from hopsim.batch.stats import one_sided_worse_p

    name, run = batch
    for scenario in _checked(name, "rugged"):
        normal, protrusion = run[scenario]["normal"], run[scenario]["protrusion"]
        seeds = _seeds(name)
        a_only = sum(normal[s] == "reached_goal" and protrusion[s] != "reached_goal" for s in seeds)
        b_only = sum(protrusion[s] == "reached_goal" and normal[s] != "reached_goal" for s in seeds)
        p = one_sided_worse_p(a_only, b_only)
        assert p >= float(DEFS[name]["not_worse_alpha"]), (
            f"{name}/{scenario}: normal significantly worse than protrusion (normal only {a_only}, "
            f"protrusion only {b_only}, p = {p:.3f})")
