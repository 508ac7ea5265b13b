"""The mission record (``record.json``) and its hop records: one pydantic schema, versioned.

Written by the mission loop, the batch's fakes and its crash/timeout records, all through these
models; read by the store, compare, export and the report through :func:`parse_record` /
:func:`load_record`, which migrate a pre-schema record and refuse one of another version.

JSON keys: a record is dumped with the fields it was built with (``exclude_unset``), so a hop
that never flew (``no_safe_target``) keeps its short layout and no reader sees keys it did not
get before. Numbers: plain floats at full precision; NaN/inf become ``null``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from hopsim.errors import UserError
from hopsim.machine import machine_facts
from hopsim.status import HopRecordOutcome, PerceptionMode, RecordStatus

# 3: this schema (``schema_version``): ``machine`` added (hopsim.machine: the facts that can change
# bits). 2: the same without ``machine``, migrated on read (its machine is unknown). 1: the pre-schema
# layout (``record_version`` 1 and no ``schema_version``; every runs/ record written before 2),
# migrated on read. The policy for every change: bump SCHEMA_VERSION, add the migration of the
# previous version to MIGRATIONS (or leave it out, so that an old record is refused in one line).
SCHEMA_VERSION = 3
RECORD_NAME = "record.json"

Vec = list[float | None]  # a position (3,) or a goal (2,); None where a number was not finite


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
    if isinstance(value, Path):
        return str(value)
    return value


class _Record(BaseModel):
    # forbid: a writer that drifts from the schema (a renamed key) fails where it writes, not in a reader
    model_config = ConfigDict(extra="forbid")

    def to_json(self) -> dict[str, Any]:
        """The JSON dict (the keys the record was built or read with)."""
        return self.model_dump(mode="json", exclude_unset=True)


class EllipseRecord(_Record):
    """The plan's landing ellipse: 1-σ axes (Eqs. 2-3); the cleared ellipse is scale·σ + footprint."""

    major_m: float | None
    minor_m: float | None
    axes: str = "1-sigma"
    scale: float | None
    footprint_m: float | None
    rest_shift_m: float | None
    rest_major_m: float | None
    rest_minor_m: float | None


class NoiseRecord(_Record):
    """The errors injected into the hop's launch (the pairing invariant: same per seed, whatever the planner)."""

    speed_mps: float | None
    elevation_deg: float | None
    azimuth_deg: float | None
    position_m: Vec


class HopRecord(_Record):
    """One hop. Only ``index`` and ``outcome`` are always there: a hop that never flew has no flight fields."""

    # in the loop's order, so record.json reads as before
    index: int
    planner_used: str | None = None
    start_true: Vec | None = None
    start_estimate: Vec | None = None
    launch_estimate: Vec | None = None  # after the turns (the rover pivots about its foot)
    target: Vec | None = None
    heading_deg: float | None = None
    heading_actual_deg: float | None = None
    turn_error_deg: float | None = None
    body_heading_deg: float | None = None
    launch_azimuth_est_deg: float | None = None
    launch_angle_deg: float | None = None
    launch_angle_planned_deg: float | None = None
    launch_angle_actual_deg: float | None = None
    speed_planned: float | None = None
    speed_commanded: float | None = None
    speed_actual: float | None = None
    reachable: bool | None = None
    launch_attempts: int | None = None
    yaw_error_at_launch_deg: float | None = None
    ellipse: EllipseRecord | None = None
    noise: NoiseRecord | None = None
    flight_time_s: float | None = None
    n_bounces: int | None = None
    rock_impact_speed_mps: float | None = None
    resting_on_rock: bool | None = None
    touchdown_true: Vec | None = None
    rest_true: Vec | None = None
    rest_estimate: Vec | None = None
    rest_slope_deg: float | None = None
    rest_tilt_deg: float | None = None
    outcome: HopRecordOutcome
    reason: str | None = None  # why the plan found no target
    plan: dict[str, Any] | None = None  # the planner's scalar extras
    perception: dict[str, Any] | None = None  # perception metrics
    timing_s: dict[str, float | None] | None = None
    trajectory: list[list[float | None]] | None = None  # (K, 8): t, x, y, z, qw, qx, qy, qz
    plan_score: dict[str, Any] | None = None  # ground-truth evaluation of the plan (evaluation only)


class MissionRecord(_Record):
    """One mission's ``record.json`` (also the stored record of a crashed or timed-out batch mission)."""

    schema_version: int
    record_version: int | None = None  # the pre-schema key, written with the same number for its readers
    code_version: str | None = None  # source + data hash: the regression suite reuses results only of its own
    status: RecordStatus
    scenario: str
    planner: str
    perception: PerceptionMode | None = None
    seed: int
    terrain_key: str | None = None
    goal: Vec | None = None
    goal_radius_m: float | None = None
    start: Vec | None = None
    final_position: Vec | None = None
    final_distance_to_goal: float | None = None
    progress_m: float | None = None
    n_hops: int | None = None
    wall_time_s: float | None = None
    hops: list[HopRecord] = []
    error: str | None = None  # a batch mission that produced no record: the traceback or the reason
    machine: dict[str, Any] | None = None  # hopsim.machine.machine_facts() of the process that wrote it

    @field_validator("schema_version")
    @classmethod
    def _current(cls, v: int) -> int:
        if v != SCHEMA_VERSION:
            raise ValueError(f"schema_version {v}; this hopsim reads {SCHEMA_VERSION} (older ones: parse_record)")
        return v

    @classmethod
    def new(cls, **fields: Any) -> MissionRecord:
        """A record of this version from raw values (numpy arrays and scalars are fine); ``machine``
        defaults to this process's machine facts."""
        fields.setdefault("machine", machine_facts())
        return cls.model_validate({"schema_version": SCHEMA_VERSION, "record_version": SCHEMA_VERSION,
                                   **to_jsonable(fields)})


def _from_v1(rec: dict[str, Any]) -> dict[str, Any]:
    """Pre-schema layout: the same keys (``code_version`` missing in the oldest), no ``schema_version``."""
    return {**rec, "schema_version": SCHEMA_VERSION}


def _from_v2(rec: dict[str, Any]) -> dict[str, Any]:
    """Schema 2: the same keys without ``machine`` (the machine it ran on is unknown)."""
    return {**rec, "schema_version": SCHEMA_VERSION}


# found version -> migration: pre-schema records by ``record_version``, later ones by ``schema_version``
MIGRATIONS: dict[int, Callable[[dict[str, Any]], dict[str, Any]]] = {1: _from_v1}
SCHEMA_MIGRATIONS: dict[int, Callable[[dict[str, Any]], dict[str, Any]]] = {2: _from_v2}


def _refused(source: str | Path, key: str, found: Any) -> UserError:
    return UserError(f"{source}: mission record {key} {found!r}, expected schema_version {SCHEMA_VERSION} "
                     f"(or {', '.join(map(str, SCHEMA_MIGRATIONS))}, or a pre-schema record_version "
                     f"{', '.join(map(str, MIGRATIONS))}); "
                     "re-run the mission or read it with the hopsim that wrote it")


def _first_error(exc: ValidationError) -> str:
    err = exc.errors()[0]
    where = ".".join(str(p) for p in err["loc"]) or "record"
    return f"{where}: {err['msg']} (and {exc.error_count() - 1} more)" if exc.error_count() > 1 else \
        f"{where}: {err['msg']}"


def parse_record(data: Any, source: str | Path) -> MissionRecord:
    """A mission record from its JSON dict, migrated from an older layout if compatible.

    Refused with a one-line UserError naming ``source``, the version found and the one expected.
    """
    if not isinstance(data, dict) or "status" not in data:
        raise UserError(f"{source}: not a mission record (no status)")
    if "schema_version" not in data:  # pre-schema: its record_version (1 when it has neither) picks the migration
        found = data.get("record_version", 1)
        if found not in MIGRATIONS:
            raise _refused(source, "record_version", found)
        data = MIGRATIONS[found](data)
    elif data["schema_version"] in SCHEMA_MIGRATIONS:
        data = SCHEMA_MIGRATIONS[data["schema_version"]](data)
    elif data["schema_version"] != SCHEMA_VERSION:
        raise _refused(source, "schema_version", data["schema_version"])
    try:
        return MissionRecord.model_validate(data)
    except ValidationError as exc:
        raise UserError(f"{source}: not a valid mission record (schema_version {SCHEMA_VERSION}): "
                        f"{_first_error(exc)}") from None


def load_record(path: str | Path) -> MissionRecord:
    """Read a ``record.json`` (one-line UserError naming the file if unreadable, corrupt or refused)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise UserError(f"{p}: unreadable or corrupt record ({type(exc).__name__}); "
                        "move the mission directory aside to re-run it") from None
    return parse_record(data, p)


def save_record(record: MissionRecord, path: str | Path) -> None:
    """Write atomically so that an interrupted run never leaves a half-written record."""
    p = Path(path)
    tmp = p.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record.to_json(), indent=1))
    tmp.replace(p)
