"""Every renderer is closed explicitly: a short mission with OSMesa exits without a traceback."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_osmesa_mission_ends_cleanly(tmp_path: Path) -> None:
    env = {**os.environ, "MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa", "PYTHONPATH": str(ROOT)}
    res = subprocess.run(
        [sys.executable, "-m", "hopsim.cli", "run", "flat-rocky", "--set", "max_hops=1",
         "--set", "terrain.texture_px=512", "--set", "terrain.resolution=129", "--no-artifacts",
         "--out", str(tmp_path / "m")],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr and "Exception ignored" not in res.stderr, res.stderr
    assert (tmp_path / "m" / "record.json").is_file()
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
