"""Compact form of a mission record for the ``mission.preset=legacy`` references (tests/data/legacy/).

The record as written, migrated to this schema, less what varies from run to run (wall and stage times,
the machine, the code and schema versions); each hop's trajectory is kept as a SHA-256 of its JSON, so a
reference stays small and still pins every sample to the bit.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from hopsim.records.schema import parse_record

VOLATILE = {"wall_time_s", "timing_s", "machine", "code_version", "schema_version", "record_version"}


def strip_keys(x: Any, keys: set[str] = VOLATILE) -> Any:
    """``x`` without the dict keys in ``keys``, at any depth."""
    if isinstance(x, dict):
        return {k: strip_keys(v, keys) for k, v in x.items() if k not in keys}
    if isinstance(x, list):
        return [strip_keys(v, keys) for v in x]
    return x


def compact(record: dict[str, Any], source: str = "record") -> dict[str, Any]:
    rec = strip_keys(parse_record(record, source).to_json())
    for hop in rec["hops"]:
        if "trajectory" in hop:
            hop["trajectory"] = hashlib.sha256(json.dumps(hop["trajectory"]).encode()).hexdigest()
    return rec
