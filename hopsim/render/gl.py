"""Choose the off-screen OpenGL backend before MuJoCo is imported: EGL first, OSMesa as fallback.

MuJoCo reads ``MUJOCO_GL`` once, at import, and PyOpenGL fixes its platform at the same time, so a
backend cannot be swapped inside a process. We therefore probe each candidate in a short child
process and export the first that renders. A user's explicit ``MUJOCO_GL`` is respected.
"""

from __future__ import annotations

import os
import subprocess
import sys

from hopsim.errors import UserError

CANDIDATES = ("egl", "osmesa")
_PROBE = (
    "import mujoco\n"
    "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom type=\"sphere\" size=\"1\"/></worldbody></mujoco>')\n"
    "r = mujoco.Renderer(m, 8, 8); d = mujoco.MjData(m); mujoco.mj_forward(m, d); r.update_scene(d); r.render()\n"
    "r.close()\n"
)


def _probe(backend: str) -> bool:
    env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
    try:
        res = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return res.returncode == 0


def select_gl_backend() -> str:
    """Set MUJOCO_GL (and PYOPENGL_PLATFORM) to a working backend and return its name."""
    if "mujoco" in sys.modules and "MUJOCO_GL" not in os.environ:
        # Too late to choose; MuJoCo picked its own default. Rendering may still work (e.g. tests set it).
        return "default"
    chosen = os.environ.get("MUJOCO_GL")
    if chosen:
        if chosen in CANDIDATES:
            os.environ.setdefault("PYOPENGL_PLATFORM", chosen)
        return chosen
    for backend in CANDIDATES:
        if _probe(backend):
            os.environ["MUJOCO_GL"] = backend
            os.environ["PYOPENGL_PLATFORM"] = backend
            return backend
    raise UserError(
        "no off-screen OpenGL backend works (tried EGL and OSMesa); install libegl1 and libgl1-mesa-dri "
        "(or libosmesa6), e.g. `apt-get install -y libegl1 libgl1-mesa-dri libosmesa6`, or set MUJOCO_GL"
    )
