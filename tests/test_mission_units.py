"""Mission-level pieces that need no simulation: noise streams, goal-aware planning, outcomes."""

from __future__ import annotations

import numpy as np
import pytest

from hopsim.config import load_scenario
from hopsim.mission.loop import GoalAwarePlanners
from hopsim.mission.noise import NoiseStreams
from hopsim.mission.outcomes import MISSION_STATUSES, status_for_hop_outcome
from hopsim.planning.base import plan_context
from hopsim.sim.outcomes import ALL_OUTCOMES
from hopsim.testing.clouds import flat_ground, terrain_cloud


def test_noise_streams_are_reproducible_and_independent() -> None:
    cfg = load_scenario("flat-rocky")
    a = NoiseStreams(5, cfg.noise).draw()
    s1, s2 = NoiseStreams(5, cfg.noise), NoiseStreams(5, cfg.noise)
    seq1 = [s1.draw() for _ in range(4)]
    s2.camera_rng().normal(size=100)  # consuming another stream must not shift the hop noise
    s2.imu_rng().normal(size=7)
    s2.draw_retry()  # nor does a retry after a failed launch
    seq2 = [s2.draw() for _ in range(4)]
    for x, y in zip(seq1, seq2, strict=True):
        assert x.speed_error_mps == y.speed_error_mps
        assert x.elevation_error_rad == y.elevation_error_rad and x.azimuth_error_rad == y.azimuth_error_rad
        assert np.array_equal(x.position_error_m, y.position_error_m)
    assert seq1[0].speed_error_mps == a.speed_error_mps
    assert NoiseStreams(6, cfg.noise).draw().speed_error_mps != a.speed_error_mps


# every hop outcome and the mission status it ends the mission with (None: the mission goes on); a
# fatal one ends it with the status of the same name
FATAL = ("collision", "tipped", "unsafe_landing", "out_of_bounds", "physics_error", "time_limit", "stuck")
EXPECTED_STATUS = {"landed": None} | {outcome: outcome for outcome in FATAL}


def test_every_fatal_hop_outcome_maps_to_its_mission_status() -> None:
    assert set(EXPECTED_STATUS) == set(ALL_OUTCOMES)  # a new hop outcome needs its expected status here
    for outcome, expected in EXPECTED_STATUS.items():
        assert status_for_hop_outcome(outcome) == expected, outcome
        assert expected is None or expected in MISSION_STATUSES


@pytest.mark.parametrize("goal_distance", [3.0, 5.0])
def test_a_near_goal_is_not_overshot(goal_distance: float) -> None:
    cfg = load_scenario("flat-rocky", ["planner.name=normal"])
    planners = GoalAwarePlanners(cfg, plan_context(cfg))
    cloud = terrain_cloud(flat_ground, 200_000, radius=10.0, seed=0)
    position, goal = np.zeros(3), np.array([goal_distance, 0.0])
    far = planners.base.plan(cloud, position, goal)
    near = planners.for_goal(position, goal).plan(cloud, position, goal)
    assert far.status == near.status == "ok"
    assert np.linalg.norm(far.target[:2]) > goal_distance + 1.0  # the plain planner hops past the goal
    assert np.linalg.norm(near.target[:2] - goal) < cfg.goal.radius_m
