"""The results store: one embedded SQLite file per run directory (``RUN_DIR/results.sqlite``).

Only the batch's parent process writes, one transaction per finished mission (the mission row, its
hop rows and the compressed full record together), so a SIGKILL loses at most the missions that were
still running. WAL mode lets ``compare``/``report`` read while a batch is writing.
"""

from __future__ import annotations

import json
import math
import sqlite3
import zlib
from collections.abc import Iterator, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from hopsim.batch.spec import BatchSpec, MissionKey
from hopsim.batch.worker import INFRA_STATUSES, MissionOutcome
from hopsim.errors import UserError

DB_NAME = "results.sqlite"
SCHEMA_VERSION = "1"
SUCCESS = "reached_goal"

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


def _json_default(obj: Any) -> Any:
    """numpy scalars/arrays and paths inside records become plain JSON."""
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def to_jsonable(obj: Any) -> Any:
    return json.loads(json.dumps(obj, default=_json_default, allow_nan=True))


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


def _hop_row(mission_id: int, key: MissionKey, hop: dict[str, Any], idx: int) -> tuple[Any, ...]:
    st, rest, est = hop.get("start_true"), hop.get("rest_true"), hop.get("rest_estimate")
    pos_err = dist = None
    if rest is not None and est is not None and len(rest) >= 2 and len(est) >= 2:
        pos_err = _num(math.hypot(rest[0] - est[0], rest[1] - est[1]))
    if rest is not None and st is not None and len(rest) >= 2 and len(st) >= 2:
        dist = _num(math.hypot(rest[0] - st[0], rest[1] - st[1]))
    timing = hop.get("timing_s") or {}
    total = _num(sum(v for v in timing.values() if isinstance(v, int | float)))
    dump = lambda x: json.dumps(x, default=_json_default, sort_keys=True)  # noqa: E731
    return (
        mission_id, key.scenario, key.planner, key.seed, int(hop.get("index", idx)), hop.get("outcome"),
        _num(hop.get("heading_deg")), _num(hop.get("launch_angle_deg")),
        _num(hop.get("speed_commanded")), _num(hop.get("speed_actual")),
        *(_vec(hop.get(name), i) for name in _XYZ for i in range(3)),
        pos_err, dist, total, dump(timing), dump(hop.get("plan") or {}), dump(hop.get("perception") or {}),
    )


class Store:
    """Open (creating if needed) the store of a run directory."""

    def __init__(self, run_dir: str | Path, *, create: bool = True) -> None:
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / DB_NAME
        if not create and not self.path.is_file():
            raise UserError(f"{self.run_dir}: not a batch run directory (no {DB_NAME})")
        self.run_dir.mkdir(parents=True, exist_ok=True)
        # timeout: a reader (compare/report) may hold a lock briefly while the batch writes
        self.conn = sqlite3.connect(self.path, timeout=30.0)
        self.conn.row_factory = sqlite3.Row
        self.conn.execute("PRAGMA journal_mode=WAL")
        self.conn.execute("PRAGMA synchronous=NORMAL")  # WAL + NORMAL: durable against process kills
        self.conn.execute("PRAGMA foreign_keys=ON")
        with self.conn:
            self.conn.executescript(_DDL)
            self.conn.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (SCHEMA_VERSION,))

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

    # ---- writes -----------------------------------------------------------------------------
    def put(self, outcome: MissionOutcome, perception: str, mission_dir: str) -> None:
        """Store one finished mission (replacing an earlier row for the same key) in one transaction."""
        rec = to_jsonable(outcome.record)
        key = outcome.key
        status = str(rec.get("status"))
        start = rec.get("start") or []
        goal = rec.get("goal") or []
        row = (
            key.scenario, key.planner, key.seed, perception, status, int(status == SUCCESS),
            int(rec.get("n_hops") or len(rec.get("hops") or [])),
            _num(rec.get("final_distance_to_goal")), _num(rec.get("progress_m")),
            _vec(goal, 0), _vec(goal, 1), _vec(start, 0), _vec(start, 1), _vec(start, 2),
            _num(outcome.wall_time_s or rec.get("wall_time_s")), mission_dir,
            outcome.error or rec.get("error"), datetime.now(UTC).isoformat(timespec="seconds"),
            zlib.compress(json.dumps(rec, sort_keys=True).encode(), 6),
        )
        cols = [c for c, _ in MISSION_COLUMNS if c != "id"] + ["record"]
        with self.conn:
            self.conn.execute("DELETE FROM missions WHERE scenario=? AND planner=? AND seed=?",
                              (key.scenario, key.planner, key.seed))
            cur = self.conn.execute(
                f"INSERT INTO missions ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})", row)
            mid = int(cur.lastrowid)
            hops = [_hop_row(mid, key, h, i) for i, h in enumerate(rec.get("hops") or [])]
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

    def record(self, key: MissionKey) -> dict[str, Any] | None:
        row = self.conn.execute("SELECT record FROM missions WHERE scenario=? AND planner=? AND seed=?",
                                (key.scenario, key.planner, key.seed)).fetchone()
        return json.loads(zlib.decompress(row[0])) if row and row[0] is not None else None

    def records(self) -> Iterator[dict[str, Any]]:
        for row in self.conn.execute("SELECT record FROM missions ORDER BY scenario, planner, seed"):
            yield json.loads(zlib.decompress(row[0]))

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
