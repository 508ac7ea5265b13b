"""Test set-up: pick the off-screen GL backend before anything imports MuJoCo; single-threaded libs."""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

from hopsim.render.gl import select_gl_backend

select_gl_backend()
