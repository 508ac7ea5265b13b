"""The machine facts that can change a mission's bits, recorded with every result.

hopsim's simulated mission is computed so that its bits do not depend on the BLAS kernel
(:mod:`hopsim.numerics`, issue 28) or on numpy's SIMD dispatch (:mod:`hopsim.dispatch` pins it below
AVX-512). What can still move them: numpy's own dispatch where a program imported numpy before hopsim
(``numpy_dispatch_pinned`` false), another glibc libm, other builds of numpy or MuJoCo, and, for vision
missions, COLMAP's own statically linked OpenBLAS and thread count. Each
record carries these facts so that a comparison can say when it pairs results of differing machines.
"""

from __future__ import annotations

import os
import platform
from functools import lru_cache
from typing import Any

import numpy as np

from hopsim import dispatch

# Environment variables that select kernels or thread counts of the libraries a mission uses.
BIT_ENV = ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS", "OPENBLAS_L2_SIZE", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
           "MKL_CBWR", "NPY_DISABLE_CPU_FEATURES", "NPY_ENABLE_CPU_FEATURES", "OPENCV_CPU_DISABLE")
# The facts two results must share to be comparable bit for bit (``cpu_model`` and ``n_cpus`` are
# information: the same kernels run on many models).
BIT_FACTS = ("arch", "numpy_simd", "blas", "libc", "numpy", "mujoco", "env")


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _cpu_avx512() -> bool | None:
    """Whether the processor has AVX-512 (``avx512f`` in /proc/cpuinfo; None where that is unreadable)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("flags"):
                    return "avx512f" in line.split()
    except OSError:
        pass
    return None


def _numpy_simd() -> list[str]:
    """numpy's dispatch targets this process runs (after ``NPY_DISABLE_CPU_FEATURES``), e.g. ['X86_V3']."""
    core = getattr(np, "_core", None) or np.core  # numpy 2 / 1
    umath = core._multiarray_umath
    features = getattr(umath, "__cpu_features__", {})
    return [f for f in getattr(umath, "__cpu_dispatch__", []) if features.get(f)]


def _blas() -> list[dict[str, Any]]:
    """Each BLAS loaded in this process: library, version, kernel family (core type), threads."""
    from threadpoolctl import threadpool_info

    out = []
    for info in threadpool_info():
        if info.get("user_api") != "blas":
            continue
        out.append({"library": info.get("internal_api"), "version": info.get("version"),
                    "core_type": info.get("architecture"), "threads": info.get("num_threads"),
                    "file": os.path.basename(str(info.get("filepath", "")))})
    return sorted(out, key=lambda d: d["file"])


def _user_env() -> dict[str, str]:
    """The kernel-selecting variables as the user set them (hopsim's own pin of numpy's dispatch is
    ``numpy_dispatch_pinned``; its effect is in ``numpy_simd``)."""
    env = {k: os.environ[k] for k in BIT_ENV if k in os.environ}
    if dispatch.PINNED:
        env.pop(dispatch.ENV, None)
        if dispatch.USER_VALUE is not None:
            env[dispatch.ENV] = dispatch.USER_VALUE
    return env


@lru_cache(maxsize=1)
def machine_facts() -> dict[str, Any]:
    """The facts of this process's machine and libraries (see the module doc); JSON types only."""
    import mujoco
    import scipy.linalg  # noqa: F401  # loads scipy's own OpenBLAS, so it is listed with numpy's

    libc, libc_version = platform.libc_ver()
    return {
        "cpu_model": _cpu_model(),
        "arch": platform.machine(),
        "n_cpus": os.cpu_count(),
        "cpu_avx512": _cpu_avx512(),  # information: numpy's dispatch is pinned below it (hopsim.dispatch)
        "numpy_simd": _numpy_simd(),
        "blas": _blas(),
        "libc": f"{libc} {libc_version}".strip(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "numpy_dispatch_pinned": dispatch.PINNED,
        "env": _user_env(),
    }


def machine_differences(a: dict[str, Any] | None, b: dict[str, Any] | None) -> list[str]:
    """The bit-relevant facts in which two records' machines differ (``unknown`` where one lacks them)."""
    if not a or not b:
        return [] if a == b else ["machine (not recorded for one side)"]
    return [k for k in BIT_FACTS if a.get(k) != b.get(k)]
