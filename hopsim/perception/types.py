"""What a perception stage returns to the mission loop (oracle and vision alike)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hopsim.perception.cloud import PointCloud
from hopsim.status import PerceptionStatus


@dataclass
class PerceptionResult:
    """A metric, gravity-aligned cloud in the world frame, anchored on the launch-position estimate.

    ``landing_estimate`` is the rover's odometry for where this flight ended (e.g. from the
    parabola fit, or None when the stage cannot tell); ``metrics`` go into the hop's record.
    """

    status: PerceptionStatus
    cloud: PointCloud
    landing_estimate: np.ndarray | None = None  # (3,) m, world
    reason: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)
    timing_s: dict[str, float] = field(default_factory=dict)
