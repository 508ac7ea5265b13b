"""The geodesic angular term (planner.route.mode = geodesic, hopsim/planning/route.py)."""

from __future__ import annotations

import numpy as np
import pytest

from hopsim.planning.base import PlanContext
from hopsim.planning.config import PlannerConfig, RouteConfig
from hopsim.planning.factory import make_planner
from hopsim.planning.geometry import polar_grids
from hopsim.planning.route import BLOCKED, LANDABLE, UNKNOWN, cell_classes, cost_to_go, geodesic_angular
from hopsim.testing.clouds import flat_ground, terrain_cloud

M, CELL, D_MIN, D_MAX = 34, 0.5, 2.0, 7.0
GOAL = np.array([17.0 - 40.0, 17.0])  # 20 m straight up the image from the centre cell (17, 17)
CTX = PlanContext(np.radians(45.0), 1.62, np.radians(2.0), np.radians(2.0), 0.05, 0.1)


def _straight() -> np.ndarray:
    ii, jj = np.mgrid[0:M, 0:M]
    return np.hypot(ii + 0.5 - GOAL[0], jj + 0.5 - GOAL[1]) * CELL


def _cost(classes: np.ndarray, penalty: float = 1.0) -> np.ndarray:
    return cost_to_go(classes, CELL, GOAL, D_MIN, D_MAX, penalty)


def test_open_ground_costs_the_straight_line() -> None:
    cost = _cost(np.full((M, M), LANDABLE, np.int8))
    np.testing.assert_allclose(cost, _straight(), atol=1e-9)


def test_a_band_a_hop_clears_is_no_detour_and_a_wide_wall_is() -> None:
    narrow = np.full((M, M), LANDABLE, np.int8)
    narrow[8:12, :] = BLOCKED  # 2 m across the whole map between the rover and the goal: hopped over
    assert _cost(narrow)[17, 17] == pytest.approx(_straight()[17, 17])
    wall = np.full((M, M), LANDABLE, np.int8)
    wall[1:17, 0:25] = BLOCKED  # 8 m deep, over the line to the goal; open beyond column 25 (right)
    cost = _cost(wall)
    assert cost[17, 17] > _straight()[17, 17] + 0.5  # the route goes round
    assert cost[17, 30] < cost[17, 4]  # the open side is the cheaper one
    assert np.isfinite(cost[17, 17])


def test_unknown_ground_costs_its_penalty_and_no_route_is_infinite() -> None:
    ring = np.full((M, M), BLOCKED, np.int8)
    ring[17, 17] = LANDABLE
    assert not np.isfinite(_cost(ring)[17, 17])  # nothing to land on and the line is blocked
    unknown = np.full((M, M), LANDABLE, np.int8)
    unknown[1:17, 0:25] = UNKNOWN
    assert _cost(unknown, 0.0)[17, 17] == pytest.approx(_straight()[17, 17])  # unknown is not a wall


def test_cell_classes() -> None:
    flat = np.zeros((8, 8), bool)
    valid = np.zeros((8, 8), bool)
    flat[:4, :4] = valid[:4, :4] = True  # a flat, seen cell
    valid[:4, 4:] = True  # seen, not flat
    classes = cell_classes(flat, valid, 4, 0.3)
    assert classes.tolist() == [[LANDABLE, BLOCKED], [UNKNOWN, UNKNOWN]]


@pytest.mark.parametrize("goal_m, tol", [(200.0, 0.02), (20.0, 0.2)])
def test_on_open_ground_the_term_is_the_papers_cosine(goal_m: float, tol: float) -> None:
    polar = polar_grids(400, 8.4)
    every = np.ones((400, 400), bool)
    route = geodesic_angular(every, every, polar, goal_m, D_MIN, D_MAX, RouteConfig(mode="geodesic"))
    ring = (polar.dist_m >= D_MIN) & (polar.dist_m <= D_MAX)
    diff = np.abs(route.angular - np.clip(polar.cos_goal, 0.0, 1.0))[ring]
    assert diff.max() < tol
    assert float(route.angular[~ring].max()) == 0.0


def test_the_planner_with_the_route_term_plans_like_the_paper_on_open_ground() -> None:
    cloud = terrain_cloud(flat_ground, 200_000, radius=11.0, seed=3)
    plans = {mode: make_planner(PlannerConfig(route={"mode": mode}, pyramid_levels=(100, 200, 400)), CTX).plan(
        cloud, np.zeros(3), np.array([200.0, 0.0])) for mode in ("straight", "geodesic")}
    assert plans["straight"].target is not None and plans["geodesic"].target is not None
    assert abs(plans["geodesic"].deviation_deg) < 3.0
    np.testing.assert_allclose(plans["geodesic"].target[:2], plans["straight"].target[:2], atol=0.3)
    assert "route" in plans["geodesic"].diagnostics["timing_s"]
