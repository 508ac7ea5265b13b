"""The regression rules bite: a worsened planner fails the suite, one flipped seed does not."""

from __future__ import annotations

from hopsim.batch.regression import cell_failures, check_cell, difference_failure

SEEDS = list(range(10))
DEF = {"max_cell_loss": 2, "max_total_loss": 3, "max_difference_drop": 2}
OK, BAD = "reached_goal", "collision"


def _cell(successes: set[int]) -> dict[int, str]:
    return {s: OK if s in successes else BAD for s in SEEDS}


REF = {"mesa": {"normal": _cell({0, 1, 2, 3, 4, 5, 6, 7}), "protrusion": _cell({0, 1})},
       "hills": {"normal": _cell({0, 1, 2, 3, 4, 5}), "protrusion": _cell({0, 1, 2})}}


def _failures(now: dict) -> list[str]:
    cells = [check_cell(s, p, SEEDS, REF, now) for s in REF for p in REF[s]]
    return cell_failures(cells, DEF)


def _worsened(**lost: set[int]) -> dict:
    """The reference with the given seeds of "<scenario>_<planner>" turned into failures."""
    now = {s: {p: dict(v) for p, v in planners.items()} for s, planners in REF.items()}
    for key, seeds in lost.items():
        scenario, planner = key.split("_")
        for seed in seeds:
            now[scenario][planner][seed] = BAD
    return now


def test_identical_outcomes_pass() -> None:
    assert _failures(_worsened()) == []


def test_one_flipped_seed_is_tolerated() -> None:
    assert _failures(_worsened(mesa_normal={3})) == []


def test_a_planner_that_loses_two_successes_in_one_cell_fails() -> None:
    failures = _failures(_worsened(hills_normal={1, 4}))
    assert len(failures) == 1 and "hills/normal" in failures[0] and "lost seeds [1, 4]" in failures[0]


def test_three_lost_across_cells_fail_the_batch_even_with_gains() -> None:
    now = _worsened(mesa_normal={0}, hills_normal={0}, hills_protrusion={0})
    now["mesa"]["protrusion"][9] = OK  # a gain elsewhere does not offset the losses
    failures = _failures(now)
    assert len(failures) == 1 and "the batch lost 3" in failures[0]


def test_a_missing_seed_fails() -> None:
    now = _worsened()
    del now["mesa"]["protrusion"][5]
    assert any("no reference or result" in f for f in _failures(now))


def test_difference_drop() -> None:
    assert difference_failure("mesa", REF, _worsened(mesa_normal={0}), SEEDS, DEF) is None  # +6 -> +5
    now = _worsened(mesa_normal={0})
    now["mesa"]["protrusion"][9] = OK  # +6 -> +4: the claim weakened by 2
    msg = difference_failure("mesa", REF, now, SEEDS, DEF)
    assert msg is not None and "fell from +6" in msg and "+4" in msg
