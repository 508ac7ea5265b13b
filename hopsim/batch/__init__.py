"""Batch missions (scenario × planner × seed), the results store, export and planner comparison.

Public entry points (one per CLI command; user mistakes raise hopsim.errors.UserError):
``run_batch``, ``export_run``, ``compare_run`` here, and ``hopsim.report.write_report`` /
``hopsim.report.make_video``. Heavy modules (MuJoCo, Ray, pyarrow) are imported lazily.
"""

from __future__ import annotations

from typing import Any

__all__ = ["compare_run", "export_run", "run_batch"]


def __getattr__(name: str) -> Any:
    # lazy: ``import hopsim.batch`` must stay cheap (the CLI imports it to build its parser)
    if name == "run_batch":
        from hopsim.batch.runner import run_batch

        return run_batch
    if name == "export_run":
        from hopsim.batch.export import export_run

        return export_run
    if name == "compare_run":
        from hopsim.batch.compare import compare_run

        return compare_run
    raise AttributeError(name)
