"""The hop-risk planner (planner.risk): the tipping model, its fit, the risk field and the choice it makes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hopsim.perception.cloud import PointCloud
from hopsim.physics.bounce import BounceModel, fit_landing_cell, fit_tip_logistic, tip_probability
from hopsim.planning.base import PlanContext
from hopsim.planning.config import PlannerConfig
from hopsim.planning.factory import make_planner
from hopsim.planning.risk import (
    SlopeLookup,
    block_mean,
    blur,
    gaussian_weights,
    ground_plane,
    hop_risk,
    pixel_failure,
)
from hopsim.testing.clouds import flat_ground, terrain_cloud

TIP_LOGIT = np.array([-10.4, 0.455, 0.0])  # (a, b per °, c per m/s): P(16°) ≈ 4 % at any speed
CTX = PlanContext(np.radians(45.0), 3.71, np.radians(2.0), np.radians(2.0), 0.05, 0.1, footprint_radius_m=0.125)
POS = np.zeros(3)
GOAL = np.array([20.0, 0.0])
RAMP_SLOPE_DEG = 14.0  # under α = 20° (the flat mask passes it) but P(tip) ≈ 2 %: over the 1 % cap


def _model(tip_logit: np.ndarray = TIP_LOGIT, downhill_m: float = 0.0) -> BounceModel:
    """A landing model with a small, slope-independent bounce, the given tipping law and downhill drift."""
    z = np.zeros((2, 2))
    return BounceModel(np.array([1.0, 8.0]), np.array([0.0, 20.0]), z, z + 0.05, z + 0.05, tip_logit,
                       z, z + downhill_m, z + 0.05, z, z)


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
    """A law that falls with speed (slow landings tip more), sampled 20 000 times, is recovered."""
    truth = np.array([-7.0, 0.4, -0.8])
    rng = np.random.default_rng(3)
    slopes, speeds = rng.uniform(0.0, 30.0, 20_000), rng.uniform(1.5, 5.5, 20_000)
    tipped = rng.uniform(size=slopes.size) < tip_probability(truth, slopes, speeds)
    a, b, c = fit_tip_logistic(slopes, speeds, tipped)
    assert a == pytest.approx(truth[0], abs=0.8) and b == pytest.approx(truth[1], abs=0.04)
    assert c == pytest.approx(truth[2], abs=0.15)
    for v in (2.0, 5.0):
        assert tip_probability(np.array([a, b, c]), 16.0, v) == pytest.approx(tip_probability(truth, 16.0, v), rel=0.15)


def test_logistic_fit_without_a_single_tip_predicts_almost_none() -> None:
    beta = fit_tip_logistic(np.linspace(0.0, 20.0, 200), np.full(200, 3.0), np.zeros(200, bool))
    assert np.isfinite(beta).all() and tip_probability(beta, 20.0, 3.0) < 1e-3


def test_tip_probability_rises_with_slope() -> None:
    p = tip_probability(TIP_LOGIT, np.array([0.0, 8.0, 14.0, 20.0, 30.0]), 3.0)
    assert (np.diff(p) > 0).all() and p[0] < 1e-4 and 0.1 < p[3] < 0.4 and p[4] > 0.9


def test_blur_treats_the_outside_of_the_map_as_failure() -> None:
    field = np.zeros((60, 60))
    out = blur(field, 3.0)
    assert out[30, 30] == pytest.approx(0.0, abs=1e-12)  # 10 σ from any edge
    assert 0.4 < out[30, 0] < 0.6  # on the edge: half the kernel outside
    assert gaussian_weights(2.5).sum() == pytest.approx(1.0, abs=1e-15)
    assert block_mean(np.arange(16.0).reshape(4, 4), 2).tolist() == [[2.5, 4.5], [10.5, 12.5]]
    assert block_mean(np.zeros((3, 3)), 2)[1, 1] == pytest.approx(0.75)  # padded with failure
    assert blur(field, 3.0, outside=0.1)[30, 0] == pytest.approx(0.1 * out[30, 0], rel=1e-12)


def test_the_landing_fit_separates_the_downhill_drift_from_the_scatter() -> None:
    """Landings from 48 directions that roll 0.3 m on and 1.2 m downhill, with 0.1 m scatter and two long
    rolls: the fit recovers both drifts, the core and the tail, where the pooled spread is mostly the drift."""
    rng = np.random.default_rng(5)
    psi = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    u = np.c_[np.cos(psi), np.sin(psi)]
    downhill = np.array([-1.0, 0.0])
    d = 0.3 * u + 1.2 * downhill + rng.normal(0.0, 0.1, u.shape)
    d[0] += [0.0, 3.0]  # two long rolls across the fall line (u = ±x): neither drift moves
    d[24] += [0.0, -3.0]
    cell = fit_landing_cell(u, d, downhill)
    assert cell.drift_along_m == pytest.approx(0.3, abs=0.08) and cell.drift_downhill_m == pytest.approx(1.2, abs=0.08)
    assert cell.core_m == pytest.approx(0.1, abs=0.03)
    assert cell.tail_fraction == pytest.approx(2 / 48) and cell.tail_m == pytest.approx(3.0 / np.sqrt(2), rel=0.1)
    assert cell.std_along_m > 0.7 and cell.std_across_m > 0.7  # pooled over directions: the drift shows as spread
    level = fit_landing_cell(u, d, None)
    assert level.drift_downhill_m == 0.0 and level.drift_along_m == pytest.approx(cell.mean_along_m)
    assert fit_landing_cell(np.zeros((0, 2)), np.zeros((0, 2)), downhill).core_m == 0.0


def test_a_heavy_tail_weighs_far_hazards_by_its_fraction_only() -> None:
    """A rock band 1.5 m from the target: invisible to a 5 cm core, and seen by a 1.5 m tail in
    proportion to the tail's fraction (a single wide Gaussian of the same RMS would weigh it fully)."""
    from types import SimpleNamespace

    n, px = 200, 0.04
    height = np.zeros((n, n))
    flat = np.ones((n, n), bool)
    flat[:, 60:80] = False  # 2.4-3.2 m from the left edge
    valid = np.ones((n, n), bool)
    ef = SimpleNamespace(idx=np.array([100 * n + 117]), speed_mps=np.array([4.0]), major_m=np.array([0.05]),
                         minor_m=np.array([0.05]))  # 1.5 m right of the band
    cfg = PlannerConfig(name="normal", risk={"enabled": True, "hazard_pixel_risk": 1.0})
    z = np.zeros((2, 2))

    def risk(fraction: float) -> float:
        model = BounceModel(np.array([1.0, 8.0]), np.array([0.0, 20.0]), z, z, z, TIP_LOGIT,
                            z, z, z + 0.05, z + fraction, z + 1.5)
        return float(hop_risk(flat, valid, height, np.ones((n, n)), ef, px, cfg, model).hop[0])

    assert risk(0.0) < 1e-4
    assert risk(0.1) == pytest.approx(0.1 * (risk(1.0) - risk(0.0)) + risk(0.0), rel=1e-9)
    assert risk(1.0) > 0.1


def test_the_ground_plane_reads_slope_and_fall_line_at_the_rover_scale() -> None:
    """A 12° plane rising toward +col (image right) with 2 cm pixel-scale bumps: the plane's n_v is
    cos 12°, downhill is -col, and the rough pixels' own n_v would read a steeper slope."""
    n, px = 120, 0.02
    rng = np.random.default_rng(1)
    col = np.arange(n) * px
    height = np.tan(np.radians(12.0)) * np.broadcast_to(col, (n, n)) + rng.normal(0.0, 0.004, (n, n))
    valid = np.ones((n, n), bool)
    g_row, g_col = np.gradient(height, px)
    pixel_n_v = 1.0 / np.sqrt(1.0 + g_row**2 + g_col**2)
    plane_n_v, down, plane_h = ground_plane(height, valid, pixel_n_v, px, 50)
    centre = (slice(30, 90), slice(30, 90))
    assert np.abs(plane_n_v[centre] - np.cos(np.radians(12.0))).max() < 0.003
    assert np.median(pixel_n_v[centre]) < np.cos(np.radians(12.0)) - 0.003
    assert np.abs(down[0][centre] + 1.0).max() < 0.01 and np.abs(down[1][centre]).max() < 0.1
    assert np.abs(plane_h - height)[centre].max() < 0.02  # the bumps are 4 mm
    same_n_v, no_dir, _ = ground_plane(height, valid, pixel_n_v, px, 1)
    assert np.array_equal(same_n_v, pixel_n_v) and not no_dir.any()


def test_unseen_ground_takes_the_seen_grounds_mean_or_certain_failure() -> None:
    flat = np.ones((10, 10), bool)
    flat[0, :5] = False  # 5 unsafe pixels of the 50 seen
    valid = np.zeros((10, 10), bool)
    valid[:5] = True
    tip = SlopeLookup.of(np.ones((10, 10))).tip(_model(), 1.0)
    assert tip[0, 0] == pytest.approx(float(_model().tip_probability(0.0, 1.0)), rel=1e-9)
    field, seen = pixel_failure(flat, valid, tip, unknown_ground="seen_mean")
    assert seen == pytest.approx(0.1 + 0.9 * tip[0, 0], rel=1e-6) and field[9, 9] == pytest.approx(seen, rel=1e-6)
    assert field[0, 0] == 1.0 and field[1, 1] == pytest.approx(tip[0, 0], rel=1e-6)
    field, certain = pixel_failure(flat, valid, tip, unknown_ground="certain")
    assert certain == 1.0 and field[9, 9] == 1.0


def test_the_slope_lookup_is_the_tipping_law_at_the_slope() -> None:
    n_v = np.cos(np.radians(np.array([[0.0, 5.0], [12.3, 19.9]])))
    law = _model().tip_probability(np.array([[0.0, 5.0], [12.3, 19.9]]), 2.0)
    assert np.allclose(SlopeLookup.of(n_v).tip(_model(), 2.0), law, rtol=2e-3)


def test_a_flat_topped_rock_counts_when_it_stands_above_the_ground_plane() -> None:
    """A 12 cm rock of 10 cm radius whose top the flat mask passes, 0.15 m from the target: no risk by
    the flat mask alone, a hazard with planner.risk.rock_height_m = 0.05."""
    from types import SimpleNamespace

    n, px = 200, 0.02
    rows, cols = np.mgrid[0:n, 0:n]
    rock = np.hypot(rows - 100, cols - 115) * px < 0.1
    height = np.where(rock, 0.12, 0.0)
    flat, valid = np.ones((n, n), bool), np.ones((n, n), bool)
    ef = SimpleNamespace(idx=np.array([100 * n + 100]), speed_mps=np.array([4.0]), major_m=np.array([0.1]),
                         minor_m=np.array([0.1]))

    def risk(rock_height_m: float) -> float:
        cfg = PlannerConfig(name="normal", risk={"enabled": True, "hazard_pixel_risk": 1.0,
                                                  "rock_height_m": rock_height_m})
        return float(hop_risk(flat, valid, height, np.ones((n, n)), ef, px, cfg, _model()).hop[0])

    assert risk(0.0) < 1e-3 and risk(0.05) > 0.01


def test_the_rest_drifts_down_the_fall_line_toward_a_hazard() -> None:
    """A 14° plane rising toward +col with a rock band at its foot: a target 0.6 m uphill of the band
    is riskier when the landing model says the rover slides 0.65 m downhill (onto the band) than when it
    says it stays."""
    from types import SimpleNamespace

    n, px = 200, 0.04
    col = np.broadcast_to(np.arange(n) * px, (n, n))
    height = np.tan(np.radians(14.0)) * col
    flat = np.ones((n, n), bool)
    flat[:, 60:64] = False  # the band, 2.4-2.56 m from the left edge
    valid = np.ones((n, n), bool)
    n_v = np.full((n, n), np.cos(np.radians(14.0)))
    target = 100 * n + 79  # row 100 (the image centre's), 0.6 m right of the band: uphill
    ef = SimpleNamespace(idx=np.array([target]), speed_mps=np.array([4.0]), major_m=np.array([0.05]),
                         minor_m=np.array([0.05]))
    cfg = PlannerConfig(name="normal", risk={"enabled": True, "slope_scale_m": 1.0, "hazard_pixel_risk": 1.0})
    still = hop_risk(flat, valid, height, n_v, ef, px, cfg, _model(downhill_m=0.0)).hop[0]
    slides = hop_risk(flat, valid, height, n_v, ef, px, cfg, _model(downhill_m=0.65)).hop[0]
    assert still < 0.05 and slides > 0.3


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
    assert np.nanmin(risk_img[band]) >= 0.9 * tip_probability(TIP_LOGIT, RAMP_SLOPE_DEG, 3.0)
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
    tips the rover, 24° often does, a slow landing more often than a fast one."""
    from hopsim.config import load_scenario
    from hopsim.mission.execute import mission_bounce_model

    cfg = load_scenario("valley-plateau", ["planner.risk.enabled=true"])
    model = mission_bounce_model(cfg)
    assert model is not None
    slow, fast = float(model.speeds_mps[0]), float(model.speeds_mps[-1])
    p = model.tip_probability(np.array([0.0, 8.0, 16.0, 24.0]), fast)
    assert p[0] < 2e-3 and p[1] < 0.02 and 0.005 < p[2] < 0.15 and 0.1 < p[3] < 0.9
    assert model.tip_logit[1] > 0 and model.tip_logit[2] < 0  # steeper is worse, faster is better
    assert model.tip_probability(16.0, slow) > p[2]
    # the rover rolls downhill on a slope (14° and 20°, every speed), and on every slope the residual's
    # core is narrower than the spread pooled over approach directions (its per-axis RMS)
    assert (model.drift_downhill_m[:, 2:] > 0.1).all() and (model.drift_downhill_m[:, 0] == 0).all()
    pooled = np.sqrt(0.5 * (model.std_along_m**2 + model.std_across_m**2))
    assert (model.core_m[:, 1:] < pooled[:, 1:]).all()
    assert ((model.tail_fraction >= 0) & (model.tail_fraction < 0.3)).all()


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
