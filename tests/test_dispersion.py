"""hopsim dispersion: the Monte Carlo landing-model check (a reduced run end to end, and its statistics)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hopsim.batch.dispersion import no_noise_overrides, summarise
from hopsim.cli import main
from hopsim.planning.config import ellipse_scale

pytestmark = pytest.mark.usefixtures("isolated_cache")

SMALL = ["--set", "terrain.size_m=24", "--set", "goal.x_m=6", "--set", "terrain.resolution=101",
         "--set", "terrain.texture_px=256"]


def _hop(r_td: float, r_rest: float, along: float = 0.0, across: float = 0.0, bounce: float = 0.1) -> dict:
    return {"touchdown_r": r_td, "rest_r": r_rest, "touchdown_along_m": along, "touchdown_across_m": across,
            "ellipse": {"major_m": 0.2, "minor_m": 0.25}, "rest_minus_touchdown_m": bounce, "launched": True,
            "launch_attempts": 1, "outcome": "landed"}


def test_summary_counts_coverage_against_the_chi_square_radius() -> None:
    k90 = ellipse_scale(0.9)
    assert k90 == pytest.approx(2.1460, abs=1e-4) and ellipse_scale(0.3935) == pytest.approx(1.0, abs=1e-3)
    hops = [_hop(0.5, 0.5), _hop(1.5, 3.0), _hop(k90 - 1e-6, 0.1), _hop(k90 + 1e-6, 0.1)]
    s = summarise(hops, 0.9)
    assert s["n_hops"] == 4
    assert s["touchdown_coverage"] == 0.75 and s["rest_coverage"] == 0.75
    assert s["touchdown_coverage_by_level"]["0.3935"] == 0.25
    assert s["failed_launches"] == 0


def test_summary_spread_in_sigma_units() -> None:
    rng = np.random.default_rng(0)
    hops = [_hop(0.0, 0.0, float(a), float(c)) for a, c in rng.normal(0, 1, (2000, 2)) * [0.2, 0.25]]
    s = summarise(hops, 0.9)
    assert s["std_along_over_sigma"] == pytest.approx(1.0, abs=0.05)
    assert s["std_across_over_sigma"] == pytest.approx(1.0, abs=0.05)
    assert abs(s["bias_along_m"]) < 0.02


def test_dispersion_cli_end_to_end(tmp_path, capsys) -> None:
    out = tmp_path / "disp"
    assert main(["dispersion", "flat-rocky", "--hops", "3", "--seed", "5", *SMALL, "--out", str(out)]) == 0
    data = json.loads((out / "dispersion.json").read_text())
    s = data["summary"]
    assert {"n_hops", "nominal_coverage", "touchdown_coverage", "rest_coverage", "bias_along_m", "bias_across_m",
            "rest_minus_touchdown_m", "touchdown_coverage_by_level"} <= set(s)
    assert s["nominal_coverage"] == 0.9 and 1 <= s["n_hops"] <= 3
    for h in data["hops"]:
        for key in ("start", "target", "touchdown", "rest"):
            assert len(h[key]) == 3 and np.all(np.isfinite(h[key]))
        assert h["ellipse"]["axes"] == "1-sigma" and h["ellipse"]["major_m"] > 0
        assert h["touchdown_r"] >= 0
        assert "failure" in h and (h["failure"] is None) == (h["outcome"] == "landed" or not h["launched"])
    assert s["hops_executed"] == 3 and s["starts"] >= 3 and "refused" in s
    assert s["failures"]["n_failed"] == sum(1 for h in data["hops"] if h["failure"])
    assert (out / "dispersion.png").is_file()
    assert "touchdown coverage" in capsys.readouterr().out


def test_no_noise_zeroes_every_sigma(tmp_path) -> None:
    from hopsim.config import load_scenario

    cfg = load_scenario("flat-rocky", no_noise_overrides())
    assert all(v == 0 for v in cfg.noise.model_dump().values())


def test_bad_hop_count_is_one_line(capsys) -> None:
    assert main(["dispersion", "flat-rocky", "--hops", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--hops" in err[0]


# --- why hops failed (hopsim.batch.dispersion_failures) ---------------------------------------------


def test_phase_counts_ground_contacts() -> None:
    from hopsim.batch.dispersion_failures import phase_of

    contacts = (1.20, 1.55, 1.80)  # touchdown, then two bounce landings
    assert phase_of(1.0, contacts) == "flight"
    assert phase_of(1.20, contacts) == "first impact"  # the touchdown step itself
    assert phase_of(1.54, contacts) == "first impact"
    assert phase_of(1.55, contacts) == "bounce 1"
    assert phase_of(2.5, contacts) == "bounce 2"
    assert phase_of(float("nan"), contacts) == "unknown"
    assert phase_of(1.0, ()) == "flight"


def test_first_tip_time_reads_the_body_tilt() -> None:
    from hopsim.batch.dispersion_failures import first_tip_time_s

    t = np.linspace(0.0, 1.0, 11)
    tilt = np.radians(np.linspace(0.0, 100.0, 11))  # 10 deg per sample about the x axis
    traj = np.zeros((11, 8))
    traj[:, 0], traj[:, 4], traj[:, 5] = t, np.cos(tilt / 2), np.sin(tilt / 2)
    assert first_tip_time_s(traj, 60.0) == pytest.approx(0.7)  # 70 deg is the first sample over 60
    assert np.isnan(first_tip_time_s(traj, 120.0)) and np.isnan(first_tip_time_s(np.zeros((0, 8)), 60.0))


def _failed(outcome: str, phase: str, inside: bool) -> dict:
    cause = f"{outcome}, {phase}, touchdown {'inside' if inside else 'outside'} the ellipse"
    return {"launched": True, "failure": {"outcome": outcome, "phase": phase, "touchdown_in_ellipse": inside,
                                          "cause": cause, "hit": None}}


def test_failure_summary_splits_by_cause_phase_and_ellipse() -> None:
    from hopsim.batch.dispersion_failures import summarise_failures

    hops = [{"launched": True, "failure": None}] * 6 + [
        _failed("collision", "first impact", True), _failed("collision", "bounce 2", False),
        _failed("collision", "first impact", True), _failed("tipped", "bounce 1", True)]
    f = summarise_failures(hops)
    assert f["n_failed"] == 4 and f["per_hop_risk"] == pytest.approx(0.4)
    assert f["by_outcome_and_phase"] == {"collision": {"first impact": 2, "bounce 2": 1}, "tipped": {"bounce 1": 1}}
    assert f["touchdown_in_ellipse"] == {"inside": 3, "outside": 1}
    assert next(iter(f["causes"])) == "collision, first impact, touchdown inside the ellipse"
    assert sum(f["causes"].values()) == 4


def test_rock_hit_names_the_terrain_rock(tmp_path) -> None:
    """The geom id a rock contact reports maps back to the terrain's rock (ground truth: its radius, top)."""
    import mujoco

    from hopsim.batch.dispersion_failures import _rock_hit
    from hopsim.config import load_scenario
    from hopsim.mission.execute import build_mission_world

    cfg = load_scenario("flat-rocky", [s for s in SMALL if s != "--set"])
    mw = build_mission_world(cfg)
    rock = len(mw.terrain.rocks) // 2
    geom = mujoco.mj_name2id(mw.world.model, mujoco.mjtObj.mjOBJ_GEOM, f"rock_{rock}")
    hit = _rock_hit(mw.terrain, mw.world.model, geom, lambda xyz: 1.5)
    assert hit["rock"] == rock and hit["radius_m"] == pytest.approx(mw.terrain.rocks[rock].radius)
    assert 0.2 * hit["radius_m"] < hit["height_m"] < 3.0 * hit["radius_m"] and hit["centre_r"] == 1.5
    assert _rock_hit(mw.terrain, mw.world.model, -1, lambda xyz: 0.0) is None
    assert _rock_hit(mw.terrain, mw.world.model, mw.world.ids.terrain_geom, lambda xyz: 0.0) is None


def test_refused_starts_are_counted_and_replaced(tmp_path, monkeypatch) -> None:
    """--hops N flies N hops: a start the planner refuses is counted in summary.refused, not in the hops."""
    import hopsim.batch.dispersion as disp
    from hopsim.config import load_scenario

    real = disp._fly_planned_hop
    calls = []

    def every_other(*args, **kwargs):
        calls.append(1)
        return None if len(calls) % 2 == 1 else real(*args, **kwargs)

    monkeypatch.setattr(disp, "_fly_planned_hop", every_other)
    cfg = load_scenario("flat-rocky", [s for s in SMALL if s != "--set"] + ["seed=5"])
    s = disp.run_dispersion(cfg, 2, tmp_path / "d")["summary"]
    assert s["hops_executed"] == 2 and s["starts"] == 4
    assert s["refused"] == {"no_safe_target": 2} and s["refused_fraction"] == 0.5
    assert s["requested_hops"] == 2 and "failures" in s and isinstance(s["outcomes"], dict)
    assert all(isinstance(v, int) for v in s["outcomes"].values())  # flat outcome -> count


def test_flat_in_plan_reads_the_planners_own_map() -> None:
    """A rock the plan's flat map marks is 'marked'; one in flat pixels is 'called flat' (a missed hazard)."""
    from types import SimpleNamespace

    from hopsim.batch.dispersion_failures import flat_in_plan
    from hopsim.planning.geometry import MapGeometry

    geom = MapGeometry.facing(np.zeros(3), np.array([10.0, 0.0]), half_size_m=5.0, n_px=100)  # 0.1 m pixels
    flat = np.ones((100, 100), bool)
    u, v = geom.world_to_pixel(2.0, 1.0)
    flat[int(v), int(u)] = False  # one unflat pixel at (2, 1)
    plan = SimpleNamespace(geometry=geom, maps={"flat": flat})
    assert flat_in_plan(plan, np.array([2.0, 1.0, 0.0]), 0.15) is False
    assert flat_in_plan(plan, np.array([-2.0, 1.0, 0.0]), 0.15) is True
    assert flat_in_plan(plan, np.array([20.0, 0.0, 0.0]), 0.15) is None  # off the map
    assert flat_in_plan(SimpleNamespace(geometry=None, maps={}), np.zeros(3), 0.1) is None


def test_the_figure_draws_without_noise(tmp_path) -> None:
    """--no-noise gives 1-σ axes of 0: the figure falls back to metres instead of dividing by zero."""
    from hopsim.batch.dispersion import plot_dispersion

    hops = [_hop(0.0, 0.0, 0.01, -0.02) for _ in range(5)]
    for h in hops:
        h["ellipse"] = {"major_m": 0.0, "minor_m": 0.0}
        h["rest_along_m"], h["rest_across_m"] = 0.1, 0.0
    plot_dispersion(hops, 0.9, tmp_path / "d.png")
    assert (tmp_path / "d.png").stat().st_size > 1000
