"""Wilson interval and exact McNemar against known values; the comparison table of a fake run;
two runs compared as two arms (``hopsim compare RUN_A RUN_B``), through the API and the CLI."""

from __future__ import annotations

from pathlib import Path

import pytest
from scipy.stats import binomtest

from hopsim.batch.compare import ALL, compare_run, compare_runs, compare_stores, pairing_signature
from hopsim.batch.runner import run_batch
from hopsim.batch.spec import BatchSpec, MissionKey
from hopsim.batch.stats import mcnemar_exact, mcnemar_from_outcomes, wilson_interval
from hopsim.batch.store import Store
from hopsim.batch.worker import MissionOutcome
from hopsim.cli import main
from hopsim.config import load_scenario
from hopsim.records.schema import MissionRecord
from hopsim.testing import fakes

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
    noise = {"speed_mps": 0.1, "elevation_deg": 0.2, "azimuth_deg": 0.3, "position_m": [0.0, 0.0, 0.0]}
    hop = {**fakes.fake_record(load_scenario("valley-plateau", ["seed=0"]))["hops"][0], "noise": noise}
    rec = MissionRecord.new(status="collision", scenario="s", planner="normal", seed=0, terrain_key="abc",
                            hops=[hop])
    assert pairing_signature(rec) == f"abc|{noise!r}"
    assert pairing_signature(MissionRecord.new(status="crashed", scenario="s", planner="normal", seed=0)) is None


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


def test_reference_records_every_seed_of_a_run(tmp_path: Path) -> None:
    from hopsim.batch.compare import compare_store
    from hopsim.testing.regression import outcomes_from_run, reference_from

    out = tmp_path / "r"
    run_batch(["valley-plateau"], PLANNERS, "0-9", out=out, workers=2, mission_fn=fakes.fake_mission,
              valid_planners=PLANNERS, progress=False)
    now, _ = outcomes_from_run(out)
    ref = reference_from(now, {"batch": {"scenarios": ["valley-plateau"], "planners": PLANNERS, "seeds": "0-9"}})
    for r in compare_store(out).rows:
        seeds = ref[r.scenario][r.planner]
        assert sorted(seeds) == list(range(10))
        assert sum(v == "reached_goal" for v in seeds.values()) == r.successes


# ---- two runs as two arms ------------------------------------------------------------------------
VP, CF = "valley-plateau", "crater-field"


def _fail_status(seed: int) -> str:
    return "collision" if seed % 2 == 0 else "tipped"


def _write_run(run_dir: Path, cells: dict[tuple[str, str], tuple[range, set[int]]], *, hops: int,
               overrides: tuple[str, ...] = (), terrain: dict[tuple[str, int], str] | None = None) -> Path:
    """A run directory written through the store: cell (scenario, planner) -> (seeds, seeds that succeed).

    Successful missions take ``hops`` hops, failed ones 9 (so mean hops to goal shows failures are
    excluded); failures are collision on even seeds, tipped on odd ones.
    """
    terrain = terrain or {}
    with Store(run_dir) as store:
        store.bind_spec(BatchSpec(tuple(dict.fromkeys(s for s, _ in cells)), tuple(dict.fromkeys(p for _, p in cells)),
                                  tuple(sorted({x for seeds, _ in cells.values() for x in seeds})),
                                  overrides=overrides))
        for (scen, planner), (seeds, wins) in cells.items():
            for seed in seeds:
                ok = seed in wins
                rec = {"status": "reached_goal" if ok else _fail_status(seed), "scenario": scen, "planner": planner,
                       "seed": seed, "n_hops": hops if ok else 9, "final_distance_to_goal": 0.0 if ok else 5.0,
                       "progress_m": 20.0 if ok else 15.0, "hops": [],
                       "terrain_key": terrain.get((scen, seed), f"{scen}/{seed}")}
                store.put(MissionOutcome(MissionKey(scen, planner, seed), rec), "oracle", "m")
    return run_dir


@pytest.fixture
def two_runs(tmp_path: Path) -> tuple[Path, Path]:
    """off vs on, seeds 0-9 in both.

    valley-plateau/normal: off wins 0-4, on wins all but 4 -> off only {4}, on only {5..9}: 1 vs 5.
    crater-field/normal: off wins all, on wins 0-7 -> 2 vs 0. ALL/normal: 3 vs 5 over 20 pairs.
    valley-plateau/blind is in off only (left out).
    """
    seeds = range(10)
    off = _write_run(tmp_path / "off", {(VP, "normal"): (seeds, set(range(5))), (CF, "normal"): (seeds, set(seeds)),
                                        (VP, "blind"): (seeds, {0})}, hops=5)
    on = _write_run(tmp_path / "on", {(VP, "normal"): (seeds, set(seeds) - {4}),
                                      (CF, "normal"): (seeds, set(range(8)))},
                    hops=4, overrides=("planner.ellipse.bounce_aware=true",))
    return off, on


def test_two_runs_exact_counts(two_runs: tuple[Path, Path]) -> None:
    c = compare_stores(*two_runs)
    assert c.labels == ("off", "on") and c.planners == ["normal"] and c.scenarios == [VP, CF]
    expect = {(VP, "off"): 5, (VP, "on"): 9, (CF, "off"): 10, (CF, "on"): 8, (ALL, "off"): 15, (ALL, "on"): 17}
    for (scen, arm), k in expect.items():
        r = c.row(scen, "normal", arm)
        n = 20 if scen == ALL else 10
        assert (r.n, r.successes) == (n, k)
        assert (r.ci_low, r.ci_high) == wilson_interval(k, n)
        assert r.mean_hops_to_goal == (5.0 if arm == "off" else 4.0)  # failures (9 hops) are excluded
        assert r.successes + sum(r.failures.values()) == r.n
    assert c.row(VP, "normal", "off").failures == {"collision": 2, "tipped": 3}  # seeds 6, 8 / 5, 7, 9
    assert c.row(CF, "normal", "on").failures == {"collision": 1, "tipped": 1}  # seeds 8 / 9
    vp, cf, pooled = c.pair(VP, "normal").result, c.pair(CF, "normal").result, c.pair(ALL, "normal").result
    assert (vp.n_pairs, vp.a_only, vp.b_only) == (10, 1, 5)
    assert vp.p_value == pytest.approx(2 * (1 + 6) / 64, rel=1e-12)
    assert (cf.n_pairs, cf.a_only, cf.b_only) == (10, 2, 0)
    assert cf.p_value == pytest.approx(0.5, rel=1e-12)
    assert (pooled.n_pairs, pooled.a_only, pooled.b_only) == (20, 3, 5)  # pairs are (scenario, seed)
    assert pooled.p_value == pytest.approx(2 * (1 + 8 + 28 + 56) / 256, rel=1e-12)
    assert all(p.unpaired_a == p.unpaired_b == p.pairing_mismatches == 0 for p in c.pairs)
    assert c.one_run_only == ([(VP, "blind")], [])


def test_two_runs_writes_files_into_run_b(two_runs: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    off, on = two_runs
    compare_runs(off, on)
    text = capsys.readouterr().out
    assert text.splitlines()[0].startswith(f"off: {off} (perception oracle; overrides none)")
    assert "overrides planner.ellipse.bounce_aware=true" in text.splitlines()[1]
    assert "in off only, left out: valley-plateau/blind" in text
    assert "no same-seed partner" not in text  # every seed paired
    md = (on / "comparison_runs.md").read_text()
    assert md.startswith("# Run comparison: off vs on") and "| valley-plateau | normal | on | 10 | 9/10 (90%) |" in md
    rows = (on / "comparison_runs.csv").read_text().splitlines()
    assert rows[0].startswith("scenario,planner,run,n,successes,success_rate,ci_low,ci_high")
    assert len(rows) == 1 + 6 and rows[1].startswith("valley-plateau,normal,off,10,5,0.5,")
    pairs = (on / "comparison_runs_pairs.csv").read_text().splitlines()
    assert pairs[0] == ("scenario,planner,run_a,run_b,n_pairs,a_only,b_only,p_value,pairing_mismatches,"
                        "unpaired_a,unpaired_b")
    assert pairs[1] == "valley-plateau,normal,off,on,10,1,5,0.21875,0,0,0"
    assert not (on / "comparison.md").exists()  # RUN_B's own within-run files are not touched


def test_two_runs_unmatched_seeds_left_out_of_pairing(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    # A: seeds 0-9, wins 0-5; B: seeds 2-11, wins 4-11, and seed 9 on other terrain.
    # Paired seeds 2-9: A only {2, 3}, B only {6, 7, 8, 9}; unpaired: A {0, 1} (both wins), B {10, 11}.
    a = _write_run(tmp_path / "x" / "run", {(VP, "normal"): (range(10), set(range(6)))}, hops=3)
    b = _write_run(tmp_path / "y" / "run", {(VP, "normal"): (range(2, 12), set(range(4, 12)))}, hops=3,
                   terrain={(VP, 9): "other"})
    c = compare_runs(a, b, out=tmp_path / "cmp")
    assert c.labels == ("A", "B")  # both directories are named "run"
    assert (c.row(VP, "normal", "A").successes, c.row(VP, "normal", "B").successes) == (6, 8)
    p = c.pair(VP, "normal")
    assert (p.result.n_pairs, p.result.a_only, p.result.b_only) == (8, 2, 4)
    assert p.result.p_value == pytest.approx(2 * (1 + 6 + 15) / 64, rel=1e-12)
    assert (p.unpaired_a, p.unpaired_b, p.pairing_mismatches) == (2, 2, 1)
    text = capsys.readouterr().out
    assert "2 mission(s) of A and 2 of B have no same-seed partner" in text and "left out of the pairing" in text
    assert "1 MISMATCHED" in text
    assert (tmp_path / "cmp" / "comparison_runs.md").is_file() and not (b / "comparison_runs.md").exists()


def test_cli_compare_two_runs_end_to_end(two_runs: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    off, on = two_runs
    assert main(["compare", str(off), str(on), "--labels", "bounce-off,bounce-on"]) == 0
    out = capsys.readouterr().out
    assert "bounce-off only" in out and "unpaired bounce-on" in out
    pair_line = ["valley-plateau", "normal", "10", "1", "5", "0.2188", "ok", "0", "0"]
    assert pair_line in [x.split() for x in out.splitlines()]
    assert (on / "comparison_runs_pairs.csv").read_text().splitlines()[1].startswith(
        "valley-plateau,normal,bounce-off,bounce-on,10,1,5,")
    assert main(["compare", str(off)]) == 0  # the one-run form is unchanged
    assert "McNemar p" in capsys.readouterr().out and (off / "comparison.md").is_file()


@pytest.mark.parametrize("argv", [
    ["{off}", "{on}", "{off}"],  # three directories
    ["{off}", "{tmp}/missing"],  # no such directory
    ["{off}", "{tmp}"],  # a directory that is not a run
    ["{off}", "{on}", "--labels", "same,same"],
    ["{off}", "{on}", "--labels", "just-one"],
    ["{off}", "--labels", "a,b"],  # --labels needs two runs
    ["{off}", "{off}"],
])
def test_cli_compare_bad_arguments_are_one_line_errors(argv: list[str], two_runs: tuple[Path, Path],
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    off, on = two_runs
    args = [a.format(off=off, on=on, tmp=off.parent) for a in argv]
    assert main(["compare", *args]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert len(captured.err.splitlines()) == 1 and captured.err.startswith("hopsim: error: ")


def test_one_sided_worse_p_is_the_exact_binomial_tail() -> None:
    from hopsim.batch.stats import one_sided_worse_p

    assert one_sided_worse_p(0, 0) == 1.0
    assert one_sided_worse_p(0, 2) == pytest.approx(0.25)
    assert one_sided_worse_p(0, 5) == pytest.approx(1 / 32)
    assert one_sided_worse_p(1, 5) == pytest.approx(7 / 64)
    assert one_sided_worse_p(5, 0) == pytest.approx(1.0)
