"""Batch reports: the self-contained HTML report and mission videos (imported lazily)."""

from __future__ import annotations

from typing import Any

__all__ = ["make_video", "write_report"]


def __getattr__(name: str) -> Any:
    if name == "write_report":
        from hopsim.report.html import write_report

        return write_report
    if name == "make_video":
        from hopsim.report.video import make_video

        return make_video
    raise AttributeError(name)
