"""Planner lookup: built-in, installed entry points, or ``module:Class`` (docs/planners.md).

Above ``hopsim.planning.planners`` (it imports them to fill the registry), so the registry in
``hopsim.planning.base`` fills from below and nothing imports in a circle.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

import numpy as np

import hopsim.planning.planners  # noqa: F401  (registers the built-in planners)
from hopsim.errors import UserError
from hopsim.perception.cloud import PointCloud
from hopsim.physics.launch_geometry import LaunchAttitude
from hopsim.planning.base import PLANNERS, PlanContext, Planner, PlanResult
from hopsim.planning.config import PlannerConfig

ENTRY_POINT_GROUP = "hopsim.planners"


def _entry_points() -> dict[str, Any]:
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def planner_names() -> list[str]:
    """Built-in planners and those installed packages declare in the ``hopsim.planners`` entry points."""
    return sorted(set(PLANNERS.names()) | set(_entry_points()))


def planner_factory(name: str) -> Any:
    """The planner class for ``name``: built in, an installed ``hopsim.planners`` entry point, or
    ``module:Class`` (importable in every worker: installed, or on PYTHONPATH). See docs/planners.md.
    A name that is none of these is a one-line UserError listing the valid names."""
    if name in PLANNERS:
        return PLANNERS.get(name)
    if ":" in name:
        module, _, attr = name.partition(":")
        try:
            obj = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise UserError(f"planner {name!r}: cannot import {attr!r} from {module!r} ({exc})") from None
        return _checked(obj, name)
    ep = _entry_points().get(name)
    if ep is None:
        raise UserError(f"unknown planner {name!r}; valid: {', '.join(planner_names())}, or module:Class")
    try:
        obj = ep.load()
    except (ImportError, AttributeError) as exc:
        raise UserError(f"planner {name!r}: its entry point {ep.value!r} does not load ({exc})") from None
    return _checked(obj, name)


def _checked(obj: Any, name: str) -> Any:
    if not (callable(obj) and callable(getattr(obj, "plan", None)) and hasattr(obj, "needs_cloud")):
        raise UserError(f"planner {name!r}: {obj!r} is no planner class (it needs needs_cloud and plan(); "
                        "see docs/planners.md)")
    return obj


@dataclass(frozen=True)
class NamedPlanner:
    """A planner and the name it was made by: the one identity its plans carry (``PlanResult.planner``)."""

    name: str
    impl: Planner

    @property
    def needs_cloud(self) -> bool:
        return bool(self.impl.needs_cloud)

    def plan(self, cloud: PointCloud, position: np.ndarray, goal: np.ndarray,
             attitude: LaunchAttitude | None = None, **kwargs: Any) -> PlanResult:
        result = self.impl.plan(cloud, position, goal, attitude, **kwargs)
        result.planner = self.name
        return result


def make_planner(cfg: PlannerConfig, ctx: PlanContext) -> NamedPlanner:
    """Build the planner named by ``cfg.name`` (:func:`planner_factory`); its plans carry that name."""
    return NamedPlanner(cfg.name, planner_factory(cfg.name)(cfg, ctx))
