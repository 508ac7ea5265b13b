"""The one vocabulary of outcome words: hop outcomes, mission statuses, batch infra statuses, perception modes,
the statuses of a plan and of a perception result, the built-in planners' names and the batch executors.

Every other module imports these names; ``tests/test_status_vocabulary.py`` fails on a status word
spelled as a string literal anywhere else in ``hopsim/``. It sits below every stage (it imports
nothing from hopsim), so sim, mission, batch and report can all read it.
"""

from __future__ import annotations

from typing import Literal

# ---- hop outcomes (hopsim.sim.outcomes.classify picks one per hop) -------------------------------
LANDED = "landed"
COLLISION = "collision"  # struck a rock face faster than physics.rock_impact_speed_mps, in flight or bouncing
TIPPED = "tipped"  # body tilt at rest > rover.max_tip_deg
UNSAFE_LANDING = "unsafe_landing"  # resting surface slope > max_slope_deg (α): bare ground, or the rock top
STUCK = "stuck"  # the launch failed (the IMU saw the push deliver under half the speed)
OUT_OF_BOUNDS = "out_of_bounds"  # left the terrain square
PHYSICS_ERROR = "physics_error"  # NaN / MuJoCo instability warnings
TIME_LIMIT = "time_limit"  # not at rest within physics.hop_time_limit_s

HopOutcome = Literal["landed", "collision", "tipped", "unsafe_landing", "out_of_bounds", "physics_error",
                     "time_limit", "stuck"]
HOP_OUTCOMES: tuple[str, ...] = HopOutcome.__args__  # type: ignore[attr-defined]

# ---- stage statuses: a plan (a target, or none) and a perception result (a map, or none) ----------
OK = "ok"  # a plan with a target; a perception result with a map
FAILED = "failed"  # a perception result without a map (its reason says why)
PlanStatus = Literal["ok", "no_safe_target"]
PerceptionStatus = Literal["ok", "failed"]

# ---- mission statuses (the record's ``status``) ---------------------------------------------------
REACHED_GOAL = "reached_goal"
SUCCESS = REACHED_GOAL  # the one status that counts as a success
NO_SAFE_TARGET = "no_safe_target"  # also a plan's status and the outcome of the hop that never flew
MAX_HOPS = "max_hops"
PERCEPTION_FAILED = "perception_failed"

MissionStatus = Literal[
    "reached_goal", "collision", "unsafe_landing", "tipped", "no_safe_target", "max_hops",
    "perception_failed", "out_of_bounds", "physics_error", "time_limit", "stuck",
]
MISSION_STATUSES: tuple[str, ...] = MissionStatus.__args__  # type: ignore[attr-defined]

# Hop outcomes that end the mission, and the status they end it with. ``time_limit``: the rover
# never settled within physics.hop_time_limit_s (its own status, not a physics error). ``stuck``:
# a launch failed and its retries were spent (never ``perception_failed``).
FATAL_HOP_OUTCOMES: dict[str, str] = {o: o for o in (COLLISION, TIPPED, UNSAFE_LANDING, OUT_OF_BOUNDS,
                                                       PHYSICS_ERROR, TIME_LIMIT, STUCK)}

# The outcome word a hop record may carry: a physical outcome, or no_safe_target for the hop not flown.
HopRecordOutcome = Literal["landed", "collision", "tipped", "unsafe_landing", "out_of_bounds", "physics_error",
                           "time_limit", "stuck", "no_safe_target"]

UnflownHopOutcome = Literal["no_safe_target"]  # the outcome of the one kind of hop that never flies

# ---- batch infrastructure statuses (a mission that produced no record of its own) ----------------
CRASHED = "crashed"  # the mission raised, or its process died
TIMEOUT = "timeout"  # the mission ran past the batch's wall-time limit and was killed
InfraStatus = Literal["crashed", "timeout"]
INFRA_STATUSES: tuple[str, ...] = InfraStatus.__args__  # type: ignore[attr-defined]

RecordStatus = MissionStatus | InfraStatus  # what a stored record's status may be
STATUS_ORDER: tuple[str, ...] = (*MISSION_STATUSES, *INFRA_STATUSES)  # canonical order of tables and plots

# ---- perception modes -----------------------------------------------------------------------------
ORACLE = "oracle"
VISION = "vision"
PerceptionMode = Literal["oracle", "vision"]
PERCEPTION_MODES: tuple[str, ...] = PerceptionMode.__args__  # type: ignore[attr-defined]

# ---- built-in planners (their registered names; a user planner keeps its own) ----------------------
NORMAL_PLANNER = "normal"  # the paper's normal-based flat mask
PROTRUSION_PLANNER = "protrusion"  # the RANSAC ground plane and protrusion threshold baseline
BLIND_PLANNER = "blind"  # the bootstrap hop toward the goal, without a map
BUILTIN_PLANNERS: tuple[str, ...] = (NORMAL_PLANNER, PROTRUSION_PLANNER, BLIND_PLANNER)

# ---- batch executors ------------------------------------------------------------------------------
LOCAL_EXECUTOR = "local"  # one process per mission on this machine
RAY_EXECUTOR = "ray"  # missions as Ray tasks (hopsim[ray])
EXECUTORS: tuple[str, ...] = (LOCAL_EXECUTOR, RAY_EXECUTOR)
