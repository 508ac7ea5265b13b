"""Test set-up: pick the off-screen GL backend before anything imports MuJoCo; single-threaded libs.

The GL backend is required, not optional: when neither EGL nor OSMesa renders, select_gl_backend
raises a UserError naming the packages to install and the session stops (tests/probes.py).
"""

import os

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")

from hopsim.render.gl import select_gl_backend

select_gl_backend()


@pytest.fixture(scope="module")
def isolated_cache(tmp_path_factory: pytest.TempPathFactory):
    """A fresh HOPSIM_CACHE for one test module (terrain and launch-calibration caches)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("HOPSIM_CACHE", str(tmp_path_factory.mktemp("hopsim_cache")))
        yield
