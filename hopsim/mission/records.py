"""The mission record (``record.json``): plain JSON types only, numbers rounded for stable diffs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

RECORD_VERSION = 1


def to_jsonable(value: Any) -> Any:
    """Convert numpy arrays/scalars (recursively) into JSON types; floats are kept at full precision."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating | float):
        f = float(value)
        return None if not np.isfinite(f) else f
    return value


def write_record(record: dict[str, Any], path: Path) -> None:
    """Write atomically so that an interrupted run never leaves a half-written record."""
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(to_jsonable(record), indent=1))
    tmp.replace(path)


def strip_timings(record: dict[str, Any]) -> dict[str, Any]:
    """The record without wall-clock fields, for determinism comparisons."""
    out = {k: v for k, v in record.items() if k not in ("wall_time_s",)}
    out["hops"] = [{k: v for k, v in h.items() if k != "timing_s"} for h in record.get("hops", [])]
    return out
