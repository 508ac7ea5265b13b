"""Wilson interval and exact McNemar against known values; the comparison table of a fake run."""

from __future__ import annotations

from pathlib import Path

import pytest
from scipy.stats import binomtest

from hopsim.batch import fakes
from hopsim.batch.compare import compare_run, pairing_signature
from hopsim.batch.runner import run_batch
from hopsim.batch.stats import mcnemar_exact, mcnemar_from_outcomes, wilson_interval

PLANNERS = ["normal", "protrusion"]


@pytest.mark.parametrize(("k", "n", "lo", "hi"), [
    (8, 10, 0.4901624715, 0.9433178485),  # textbook example (Newcombe 1998, 8/10... rounded 0.490-0.943)
    (0, 10, 0.0, 0.2775327999),
    (10, 10, 0.7224672001, 1.0),
    (37, 100, 0.2818236053, 0.4677947042),
    (1, 3, 0.0614919447, 0.7923403992),
])
def test_wilson_known_values(k: int, n: int, lo: float, hi: float) -> None:
    got = wilson_interval(k, n)
    assert got == pytest.approx((lo, hi), abs=1e-9)
    ref = binomtest(k, n).proportion_ci(method="wilson")
    assert got == pytest.approx((ref.low, ref.high), abs=1e-12)


def test_wilson_edge_cases() -> None:
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson_interval(5, 4)


@pytest.mark.parametrize(("b", "c", "p"), [
    (1, 9, 22 / 1024),  # 2 * (C(10,0) + C(10,1)) / 2^10
    (0, 5, 2 / 32),
    (3, 3, 1.0),
    (0, 0, 1.0),
    (2, 8, 2 * (1 + 10 + 45) / 1024),
])
def test_mcnemar_exact_known_values(b: int, c: int, p: float) -> None:
    r = mcnemar_exact(b, c)
    assert r.p_value == pytest.approx(p, rel=1e-12) and (r.a_only, r.b_only) == (b, c)


def test_mcnemar_uses_only_shared_seeds() -> None:
    a = {0: True, 1: True, 2: False, 3: True, 9: True}
    b = {0: True, 1: False, 2: True, 3: False, 8: False}
    r = mcnemar_from_outcomes(a, b)
    assert (r.n_pairs, r.a_only, r.b_only) == (4, 2, 1)


def test_pairing_signature_reads_mission_record_keys() -> None:
    rec = {"terrain_key": "abc", "hops": [{"noise": {"speed_mps": 0.1}}]}
    assert pairing_signature(rec) == "abc|{'speed_mps': 0.1}"
    assert pairing_signature({"hops": []}) is None


def test_compare_run_writes_tables(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    run_batch(["valley-plateau"], PLANNERS, "0-11", out=out, workers=2, mission_fn=fakes.fake_mission,
              valid_planners=PLANNERS, progress=False)
    c = compare_run(out)
    printed = capsys.readouterr().out
    assert "McNemar p" in printed and "valley-plateau" in printed
    rows = {r.planner: r for r in c.rows}
    assert rows["normal"].n == rows["protrusion"].n == 12
    for r in c.rows:
        assert r.ci_low <= r.success_rate <= r.ci_high
        assert r.successes + sum(r.failures.values()) == r.n
    assert len(c.pairs) == 1 and c.pairs[0].pairing_mismatches == 0
    md = (out / "comparison.md").read_text()
    assert "| valley-plateau | normal |" in md
    csv_lines = (out / "comparison.csv").read_text().splitlines()
    assert csv_lines[0].startswith("scenario,planner,n,successes,success_rate,ci_low,ci_high")
    assert len(csv_lines) == 3
    assert (out / "comparison_pairs.csv").is_file()


def test_thresholds_are_floored_wilson_lower_bounds(tmp_path: Path) -> None:
    from hopsim.batch.compare import compare_store
    from hopsim.batch.regression import thresholds_from

    out = tmp_path / "r"
    run_batch(["valley-plateau"], PLANNERS, "0-9", out=out, workers=2, mission_fn=fakes.fake_mission,
              valid_planners=PLANNERS, progress=False)
    c = compare_store(out)
    mins, ref = thresholds_from(c)
    for r in c.rows:
        t = mins[r.scenario][r.planner]
        assert t <= r.ci_low < t + 0.05 and round(t / 0.05, 6).is_integer()
        assert ref[r.scenario][r.planner]["successes"] == r.successes
