"""The results store: one embedded SQLite file per run directory (``RUN_DIR/results.sqlite``).

Only the batch's parent process writes, one transaction per finished mission (the mission row, its
hop rows and the compressed full record together), so a SIGKILL loses at most the missions that were
still running. WAL mode lets ``compare``/``report`` read while a batch is writing.

The store is an index; each mission's ``record.json`` (written atomically by the mission) is the
source of truth, read and stored through :mod:`hopsim.records.schema` (a record of another schema
version is migrated or refused, naming its file), and the run's fixed settings are mirrored in
``RUN_DIR/batch.json``. Opening a store re-indexes every record on disk that it lacks (or holds
only as crashed/timeout), so a missing, empty or corrupt ``results.sqlite`` (moved aside as
``results.sqlite.corrupt``) is rebuilt, with one line on stderr; a resumed batch then skips those
missions instead of re-running them.
"""

from __future__ import annotations

import json
import math
import sqlite3
import sys
import zlib
from collections.abc import Iterator, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from hopsim.batch.spec import BatchSpec, MissionKey
from hopsim.batch.worker import MissionOutcome
from hopsim.errors import UserError
from hopsim.records.schema import RECORD_NAME, HopRecord, MissionRecord, load_record, parse_record, to_jsonable
from hopsim.status import INFRA_STATUSES, SUCCESS

DB_NAME = "results.sqlite"
META_NAME = "batch.json"  # the meta table's copy, so a rebuilt store keeps the run's settings
SCHEMA_VERSION = "1"  # of the SQLite tables (the records inside carry their own schema_version)

# (column, SQL type). Kept as data so export builds its typed schema from the same list.
MISSION_COLUMNS: tuple[tuple[str, str], ...] = (
    ("id", "INTEGER"), ("scenario", "TEXT"), ("planner", "TEXT"), ("seed", "INTEGER"),
    ("perception", "TEXT"), ("status", "TEXT"), ("success", "INTEGER"), ("n_hops", "INTEGER"),
    ("final_distance_to_goal", "REAL"), ("progress_m", "REAL"), ("goal_x", "REAL"), ("goal_y", "REAL"),
    ("start_x", "REAL"), ("start_y", "REAL"), ("start_z", "REAL"), ("wall_time_s", "REAL"),
    ("mission_dir", "TEXT"), ("error", "TEXT"), ("finished_at", "TEXT"),
)
_XYZ = ("start_true", "start_estimate", "target", "touchdown_true", "rest_true", "rest_estimate")
HOP_COLUMNS: tuple[tuple[str, str], ...] = (
    ("mission_id", "INTEGER"), ("scenario", "TEXT"), ("planner", "TEXT"), ("seed", "INTEGER"),
    ("hop_index", "INTEGER"), ("outcome", "TEXT"), ("heading_deg", "REAL"), ("launch_angle_deg", "REAL"),
    ("speed_commanded", "REAL"), ("speed_actual", "REAL"),
    *((f"{name}_{ax}", "REAL") for name in _XYZ for ax in "xyz"),
    ("position_error_m", "REAL"), ("hop_distance_m", "REAL"), ("time_total_s", "REAL"),
    ("timing_json", "TEXT"), ("plan_json", "TEXT"), ("perception_json", "TEXT"),
)

_DDL = f"""
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS missions (
    {", ".join(f"{c} {t}" + (" PRIMARY KEY" if c == "id" else "") for c, t in MISSION_COLUMNS)},
    record BLOB,
    UNIQUE (scenario, planner, seed)
);
CREATE TABLE IF NOT EXISTS hops (
    {", ".join(f"{c} {t}" for c, t in HOP_COLUMNS)},
    PRIMARY KEY (mission_id, hop_index),
    FOREIGN KEY (mission_id) REFERENCES missions(id) ON DELETE CASCADE
);
"""


def _num(v: Any) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _vec(v: Any, i: int) -> float | None:
    if isinstance(v, list | tuple) and len(v) > i:
        return _num(v[i])
    return None


def _hop_row(mission_id: int, key: MissionKey, hop: HopRecord) -> tuple[Any, ...]:
    """One ``hops`` row; a column the hop's kind lacks (a hop that never flew: its flight) is NULL."""
    field = lambda name: getattr(hop, name, None)  # noqa: E731
    st, rest, est = field("start_true"), field("rest_true"), field("rest_estimate")
    pos_err = dist = None
    if rest is not None and est is not None and len(rest) >= 2 and len(est) >= 2:
        pos_err = _planar(rest, est)
    if rest is not None and st is not None and len(rest) >= 2 and len(st) >= 2:
        dist = _planar(rest, st)
    timing = hop.timing_s or {}
    total = _num(sum(v for v in timing.values() if isinstance(v, int | float)))
    dump = lambda x: json.dumps(x, sort_keys=True)  # noqa: E731
    return (
        mission_id, key.scenario, key.planner, key.seed, hop.index, hop.outcome,
        *(_num(field(name)) for name in ("heading_deg", "launch_angle_deg", "speed_commanded", "speed_actual")),
        *(_vec(field(name), i) for name in _XYZ for i in range(3)),
        pos_err, dist, total, dump(timing), dump(hop.plan or {}), dump(field("perception") or {}),
    )


def _planar(a: list[float | None], b: list[float | None]) -> float | None:
    """Horizontal distance between two points (None if a coordinate is missing)."""
    if None in (a[0], a[1], b[0], b[1]):
        return None
    return _num(math.hypot(a[0] - b[0], a[1] - b[1]))  # type: ignore[operator]


def mission_records(run_dir: Path) -> dict[MissionKey, Path]:
    """Every ``missions/<scenario>/<planner>/seed_<n>/record.json`` under a run directory."""
    out: dict[MissionKey, Path] = {}
    for p in sorted((run_dir / "missions").glob(f"*/*/seed_*/{RECORD_NAME}")):
        scen, plan, seed_dir = p.parts[-4], p.parts[-3], p.parts[-2]
        try:
            out[MissionKey(scen, plan, int(seed_dir.removeprefix("seed_")))] = p
        except ValueError:
            continue  # not a mission directory of ours
    return out


class Store:
    """Open (creating if needed) the store of a run directory, re-indexing records it lacks."""

    def __init__(self, run_dir: str | Path, *, create: bool = True) -> None:
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / DB_NAME
        on_disk = mission_records(self.run_dir) if self.run_dir.is_dir() else {}
        existed = self.path.is_file()
        if not create and not on_disk and not (self.run_dir / META_NAME).is_file():
            # a store alone (even a corrupt one) is not a batch: nothing says what grid it was, and a
            # reader must not quarantine or rebuild a file in a directory that is not a run
            what = f"no {DB_NAME}" if not existed else f"a {DB_NAME} but no {META_NAME} and no mission records"
            raise UserError(f"{self.run_dir}: not a batch run directory ({what})")
        self.run_dir.mkdir(parents=True, exist_ok=True)
        why = "missing" if not existed else ("empty" if self.path.stat().st_size == 0 else "incomplete")
        try:
            self._connect()
        except sqlite3.DatabaseError as exc:
            self._quarantine()
            self._connect()
            why = f"corrupt ({exc}; kept as {DB_NAME}.corrupt)"
        self._reindex(on_disk, why)

    def _connect(self) -> None:
        # timeout: a reader (compare/report) may hold a lock briefly while the batch writes
        self.conn = sqlite3.connect(self.path, timeout=30.0)
        try:
            self.conn.row_factory = sqlite3.Row
            self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.execute("PRAGMA synchronous=NORMAL")  # WAL + NORMAL: durable against process kills
            self.conn.execute("PRAGMA foreign_keys=ON")
            check = self.conn.execute("PRAGMA quick_check").fetchone()[0]
            if check != "ok":
                raise sqlite3.DatabaseError(f"integrity check: {check}")
            with self.conn:
                self.conn.executescript(_DDL)
                self.conn.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (SCHEMA_VERSION,))
            self.conn.execute("SELECT id, record FROM missions LIMIT 1").fetchall()
        except sqlite3.DatabaseError:
            self.conn.close()
            raise

    def _quarantine(self) -> None:
        """Move the corrupt file (and its WAL/SHM) aside: evidence, never deleted."""
        for suffix in ("", "-wal", "-shm"):
            src = self.run_dir / f"{DB_NAME}{suffix}"
            if src.exists():
                src.replace(self.run_dir / f"{DB_NAME}.corrupt{suffix}")

    def _reindex(self, on_disk: dict[MissionKey, Path], why: str) -> None:
        """Index every record on disk the store lacks or holds only as a crash/timeout."""
        if not self.meta().keys() - {"schema_version"} and (self.run_dir / META_NAME).is_file():
            try:
                saved = json.loads((self.run_dir / META_NAME).read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, ValueError):
                saved = {}
            with self.conn:
                for k, v in (saved if isinstance(saved, dict) else {}).items():
                    self.conn.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (k, json.dumps(v)))
        stored = {MissionKey(r[0], r[1], int(r[2])): r[3] for r in self.conn.execute(
            "SELECT scenario, planner, seed, status FROM missions")}
        todo = [k for k in on_disk if k not in stored or stored[k] in INFRA_STATUSES]
        added = 0
        for key in todo:
            rec = load_record(on_disk[key])
            if key in stored and rec.status in INFRA_STATUSES:
                continue
            out = MissionOutcome(key, rec.to_json(), error=rec.error, wall_time_s=_num(rec.wall_time_s) or 0.0)
            self.put(out, str(rec.perception or self.meta().get("perception") or ""), str(key.rel_dir()))
            added += 1
        if added:
            print(f"hopsim: {self.path}: {why}; re-indexed {added} mission record(s) from "
                  f"{self.run_dir / 'missions'}", file=sys.stderr)

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- meta -------------------------------------------------------------------------------
    def meta(self) -> dict[str, Any]:
        return {r["key"]: json.loads(r["value"]) if r["key"] != "schema_version" else r["value"]
                for r in self.conn.execute("SELECT key, value FROM meta")}

    def bind_spec(self, spec: BatchSpec) -> None:
        """Record the run's fixed settings; refuse a spec that would mix incompatible missions."""
        meta = self.meta()
        for name, value in (("perception", spec.perception), ("overrides", list(spec.overrides))):
            if name in meta and meta[name] != value:
                raise UserError(f"{self.run_dir}: this run used {name} {meta[name]!r}, not {value!r}; "
                                "use another --out")
        merged = {
            "perception": spec.perception, "overrides": list(spec.overrides),
            "scenarios": _union(meta.get("scenarios", []), list(spec.labels.values())),
            "planners": _union(meta.get("planners", []), list(spec.planners)),
            "seeds": sorted(set(meta.get("seeds", [])) | set(spec.seeds)),
            "scenario_sources": {**meta.get("scenario_sources", {}),
                                 **{label: src for src, label in spec.labels.items()}},
        }
        with self.conn:
            for k, v in merged.items():
                self.conn.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (k, json.dumps(v)))
            self.conn.execute("INSERT OR IGNORE INTO meta VALUES ('created', ?)",
                              (json.dumps(datetime.now(UTC).isoformat(timespec="seconds")),))
        saved = {k: v for k, v in self.meta().items() if k != "schema_version"}
        tmp = self.run_dir / f"{META_NAME}.tmp"
        tmp.write_text(json.dumps(saved, indent=1, sort_keys=True), encoding="utf-8")
        tmp.replace(self.run_dir / META_NAME)  # atomic, like the records

    # ---- writes -----------------------------------------------------------------------------
    def put(self, outcome: MissionOutcome, perception: str, mission_dir: str) -> None:
        """Store one finished mission (replacing an earlier row for the same key) in one transaction."""
        key = outcome.key
        rec = parse_record(to_jsonable(outcome.record), f"mission {key.rel_dir()}")  # a mission fn may hand numpy
        start, goal = rec.start or [], rec.goal or []
        row = (
            key.scenario, key.planner, key.seed, perception, rec.status, int(rec.status == SUCCESS),
            int(rec.n_hops or len(rec.hops)), _num(rec.final_distance_to_goal), _num(rec.progress_m),
            _vec(goal, 0), _vec(goal, 1), _vec(start, 0), _vec(start, 1), _vec(start, 2),
            _num(outcome.wall_time_s or rec.wall_time_s), mission_dir,
            outcome.error or rec.error, datetime.now(UTC).isoformat(timespec="seconds"),
            zlib.compress(json.dumps(rec.to_json(), sort_keys=True).encode(), 6),
        )
        cols = [c for c, _ in MISSION_COLUMNS if c != "id"] + ["record"]
        with self.conn:
            self.conn.execute("DELETE FROM missions WHERE scenario=? AND planner=? AND seed=?",
                              (key.scenario, key.planner, key.seed))
            cur = self.conn.execute(
                f"INSERT INTO missions ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})", row)
            mid = int(cur.lastrowid)
            hops = [_hop_row(mid, key, h) for h in rec.hops]
            self.conn.executemany(
                f"INSERT INTO hops VALUES ({', '.join('?' * len(HOP_COLUMNS))})", hops)

    # ---- reads ------------------------------------------------------------------------------
    def done_keys(self, *, retry_failed: bool = False) -> set[MissionKey]:
        """Missions that need not run again (crashed/timeout ones too, unless ``retry_failed``)."""
        sql = "SELECT scenario, planner, seed, status FROM missions"
        return {MissionKey(r[0], r[1], int(r[2])) for r in self.conn.execute(sql)
                if not (retry_failed and r[3] in INFRA_STATUSES)}

    def missions(self) -> list[dict[str, Any]]:
        """Mission rows without the record blob, in grid order (deterministic whatever the finish order)."""
        cols = ", ".join(c for c, _ in MISSION_COLUMNS)
        return [dict(r) for r in self.conn.execute(
            f"SELECT {cols} FROM missions ORDER BY scenario, planner, seed")]

    def hops(self) -> list[dict[str, Any]]:
        cols = ", ".join(c for c, _ in HOP_COLUMNS)
        return [dict(r) for r in self.conn.execute(
            f"SELECT {cols} FROM hops ORDER BY scenario, planner, seed, hop_index")]

    def load(self, key: MissionKey) -> MissionRecord | None:
        """The stored record of one mission, through the schema (None if the store lacks it)."""
        row = self.conn.execute("SELECT record FROM missions WHERE scenario=? AND planner=? AND seed=?",
                                (key.scenario, key.planner, key.seed)).fetchone()
        if not row or row[0] is None:
            return None
        return parse_record(json.loads(zlib.decompress(row[0])), f"{self.path} [{key.rel_dir()}]")

    def iter_records(self) -> Iterator[MissionRecord]:
        """Every stored record, through the schema, in grid order."""
        for row in self.conn.execute("SELECT scenario, planner, seed, record FROM missions "
                                     "ORDER BY scenario, planner, seed"):
            yield parse_record(json.loads(zlib.decompress(row[3])), f"{self.path} [{row[0]}/{row[1]}/seed_{row[2]}]")

    def record(self, key: MissionKey) -> dict[str, Any] | None:
        """:meth:`load` as a JSON dict (the keys record.json has)."""
        rec = self.load(key)
        return rec.to_json() if rec is not None else None

    def records(self) -> Iterator[dict[str, Any]]:
        """:meth:`iter_records` as JSON dicts."""
        for rec in self.iter_records():
            yield rec.to_json()

    def count(self) -> int:
        return int(self.conn.execute("SELECT COUNT(*) FROM missions").fetchone()[0])


def _union(a: Sequence[str], b: Sequence[str]) -> list[str]:
    return list(dict.fromkeys([*a, *b]))


def open_run(run_dir: str | Path) -> Store:
    """Open an existing run directory for reading (one-line UserError if it is not one)."""
    p = Path(run_dir)
    if not p.is_dir():
        raise UserError(f"{p}: no such run directory")
    return Store(p, create=False)
