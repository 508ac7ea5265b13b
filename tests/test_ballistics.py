"""Range equation, its inverse and analytic derivatives (both landing branches)."""

from __future__ import annotations

import numpy as np
import pytest

from hopsim.physics.ballistics import (
    flight_time,
    hop_distance,
    hop_distance_derivatives,
    landing_branch,
    launch_speed,
)

G = 1.62


@pytest.mark.parametrize("theta_deg", [30.0, 45.0, 60.0])
def test_inversion_round_trip(theta_deg: float) -> None:
    th = np.radians(theta_deg)
    d = np.linspace(0.5, 9.0, 40)[:, None]
    h = np.linspace(-3.0, 3.0, 25)[None, :]
    v = launch_speed(d, th, G, h)
    ok = np.isfinite(v)
    assert ok.mean() > 0.8
    back = hop_distance(v, th, G, h, landing_branch(d, v, th, G))
    np.testing.assert_allclose(back[ok], np.broadcast_to(d, ok.shape)[ok], rtol=1e-9, atol=1e-9)
    # unreachable exactly where the target lies on or above the launch line (d·tanΘ + h <= 0)
    np.testing.assert_array_equal(~ok, np.broadcast_to(d * np.tan(th) + h <= 0, ok.shape))


def test_flat_ground_closed_form() -> None:
    th = np.radians(45.0)
    v = 3.0
    np.testing.assert_allclose(hop_distance(v, th, G, 0.0), v**2 * np.sin(2 * th) / G)
    np.testing.assert_allclose(flight_time(v, th, G, 0.0), 2 * v * np.sin(th) / G)


@pytest.mark.parametrize("branch", [1.0, -1.0])
@pytest.mark.parametrize("theta_deg", [35.0, 45.0, 55.0])
def test_derivatives_match_finite_differences(theta_deg: float, branch: float) -> None:
    th = np.radians(theta_deg)
    v = np.array([2.0, 2.5, 3.0, 3.5])
    # the ascending branch exists only for targets above the launch point (h < 0)
    h = np.array([-1.0, -0.5, 0.5, 1.0]) if branch > 0 else np.array([-0.3, -0.6, -0.9, -1.2])
    dth, dv = hop_distance_derivatives(v, th, G, h, branch)
    eps = 1e-6
    fd_th = (hop_distance(v, th + eps, G, h, branch) - hop_distance(v, th - eps, G, h, branch)) / (2 * eps)
    fd_v = (hop_distance(v + eps, th, G, h, branch) - hop_distance(v - eps, th, G, h, branch)) / (2 * eps)
    np.testing.assert_allclose(dth, fd_th, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(dv, fd_v, rtol=1e-6, atol=1e-8)


def test_ascending_branch_only_for_high_targets() -> None:
    th = np.radians(45.0)
    d = 2.0
    for h, expected in [(0.0, 1.0), (-0.9, 1.0), (-1.1, -1.0)]:  # switch at -h = d·tanΘ/2 = 1
        v = launch_speed(d, th, G, h)
        assert landing_branch(d, v, th, G) == expected
        assert hop_distance(v, th, G, h, expected) == pytest.approx(d)
