"""User-facing errors: the CLI prints their message on one line and exits with code 2.

The output checks live here so every subcommand refuses a bad ``--out`` the same way, before
any expensive work (a mission that runs for minutes and then cannot write its record).
"""

from __future__ import annotations

import errno
import tempfile
from pathlib import Path


class UserError(Exception):
    """A mistake in the user's input (scenario, option, file). Shown as one line, no traceback."""


DISK_FULL_ERRNOS = (errno.ENOSPC, errno.EDQUOT)  # no space left; disk quota exceeded


def disk_full(exc: BaseException | None) -> BaseException | None:
    """The error in ``exc``'s chain that says the disk (or the user's quota) is full, else None: an
    ``OSError`` with ENOSPC/EDQUOT, or SQLite's "database or disk is full" (SQLITE_FULL)."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, OSError) and exc.errno in DISK_FULL_ERRNOS:
            return exc
        if type(exc).__name__ == "OperationalError" and "disk is full" in str(exc):  # sqlite3, not imported
            return exc
        exc = exc.__cause__ or exc.__context__
    return None


def _probe_dir(d: Path, what: str, shown: Path) -> None:
    """Make ``d`` (and parents) and write a temp file into it: the only test that also holds for root."""
    try:
        d.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=d):
            pass
    except FileExistsError:
        raise UserError(f"{what}: {shown}: a part of the path is a file, not a directory") from None
    except OSError as exc:
        raise UserError(f"{what}: {shown}: not writable ({exc.strerror or exc})") from None


def check_out_dir(path: str | Path, what: str = "--out") -> Path:
    """An output directory: an existing directory or one that can be made (not an existing file)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UserError(f"{what}: {p} exists and is not a directory")
    _probe_dir(p, what, p)
    return p


def check_out_file(path: str | Path, what: str = "--out") -> Path:
    """An output file: not a directory, and its folder exists or can be made, writable."""
    p = Path(path)
    if p.is_dir():
        raise UserError(f"{what}: {p} is a directory, not a file")
    _probe_dir(p.parent, what, p)
    return p
