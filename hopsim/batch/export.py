"""``hopsim export RUN_DIR --format csv|parquet``: the store's missions and hops tables as flat files.

The Arrow schema is derived from the store's column list, so CSV and Parquet read back with the
same types (the round-trip test checks they give the store's rows exactly).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hopsim.batch.store import HOP_COLUMNS, MISSION_COLUMNS, open_run
from hopsim.errors import UserError

FORMATS = ("csv", "parquet")


def _schema(columns: tuple[tuple[str, str], ...]) -> Any:
    import pyarrow as pa

    types = {"INTEGER": pa.int64(), "REAL": pa.float64(), "TEXT": pa.string()}
    return pa.schema([(name, types[sql]) for name, sql in columns])


def schemas() -> dict[str, Any]:
    return {"missions": _schema(MISSION_COLUMNS), "hops": _schema(HOP_COLUMNS)}


def export_run(run_dir: str | Path, fmt: str = "csv", out_dir: str | Path | None = None) -> list[Path]:
    """Write ``missions.<fmt>`` and ``hops.<fmt>`` (default into RUN_DIR/export); returns the paths."""
    if fmt not in FORMATS:
        raise UserError(f"--format: unknown format {fmt!r}; valid: {', '.join(FORMATS)}")
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    with open_run(run_dir) as store:
        tables = {"missions": store.missions(), "hops": store.hops()}
    dest = Path(out_dir) if out_dir else Path(run_dir) / "export"
    dest.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, rows in tables.items():
        schema = schemas()[name]
        table = pa.Table.from_pylist(rows, schema=schema)
        path = dest / f"{name}.{fmt}"
        if fmt == "csv":
            pacsv.write_csv(table, path)
        else:
            pq.write_table(table, path)
        paths.append(path)
    return paths


def read_export(path: str | Path) -> list[dict[str, Any]]:
    """Read an exported table back with the store's types (used by tests and notebooks)."""
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    p = Path(path)
    schema = schemas()[p.stem]
    if p.suffix == ".parquet":
        table = pq.read_table(p, schema=schema)
    else:
        opts = pacsv.ConvertOptions(column_types=schema, strings_can_be_null=True, quoted_strings_can_be_null=False)
        table = pacsv.read_csv(p, convert_options=opts)
    return table.to_pylist()
