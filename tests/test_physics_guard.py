"""Part of issue 12: MuJoCo writes no log file, a blow-up is physics_error, calibrations are physical."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hopsim.errors import UserError


def test_mujoco_warning_goes_to_logging_not_a_file(tmp_path: Path) -> None:
    code = (
        "import mujoco, hopsim.sim.world\n"
        "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><freejoint/><geom size=\".1\"/>"
        "</body></worldbody></mujoco>')\n"
        "d = mujoco.MjData(m); d.qvel[0] = float('nan')\n"
        "for _ in range(5): mujoco.mj_step(m, d)\n"
        "assert d.warning[mujoco.mjtWarning.mjWARN_BADQVEL].number >= 1\n"
    )
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, env=env,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    assert "WARNING" not in res.stdout + res.stderr
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.usefixtures("isolated_cache")
def test_blow_up_is_physics_error_at_first_check() -> None:
    from hopsim.render.config import CameraConfig
    from hopsim.robot.config import RoverConfig
    from hopsim.sim.config import PhysicsConfig
    from hopsim.sim.hop import execute_hop, place_rover
    from hopsim.sim.world import build_world
    from hopsim.testing.worlds import plane_terrain

    world = build_world(plane_terrain(size_m=30.0, n=121), RoverConfig(), CameraConfig(), PhysicsConfig(), 1.62)
    place_rover(world, 0.0, 0.0, 0.0)

    def blow_up(i: int, t: float) -> None:
        if i == 1:  # in flight: MuJoCo sees a NaN velocity on the next step, warns and resets mjData
            world.data.qvel[:] = float("nan")

    res = execute_hop(world, 3.0, frame_interval_s=0.15, on_frame=blow_up, max_slope_deg=20.0)
    assert res.outcome == "physics_error"
    assert res.trajectory[-1, 0] < 0.5  # stopped at the blow-up (0.15 s), not after a reset-and-fly


def test_non_physical_calibration_is_an_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from hopsim.robot.config import RoverConfig
    from hopsim.sim import calibration as cal_mod
    from hopsim.sim.config import PhysicsConfig

    monkeypatch.setenv("HOPSIM_CACHE", str(tmp_path))
    n = cal_mod.N_POINTS
    bogus = cal_mod.Calibration(np.linspace(0.01, 0.05, n), np.linspace(1.0, 33578.0, n), np.full(n, 45.0),
                                np.zeros(n), np.zeros(n), np.zeros(n))
    monkeypatch.setattr(cal_mod, "measure_calibration", lambda *a: bogus)
    with pytest.raises(UserError, match=r"gravity_mps2 .*not physical .*top speed 3.358e"):
        cal_mod.get_calibration(RoverConfig(), PhysicsConfig(), 0.2)
    assert not list(tmp_path.glob("launch_calibration_*"))  # never cached
