"""perceive_vision end to end on a reduced rendered flight; failures are reported, not raised."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hopsim.perception.config import PerceptionConfig, VisionConfig
from hopsim.perception.metrics import vision_metrics
from hopsim.perception.vision import perceive_vision
from hopsim.render.frames import Frame, FrameSet
from hopsim.testing.vision_scenes import FlightSpec, make_terrain, render_flight

G = 1.62


@pytest.fixture(scope="module")
def flight():
    terrain = make_terrain(seed=0)
    spec = FlightSpec(width=320, height=240, speed_mps=2.6, heading_rad=0.2, frame_interval_s=0.18)
    frames, p0, _ = render_flight(terrain, spec, seed=0)  # conftest has checked for a GL backend
    return terrain, spec, frames, p0


def test_end_to_end_reduced_flight(flight, tmp_path: Path) -> None:
    terrain, spec, frames, p0 = flight
    cfg = PerceptionConfig(mode="vision", vision=VisionConfig(dense={"width": 160}, sfm={"sift_first_octave": -1}))
    res = perceive_vision(frames, p0, spec.heading_rad, cfg, G, tmp_path)
    assert res.status == "ok", res.reason
    assert (tmp_path / "cloud.ply").exists() and (tmp_path / "sparse" / "0" / "cameras.bin").exists()
    m = vision_metrics(res, frames, tmp_path, terrain.height, ground_normal=terrain.normal, true_launch=p0)
    assert m["num_registered"] >= 0.8 * len(frames.frames)
    assert m["scale_error_pct"] < 1.0
    assert m["gravity_error_deg"] < 1.0
    assert m["dense_median_m_near"] < 0.05
    assert res.landing_estimate is not None and res.landing_estimate[2] < p0[2] + 1.0
    assert {"sfm", "dense_depth_maps", "total"} <= set(res.timing_s)


def test_featureless_frames_fail_without_raising(tmp_path: Path) -> None:
    from hopsim.render.frames import PinholeIntrinsics

    intr = PinholeIntrinsics.from_fovy(160, 120, 100.0)
    blank = [Frame(i, 0.15 * i, np.full((120, 160, 3), 90, np.uint8), np.eye(4)) for i in range(8)]
    res = perceive_vision(FrameSet(intr, blank), np.zeros(3), 0.0, PerceptionConfig(mode="vision"), G, tmp_path)
    assert res.status == "failed"
    assert res.reason
    assert len(res.cloud) == 0
    # Both retries ran: the cheap one (mapping only, on the first try's matches), then the full one.
    assert res.metrics["retried"] and res.metrics["retry"] == "full" and res.metrics["remap_reason"]
