"""numpy's SIMD dispatch pinned below AVX-512 in every hopsim process, before numpy is imported.

numpy sends float64 ``sin``, ``cos``, ``tan``, ``arctan2``, ``arccos``, ``power``, ``exp``, ``log`` and
others to its AVX-512 (SVML) kernels on a processor that has them, and those round differently in the
last bit from the AVX2 and baseline kernels (libm's results) that every other machine runs. A mission
is chaotic, so a last bit moves a rest by centimetres and then the rest of the mission
(docs/determinism.md). Disabling numpy's dispatch targets above X86_V3 makes an AVX-512 machine run
the AVX2 kernels, whose float64 results equal the baseline's (tests/test_machine_independence.py
flies a mission with X86_V3 disabled too, for the same bits). On a processor without AVX-512 the pin
changes nothing. The cost is numpy's AVX-512 speed-up of those functions, a few per cent of a hop at
most (they are a small share of it).

numpy reads ``NPY_DISABLE_CPU_FEATURES`` once, when it is first imported; ``hopsim/__init__.py`` calls
:func:`pin_numpy_dispatch` first thing, so the CLI, batch workers (they inherit the environment) and the
tests (``tests/conftest.py`` imports hopsim first) are pinned. A program that imported numpy before
hopsim runs numpy's own choice; every record's ``machine.numpy_simd`` says what ran, and
``machine.numpy_dispatch_pinned`` whether the pin took effect.

This module must not import numpy.
"""

from __future__ import annotations

import os
import sys

ENV = "NPY_DISABLE_CPU_FEATURES"
# numpy >= 2.4's dispatch targets above X86_V3 (AVX2, FMA3): X86_V4 is AVX-512 F/CD/VL/BW/DQ, then
# Ice Lake's and Sapphire Rapids' extensions. tests/test_dispatch.py fails if a numpy adds another.
AVX512_TARGETS = ("X86_V4", "AVX512_ICL", "AVX512_SPR")
# The variable as the user set it, before the pin (what the record's ``machine.env`` reports).
USER_VALUE: str | None = os.environ.get(ENV)


def pinned_value(user_value: str | None) -> str:
    """``user_value`` (comma or space separated, possibly empty) with every AVX-512 target added."""
    names = (user_value or "").replace(",", " ").split()
    return " ".join([*names, *(t for t in AVX512_TARGETS if t not in names)])


def pin_numpy_dispatch() -> bool:
    """Disable numpy's AVX-512 dispatch targets for this process and its children; False when too late
    (numpy already imported: its dispatch is fixed for the process)."""
    if "numpy" in sys.modules:
        return False
    os.environ[ENV] = pinned_value(USER_VALUE)
    return True


PINNED = pin_numpy_dispatch()
