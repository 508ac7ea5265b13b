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
    parabola fit, or None when the stage cannot tell). The typed fields below are what the mission
    reads back into the rover's belief; ``metrics`` are numbers for the hop's record only.
    """

    status: PerceptionStatus
    cloud: PointCloud
    landing_estimate: np.ndarray | None = None  # (3,) m, world
    reason: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)
    timing_s: dict[str, float] = field(default_factory=dict)
    # The launch point the cloud is anchored on after ICP (None: the launch estimate handed in, as is).
    launch_corrected: np.ndarray | None = None  # (3,) m, world
    launch_before_icp: np.ndarray | None = None  # (3,) m: the launch estimate handed in
    landing_before_icp: np.ndarray | None = None  # (3,) m: the landing odometry before ICP moved it
    icp_applied: bool = False  # ICP against the previous map moved this one
    icp_yaw_rad: float = 0.0  # the yaw ICP turned the map by about the launch point (0 unless applied)
