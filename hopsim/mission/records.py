"""The mission record (``record.json``): written through :mod:`hopsim.records.schema`, plain JSON types only."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hopsim.records.schema import SCHEMA_VERSION, MissionRecord, save_record, to_jsonable

RECORD_VERSION = SCHEMA_VERSION  # the pre-schema name
__all__ = ["RECORD_VERSION", "strip_timings", "to_jsonable", "write_record"]


def write_record(record: MissionRecord | dict[str, Any], path: Path) -> None:
    """Validate (a dict is read as this version's record) and write atomically."""
    rec = record if isinstance(record, MissionRecord) else MissionRecord.new(**record)
    save_record(rec, path)


def strip_timings(record: dict[str, Any]) -> dict[str, Any]:
    """The record without wall-clock fields, for determinism comparisons."""
    out = {k: v for k, v in record.items() if k not in ("wall_time_s",)}
    out["hops"] = [{k: v for k, v in h.items() if k != "timing_s"} for h in record.get("hops", [])]
    return out
