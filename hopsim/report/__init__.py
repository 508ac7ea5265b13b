"""Reports: the batch report, one mission's page, mission videos (each a self-contained file; imported lazily)."""

from __future__ import annotations

from typing import Any

__all__ = ["make_video", "write_mission_page", "write_report"]


def __getattr__(name: str) -> Any:
    if name == "write_report":
        from hopsim.report.html import write_report

        return write_report
    if name == "write_mission_page":
        from hopsim.report.mission_page import write_mission_page

        return write_mission_page
    if name == "make_video":
        from hopsim.report.video import make_video

        return make_video
    raise AttributeError(name)
