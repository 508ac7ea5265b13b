"""The hop-risk planner (planner.risk): the tipping model, its fit, the risk field and the choice it makes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hopsim.perception.cloud import PointCloud
from hopsim.physics.bounce import BounceModel, fit_tip_logistic, tip_probability
from hopsim.planning.base import PlanContext
from hopsim.planning.config import PlannerConfig
from hopsim.planning.factory import make_planner
from hopsim.planning.risk import block_mean, blur, gaussian_weights
from hopsim.testing.clouds import flat_ground, terrain_cloud

TIP_LOGIT = np.array([-10.4, 0.455])  # about what the simulator gives at Mars gravity (P(16°) ≈ 4 %)
CTX = PlanContext(np.radians(45.0), 3.71, np.radians(2.0), np.radians(2.0), 0.05, 0.1, footprint_radius_m=0.125)
POS = np.zeros(3)
GOAL = np.array([20.0, 0.0])
RAMP_SLOPE_DEG = 14.0  # under α = 20° (the flat mask passes it) but P(tip) ≈ 2 %: over the 1 % cap


def _model(tip_logit: np.ndarray = TIP_LOGIT) -> BounceModel:
    """A landing model with a small, slope-independent bounce and the given tipping law."""
    z = np.zeros((2, 2))
    return BounceModel(np.array([1.0, 8.0]), np.array([0.0, 20.0]), z, z + 0.05, z + 0.05, tip_logit)


def _ramp_ahead(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Level ground, but a cross-sloped band straight toward the goal (3 m < x, |y| < 2.5 m)."""
    band = (x > 3.0) & (np.abs(y) < 2.5)
    return np.where(band, np.tan(np.radians(RAMP_SLOPE_DEG)) * (y + 2.5), flat_ground(x, y))


@pytest.fixture(scope="module")
def ramp_cloud() -> PointCloud:
    return terrain_cloud(_ramp_ahead, 200_000, seed=21)


def _plan(cloud: PointCloud, risk: bool, **risk_kw: float):
    cfg = PlannerConfig(name="normal", risk={"enabled": risk, **risk_kw})
    return make_planner(cfg, dataclasses.replace(CTX, bounce=_model())).plan(cloud, POS, GOAL)


def test_logistic_fit_recovers_a_known_tipping_law() -> None:
    rng = np.random.default_rng(3)
    slopes = rng.uniform(0.0, 30.0, 20_000)
    tipped = rng.uniform(size=slopes.size) < tip_probability(TIP_LOGIT, slopes)
    a, b = fit_tip_logistic(slopes, tipped)
    assert a == pytest.approx(TIP_LOGIT[0], abs=0.8) and b == pytest.approx(TIP_LOGIT[1], abs=0.04)
    assert tip_probability(np.array([a, b]), 16.0) == pytest.approx(tip_probability(TIP_LOGIT, 16.0), rel=0.15)


def test_logistic_fit_without_a_single_tip_predicts_almost_none() -> None:
    a, b = fit_tip_logistic(np.linspace(0.0, 20.0, 200), np.zeros(200, bool))
    assert np.isfinite([a, b]).all() and tip_probability(np.array([a, b]), 20.0) < 1e-3


def test_tip_probability_rises_with_slope() -> None:
    p = tip_probability(TIP_LOGIT, np.array([0.0, 8.0, 14.0, 20.0, 30.0]))
    assert (np.diff(p) > 0).all() and p[0] < 1e-4 and 0.1 < p[3] < 0.4 and p[4] > 0.9


def test_blur_treats_the_outside_of_the_map_as_failure() -> None:
    field = np.zeros((60, 60))
    out = blur(field, 3.0)
    assert out[30, 30] == pytest.approx(0.0, abs=1e-12)  # 10 σ from any edge
    assert 0.4 < out[30, 0] < 0.6  # on the edge: half the kernel outside
    assert gaussian_weights(2.5).sum() == pytest.approx(1.0, abs=1e-15)
    assert block_mean(np.arange(16.0).reshape(4, 4), 2).tolist() == [[2.5, 4.5], [10.5, 12.5]]
    assert block_mean(np.zeros((3, 3)), 2)[1, 1] == pytest.approx(0.75)  # padded with failure


def test_without_risk_the_planner_lands_on_the_slope_straight_ahead(ramp_cloud: PointCloud) -> None:
    res = _plan(ramp_cloud, risk=False)
    assert res.status == "ok" and res.target is not None
    assert abs(res.target[1]) < 2.0 and res.target[0] > 3.5  # on the 14° band
    assert "hop_risk" not in res.diagnostics and "over_risk_cap" not in res.record_numbers()


def test_risk_moves_the_target_off_the_slope_and_under_the_cap(ramp_cloud: PointCloud) -> None:
    res = _plan(ramp_cloud, risk=True)
    assert res.status == "ok" and res.target is not None
    on_band = res.target[0] > 3.0 and abs(res.target[1]) < 2.5
    assert not on_band
    assert res.diagnostics["hop_risk"] <= 0.01
    risk_img = res.maps["risk"]
    # the band's candidates carry at least the 14° tipping risk (~2 %), the open level ground far less
    x, y = res.geometry.pixel_centers_world()
    band = (x > 4.0) & (np.abs(y) < 1.5) & (np.hypot(x, y) < 6.5) & res.maps["safe"]
    level = (x < 2.9) & (np.hypot(x, y) > 2.3) & (np.abs(y) > 1.0) & res.maps["safe"]
    assert band.any() and level.any()
    assert np.nanmin(risk_img[band]) >= 0.9 * tip_probability(TIP_LOGIT, RAMP_SLOPE_DEG)
    assert np.nanmedian(risk_img[level]) < 0.003
    assert res.diagnostics["timing_s"]["risk"] < 5.0  # present, and not absurd (timings belong to benchmarks)


def test_the_selection_terms_still_sum_to_the_score(ramp_cloud: PointCloud) -> None:
    res = _plan(ramp_cloud, risk=True)
    r, c = res.target_pixel
    total = sum(float(t[r, c]) for t in res.details["score_terms"].values())
    assert np.exp(total) == pytest.approx(float(res.maps["selection"][r, c]), rel=1e-5)


def test_a_cap_no_pixel_meets_refuses_with_the_reason_without_fallback(ramp_cloud: PointCloud) -> None:
    res = _plan(ramp_cloud, risk=True, max_hop_risk=1e-9, fallback=False)
    assert res.status == "no_safe_target"
    assert "planner.risk.max_hop_risk" in res.reason


def test_with_fallback_the_least_risky_target_over_the_cap_is_taken(ramp_cloud: PointCloud) -> None:
    capped = _plan(ramp_cloud, risk=True)
    res = _plan(ramp_cloud, risk=True, max_hop_risk=1e-9, weight=1e-9 * 50.0)  # cap below every pixel
    assert res.status == "ok" and res.diagnostics["over_risk_cap"] and not capped.diagnostics["over_risk_cap"]
    # the risk factor exp(-w·r/cap) = exp(-50 r) at this setting still keeps it off the band's 2 %
    assert res.diagnostics["hop_risk"] < 0.01 and not (res.target[0] > 3.0 and abs(res.target[1]) < 2.5)


def test_risk_without_a_landing_model_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match=r"planner\.risk\.enabled needs the landing model"):
        make_planner(PlannerConfig(name="normal", risk={"enabled": True}), CTX)


def test_a_risk_plan_draws_its_risk_map(ramp_cloud: PointCloud, tmp_path) -> None:
    import cv2

    from hopsim.planning.figures import RISK_FIGURES, _risk_image, write_plan_figures

    res = _plan(ramp_cloud, risk=True)
    paths = {p.name for p in write_plan_figures(res, tmp_path)}
    assert set(RISK_FIGURES) <= paths and cv2.imread(str(tmp_path / next(iter(RISK_FIGURES)))) is not None
    m = res.maps
    white = (_risk_image(m["risk"], m["safe"], res) == 255).all(axis=2)
    assert white.sum() > 100  # the cap's contour around the band
    res.diagnostics["risk_cap"] = 1.0  # nothing is over a 100 % cap: no contour
    assert not (_risk_image(m["risk"], m["safe"], res) == 255).all(axis=2).any()
    assert not set(RISK_FIGURES) & {p.name for p in write_plan_figures(_plan(ramp_cloud, risk=False), tmp_path / "b")}


@pytest.mark.slow
def test_the_simulator_measured_tipping_law_matches_the_landings() -> None:
    """The landing model of a shipped scenario (cached; measured once, ~16 s): level ground hardly ever
    tips the rover, 24° mostly does (100 landings per slope gave 0/300 below 8°, 54-62 % at 24°)."""
    from hopsim.config import load_scenario
    from hopsim.mission.execute import mission_bounce_model

    cfg = load_scenario("valley-plateau", ["planner.risk.enabled=true"])
    model = mission_bounce_model(cfg)
    assert model is not None
    p = model.tip_probability(np.array([0.0, 8.0, 16.0, 24.0]))
    assert p[0] < 1e-3 and p[1] < 0.01 and 0.01 < p[2] < 0.15 and 0.3 < p[3] < 0.9
    assert model.tip_logit[1] > 0  # steeper is worse


def test_risk_counts_per_metre_of_progress() -> None:
    """A sideways hop gains nothing: at 0.5 % it costs more than a straight full hop at 1.5 %."""
    from hopsim.planning.geometry import polar_grids
    from hopsim.planning.selection import per_full_hop_risk

    polar = polar_grids(200, 8.4)
    n = 200
    straight = (n // 2 - int(7.0 / (16.8 / n)), n // 2)  # 7 m toward the goal (image up)
    sideways = (n // 2, n // 2 + int(3.0 / (16.8 / n)))  # 3 m to the right: no progress
    risk = np.zeros((n, n))
    risk[straight], risk[sideways] = 0.015, 0.005
    rho = per_full_hop_risk(risk, polar, 7.0)
    assert rho[straight] == pytest.approx(0.015, rel=0.02)
    assert rho[sideways] > rho[straight] and rho[sideways] == pytest.approx(0.005 / 0.05, rel=1e-9)
