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
