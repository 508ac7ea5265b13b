"""The regression rules test rates, not seeds: outcomes that reshuffle seed by seed at unchanged rates
pass (as on a machine whose BLAS rounded otherwise, issue 28), a worse planner fails."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hopsim.batch.spec import parse_seeds
from hopsim.testing.regression import (
    cell_failures,
    check_cell,
    difference_failure,
    fewer_successes_p,
    load_definition,
    reference_outcomes,
    rule_alphas,
)

SEEDS = list(range(10))
DEF = {"cell_alpha": 0.005, "batch_alpha": 0.01, "difference_alpha": 0.05, "not_worse_alpha": 0.05}
OK, BAD = "reached_goal", "collision"
DEFINITIONS = sorted((Path(__file__).parent / "regression").glob("*.yaml"))


def _cell(successes: set[int], seeds: list[int] = SEEDS) -> dict[int, str]:
    return {s: OK if s in successes else BAD for s in seeds}


REF = {"mesa": {"normal": _cell({0, 1, 2, 3, 4, 5, 6, 7}), "protrusion": _cell({0, 1})},
       "hills": {"normal": _cell({0, 1, 2, 3, 4, 5}), "protrusion": _cell({0, 1, 2})}}


def _failures(now: dict, ref: dict = REF, definition: dict = DEF) -> list[str]:
    cells = [check_cell(s, p, sorted(ref[s][p]), ref, now) for s in ref for p in ref[s]]
    return cell_failures(cells, definition)


def _with_successes(ref: dict, counts: dict[tuple[str, str], int], rng: np.random.Generator | None = None) -> dict:
    """Outcomes with the given success count per cell (others as the reference's), on random seeds."""
    out = {}
    for s, planners in ref.items():
        out[s] = {}
        for p, seeds in planners.items():
            k = counts.get((s, p), sum(v == OK for v in seeds.values()))
            keys = sorted(seeds)
            chosen = set(rng.permutation(keys)[:k].tolist()) if rng is not None else set(keys[:k])
            out[s][p] = {seed: OK if seed in chosen else BAD for seed in keys}
    return out


def test_identical_outcomes_pass() -> None:
    assert _failures(REF) == []


def test_reshuffled_outcomes_at_equal_rates_pass() -> None:
    """Every cell keeps its count on other seeds: nothing is lost that a rate could show."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        now = _with_successes(REF, {}, rng)
        assert _failures(now) == []


def test_the_issue_28_reshuffle_passes() -> None:
    """A new machine: flat-rocky/protrusion lost seeds [0, 2, 5], gained [4, 9] (5 vs 6 successes)."""
    ref = {"flat-rocky": {"protrusion": _cell({0, 1, 2, 3, 5, 7})}}
    now = {"flat-rocky": {"protrusion": _cell({1, 3, 4, 7, 9})}}
    assert _failures(now, ref) == []


def test_a_cell_that_collapses_fails_and_names_its_seeds() -> None:
    now = _with_successes(REF, {("mesa", "normal"): 1})
    failures = _failures(now)
    assert any("cell rate fell" in f and "mesa/normal: 1/10" in f and "seeds lost [1, 2, 3, 4, 5, 6, 7]" in f
               for f in failures), failures


@pytest.mark.parametrize("path", DEFINITIONS, ids=lambda p: p.stem)
def test_two_successes_lost_in_every_cell_fail_the_batch(path: Path) -> None:
    """The shipped batches are sized so that a real two-success-per-cell loss fails CI."""
    definition = load_definition(path)
    ref = reference_outcomes(definition)
    now = _with_successes(ref, {(s, p): max(0, sum(v == OK for v in seeds.values()) - 2)
                                for s, ps in ref.items() for p, seeds in ps.items()})
    failures = _failures(now, ref, definition)
    assert any("the batch's rate fell" in f for f in failures), failures


@pytest.mark.parametrize("path", DEFINITIONS, ids=lambda p: p.stem)
def test_redrawn_seeds_rarely_fail_and_a_worse_planner_usually_does(path: Path) -> None:
    """Size and power of the rules on the shipped batches: every seed redrawn at the reference's cell
    rates (the worst case: a chaotic mission re-rolls) fails under 2 % of simulated runs; on the oracle
    batch (10 seeds a cell) every cell's rate 0.2 lower (two of ten) fails at least 70 % of them (80 %
    in 1 000 runs). The
    vision batch (3 seeds a cell, 12 missions) is too small for power against redrawn outcomes: its
    rules catch a deterministic loss of two a cell (above), not a rate drop of one in three."""
    definition = load_definition(path)
    ref = reference_outcomes(definition)
    seeds = parse_seeds(str(definition["batch"]["seeds"]))
    rates = {(s, p): sum(v == OK for v in v_.values()) / len(seeds) for s, ps in ref.items() for p, v_ in ps.items()}
    rng = np.random.default_rng(28)

    def draw(shift: float) -> dict:
        return {s: {p: {k: OK if rng.random() < max(rates[(s, p)] - shift, 0.0) else BAD for k in seeds}
                    for p in ps} for s, ps in ref.items()}

    def fails(shift: float) -> bool:
        base = draw(0.0)  # the reference is itself one draw
        return bool(_failures(draw(shift), base, definition))

    trials = 400
    false_alarm = sum(fails(0.0) for _ in range(trials)) / trials
    assert false_alarm < 0.02, f"{path.stem}: reshuffles fail {false_alarm:.1%} of runs"
    if len(seeds) >= 10:
        power = sum(fails(0.2) for _ in range(trials)) / trials
        assert power >= 0.7, f"{path.stem}: a worse planner fails only {power:.1%} of runs"


def test_a_missing_seed_fails() -> None:
    now = _with_successes(REF, {})
    del now["mesa"]["protrusion"][5]
    assert any("no reference or result" in f for f in _failures(now))


def test_difference_drop() -> None:
    ref = {"hill": {"normal": _cell({0, 1, 2, 3, 4, 5, 6, 7}), "protrusion": _cell({0})}}  # +7
    wobble = {"hill": {"normal": _cell({0, 1, 2, 3, 4, 5}), "protrusion": _cell({0, 9})}}  # +4: chance
    assert difference_failure("hill", ref, wobble, SEEDS, DEF) is None
    gone = {"hill": {"normal": _cell({0, 1, 2}), "protrusion": _cell({0, 1, 9})}}  # 0: the claim is gone
    msg = difference_failure("hill", ref, gone, SEEDS, DEF)
    assert msg is not None and "fell from +7" in msg and "+0" in msg


def test_fewer_successes_p_is_fishers_one_sided_test() -> None:
    from scipy.stats import fisher_exact

    for ref, now in [(8, 5), (10, 4), (3, 3), (0, 0), (6, 9)]:
        expected = fisher_exact([[now, 10 - now], [ref, 10 - ref]], alternative="less").pvalue
        assert fewer_successes_p(ref, now, 10, 10) == pytest.approx(expected, rel=1e-9)
    assert fewer_successes_p(5, 5, 0, 0) == 1.0


def test_retired_seed_count_keys_name_their_successors() -> None:
    with pytest.raises(ValueError, match="'max_cell_loss' was replaced by 'cell_alpha'"):
        rule_alphas({"max_cell_loss": 2})
    with pytest.raises(ValueError, match="batch_alpha must be in"):
        rule_alphas({"batch_alpha": 0})
    assert rule_alphas({}) == DEF


def test_a_check_that_cannot_fire_is_named() -> None:
    """difference_check_problem / paired_check_problem: a listed check no outcome could fail is a problem."""
    from hopsim.testing.regression import difference_check_problem, paired_check_problem

    seeds = list(range(10))
    ref = {"hill": {"normal": _cell({0, 1, 2, 3, 4, 5, 6, 7}), "protrusion": _cell({0})}}  # +7 over 10 seeds
    assert difference_check_problem("hill", ref, seeds, DEF) is None
    small = {"hill": {"normal": _cell({0, 1}), "protrusion": _cell({0})}}  # +1: a drop could never show
    assert "under +2" in difference_check_problem("hill", small, seeds, DEF)
    # +2 on as few as 3 seeds can fire (normal losing both, protrusion winning all: p = 0.01)
    three = {"hill": {"normal": _cell({0, 1}, [0, 1, 2]), "protrusion": _cell(set(), [0, 1, 2])}}
    assert difference_check_problem("hill", three, [0, 1, 2], DEF) is None
    assert paired_check_problem(5, DEF) is None and "cannot fire" in paired_check_problem(4, DEF)
