"""The mission's planners: the recovery re-plan (mission.recovery), a hop short of an unknown ring instead of
the mission's end, and the last hop's annulus (mission.goal_approach)."""

from __future__ import annotations

import numpy as np

from hopsim.config import load_scenario
from hopsim.mission.planners import GoalAwarePlanners, plan_with_recovery
from hopsim.perception.cloud import PointCloud
from hopsim.planning.base import PlanContext
from hopsim.status import NO_SAFE_TARGET, OK
from hopsim.testing.clouds import flat_ground, rock, terrain_cloud

CTX = PlanContext(np.radians(45.0), 1.62, np.radians(2.0), np.radians(2.0), 0.05, 0.1)
POS, GOAL = np.zeros(3), np.array([20.0, 0.0])


def _planners(*sets: str) -> GoalAwarePlanners:
    return GoalAwarePlanners(load_scenario("flat-rocky", ["planner.pyramid_levels=[100,200,400]", *sets]), CTX)


def _near_only(radius: float, height=flat_ground) -> PointCloud:
    """Flat ground seen only within ``radius`` of the rover: the ring beyond is unknown."""
    c = terrain_cloud(height, 120_000, radius=radius, seed=3)
    return c


def test_an_unknown_ring_gets_the_longest_safe_hop_short_of_it() -> None:
    cloud = _near_only(1.95)
    plain = plan_with_recovery(_planners("mission.recovery=false"), cloud, POS, GOAL, None)
    assert plain.plan.status == NO_SAFE_TARGET and plain.recovery is None  # off: the paper's end
    mp = plan_with_recovery(_planners("mission.recovery=true"), cloud, POS, GOAL, None)
    assert mp.plan.status == OK and mp.recovery and "no safe target in 2-7 m" in mp.recovery
    assert 1.5 <= mp.plan.distance_m < 2.0 and abs(mp.plan.deviation_deg) < 30  # long, toward the goal
    assert mp.plan.planner == "normal"  # the same planner, so the comparison still isolates the criterion


def test_no_safe_ground_anywhere_still_ends_the_mission() -> None:
    cloud = _near_only(1.95, rock(1.7, 0.0, 3.0))  # a rock under the whole seen disc
    mp = plan_with_recovery(_planners("mission.recovery=true"), cloud, POS, GOAL, None)
    assert mp.plan.status == NO_SAFE_TARGET and mp.recovery is None and mp.plan.reason


def test_a_ring_with_a_target_is_not_a_recovery() -> None:
    cloud = terrain_cloud(flat_ground, 150_000, radius=9.0, seed=4)
    mp = plan_with_recovery(_planners("mission.recovery=true"), cloud, POS, GOAL, None)
    assert mp.plan.status == OK and mp.recovery is None and mp.plan.distance_m >= 2.0


def test_near_the_goal_the_annulus_spans_the_goal_disk() -> None:
    """flat-rocky's goal disk has r = 2 m: from 2.5 m away, 'disk' searches 1.5-3.5 m (no shorter than
    short_hop_min_m), 'cut' the 0.5 m ring 2.0-2.5 m it had before; far from the goal both keep d_min..d_max."""
    goal = np.array([20.0, 0.0])
    disk, cut = _planners(), _planners("mission.goal_approach=cut")
    assert disk.annulus(np.array([17.5, 0.0, 0.0]), goal) == (1.5, 3.5)
    assert cut.annulus(np.array([17.5, 0.0, 0.0]), goal) == (2.0, 2.5)
    assert disk.annulus(np.array([15.0, 0.0, 0.0]), goal) == (2.0, 6.0)  # from d_min to dist + r/2
    assert disk.annulus(np.zeros(3), goal) == cut.annulus(np.zeros(3), goal) == (2.0, 7.0)
    cloud = terrain_cloud(flat_ground, 150_000, center=(17.5, 0.0), radius=6.0, seed=5)
    mp = plan_with_recovery(disk, cloud, np.array([17.5, 0.0, 0.0]), goal, None)
    assert mp.plan.status == OK and np.hypot(*(mp.plan.target[:2] - goal)) <= 1.0  # the disk's inner half
