"""numpy's SIMD dispatch pinned below AVX-512 (hopsim/dispatch.py): every target above AVX2 that this
numpy can dispatch to is disabled, in the test process and in any process that imports hopsim first,
the user's own setting is kept, and the record says whether the pin took effect."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys

import pytest

from hopsim import dispatch
from hopsim.machine import machine_facts

X86 = platform.machine() in ("x86_64", "AMD64")
PROBE = ("import json, numpy; from hopsim.machine import machine_facts as m; "
         "print(json.dumps([m()['numpy_simd'], m()['env'], m()['numpy_dispatch_pinned']]))")


def _python(code: str, **env: str | None) -> list:
    full = {k: v for k, v in os.environ.items() if k != dispatch.ENV}
    full.update({k: v for k, v in env.items() if v is not None})
    proc = subprocess.run([sys.executable, "-W", "error::ImportWarning", "-c", code], env=full,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_the_pinned_value_keeps_the_users_names_and_adds_each_avx512_target_once() -> None:
    assert dispatch.pinned_value(None) == "X86_V4 AVX512_ICL AVX512_SPR"
    assert dispatch.pinned_value("X86_V3") == "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"
    assert dispatch.pinned_value("AVX512_ICL,X86_V3") == "AVX512_ICL X86_V3 X86_V4 AVX512_SPR"


@pytest.mark.skipif(not X86, reason="numpy's AVX-512 targets are x86-64 ones")
def test_every_dispatch_target_above_avx2_of_this_numpy_is_pinned() -> None:
    """Fails on a numpy that adds a target hopsim does not disable (then AVX512_TARGETS needs it)."""
    import numpy as np

    targets = set(np._core._multiarray_umath.__cpu_dispatch__) - {"X86_V3"}
    assert targets <= set(dispatch.AVX512_TARGETS), sorted(targets - set(dispatch.AVX512_TARGETS))


def test_this_test_process_is_pinned() -> None:
    """tests/conftest.py imports hopsim before anything imports numpy."""
    assert dispatch.PINNED and machine_facts()["numpy_dispatch_pinned"]
    assert not set(machine_facts()["numpy_simd"]) & set(dispatch.AVX512_TARGETS)


@pytest.mark.skipif(not X86, reason="numpy's AVX-512 targets are x86-64 ones")
def test_a_process_importing_hopsim_first_is_pinned_and_records_the_users_setting() -> None:
    simd, env, pinned = _python("import hopsim; " + PROBE)  # -W error: numpy knows every name given
    assert pinned and not set(simd) & set(dispatch.AVX512_TARGETS) and dispatch.ENV not in env
    simd, env, pinned = _python("import hopsim; " + PROBE, NPY_DISABLE_CPU_FEATURES="X86_V3")
    assert pinned and simd == [] and env[dispatch.ENV] == "X86_V3"


def test_a_process_that_imported_numpy_first_says_the_pin_did_not_take_effect() -> None:
    _, env, pinned = _python("import numpy; import hopsim; " + PROBE)
    assert pinned is False and dispatch.ENV not in env
