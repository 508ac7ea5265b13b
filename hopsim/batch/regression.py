"""The success-rate regression batch: its definition file, running it, and deriving thresholds.

Shared by tests/regression/test_success_rates.py and benchmarks/set_thresholds.py, so the suite
checks exactly the batch the thresholds were measured on.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import yaml

from hopsim.batch.compare import ALL, Comparison

DEFAULT_FILE = Path(__file__).resolve().parents[2] / "tests" / "regression" / "thresholds.yaml"
THRESHOLD_STEP = 0.05  # thresholds are floored to this grid, so noise in the last digit never matters


def load_definition(path: Path = DEFAULT_FILE) -> dict[str, Any]:
    return yaml.safe_load(Path(path).read_text())


def run_definition(definition: dict[str, Any], out: Path, *, workers: int | None = None,
                   progress: bool = False) -> Path:
    """Run (or resume) the regression batch into ``out``; returns the run directory."""
    from hopsim.batch.runner import run_batch

    b = definition["batch"]
    workers = workers or int(os.environ.get("HOPSIM_REGRESSION_WORKERS", os.cpu_count() or 1))
    run_batch(b["scenarios"], b["planners"], str(b["seeds"]), perception=b["perception"],
              overrides=b.get("overrides") or [], timeout_s=float(b.get("timeout_s", 900)), out=out,
              workers=workers, save_artifacts=False, progress=progress)
    return out


def thresholds_from(c: Comparison, step: float = THRESHOLD_STEP) -> tuple[dict[str, Any], dict[str, Any]]:
    """(min_success_rate, reference): Wilson 95 % lower bound floored to ``step``, and the measured rates.

    The lower bound is the margin: a planner that truly kept the reference success probability would
    fall below it by chance in only ~2.5 % of reruns on other machines or MuJoCo builds.
    """
    mins: dict[str, dict[str, float]] = {}
    ref: dict[str, dict[str, Any]] = {}
    for r in c.rows:
        if r.scenario == ALL:
            continue
        mins.setdefault(r.scenario, {})[r.planner] = round(math.floor(r.ci_low / step + 1e-9) * step, 4)
        ref.setdefault(r.scenario, {})[r.planner] = {
            "successes": r.successes, "n": r.n, "rate": round(r.success_rate, 4),
            "wilson95": [round(r.ci_low, 4), round(r.ci_high, 4)], "failures": r.failures}
    return mins, ref
