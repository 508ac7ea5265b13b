"""Same seed, same bits on any machine (issue 28): one oracle mission flown in subprocesses under other
OpenBLAS kernels, other BLAS thread counts and numpy's SIMD dispatch limited gives the same
``record.json`` to the last bit (timings and the machine facts aside).

Before hopsim.numerics, ``OPENBLAS_CORETYPE=Prescott`` moved the first, blind hop's rest by 0.6 m.
Every variant builds its own terrain, world, calibration and bounce caches (``HOPSIM_CACHE``), so
those are recomputed under the variant's kernels too. The kernels named run on any x86-64 processor
(Prescott: SSE3, Nehalem: SSE4.2); X86_V3 (AVX2) is switched off only where the processor has it.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest
from legacy_reference import strip_keys  # tests/ is on the path

from hopsim.machine import machine_facts

ROOT = Path(__file__).resolve().parents[1]
MISSION = ["valley-plateau", "--seed", "1004", "--set", "max_hops=3", "--no-artifacts"]  # the mission
VOLATILE = {"wall_time_s", "timing_s", "machine"}  # what may differ between two runs of the same mission


def _variants() -> dict[str, dict[str, str]]:
    out = {"default": {}, "openblas-prescott": {"OPENBLAS_CORETYPE": "Prescott"},
           "openblas-nehalem-2-threads": {"OPENBLAS_CORETYPE": "Nehalem", "OPENBLAS_NUM_THREADS": "2"}}
    if "X86_V3" in machine_facts()["numpy_simd"]:
        out["numpy-without-avx2"] = {"NPY_DISABLE_CPU_FEATURES": "X86_V3"}
    return out


def _strip(x: Any) -> Any:
    return strip_keys(x, VOLATILE)


def _fly(name: str, env_extra: dict[str, str], tmp: Path, mission: list[str] = MISSION) -> dict[str, Any]:
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")}
    env.update(env_extra, HOPSIM_CACHE=str(tmp / name / "cache"), HOPSIM_WORLD_CACHE_MB="0")
    out = tmp / name / "run"
    proc = subprocess.run([sys.executable, "-m", "hopsim.cli", "run", *mission, "--out", str(out)], env=env,
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{name}: exit {proc.returncode}: {proc.stderr[-2000:]}"
    return json.loads((out / "record.json").read_text())


@pytest.mark.slow
@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="the kernels named are x86-64 ones")
def test_oracle_mission_bits_do_not_depend_on_blas_kernels_or_simd(tmp_path: Path) -> None:
    variants = _variants()
    with ThreadPoolExecutor(max_workers=2) as pool:
        records = dict(zip(variants, pool.map(lambda kv: _fly(kv[0], kv[1], tmp_path), variants.items()),
                           strict=True))
    base = records["default"]
    assert base["n_hops"] == 3 and all("rest_true" in h for h in base["hops"])
    for name, rec in records.items():
        recorded = rec["machine"]["env"]
        assert all(recorded.get(k) == v for k, v in variants[name].items()), f"{name}: {recorded} lacks its settings"
        assert _strip(rec) == _strip(base), f"{name}: the record differs from the default kernels' record"
    cores = {name: [b["core_type"] for b in rec["machine"]["blas"]] for name, rec in records.items()}
    assert cores["openblas-prescott"] != cores["default"], f"the variant did not change the BLAS kernel: {cores}"


@pytest.mark.slow
@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="the kernels named are x86-64 ones")
def test_vision_mission_bits_do_not_depend_on_the_blas_kernel(tmp_path: Path) -> None:
    """The camera pipeline too: SfM (COLMAP, single-threaded by default, with its own OpenBLAS, which
    the variable switches as well), dense, parabola scale, ICP and the map checks."""
    mission = ["valley-plateau", "--perception", "vision", "--seed", "1", "--set", "max_hops=2", "--no-artifacts"]
    variants = {"default": {}, "openblas-prescott": {"OPENBLAS_CORETYPE": "Prescott"}}
    with ThreadPoolExecutor(max_workers=2) as pool:
        base, other = pool.map(lambda kv: _fly(kv[0], kv[1], tmp_path, mission), variants.items())
    assert base["n_hops"] == 2 and base["hops"][1]["perception"].get("status", "ok") == "ok"
    assert _strip(other) == _strip(base), "the vision record differs under another BLAS kernel"
