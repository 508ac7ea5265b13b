"""One batch per run directory at a time: an advisory lock on ``RUN_DIR/batch.lock``.

``flock`` (not a PID file): the kernel releases it when the holding process ends, however it ends
(SIGKILL, power loss of a container), so a stale lock never blocks a resume. The file keeps the
holder's PID, host and start time, for the message the second batch prints.
"""

from __future__ import annotations

import datetime as dt
import fcntl
import os
import socket
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from hopsim.errors import UserError

LOCK_NAME = "batch.lock"


@contextmanager
def exclusive_run_dir(run_dir: Path) -> Iterator[None]:
    """Hold ``run_dir``'s batch lock for the block; a directory another process holds is a one-line
    :class:`UserError` naming that process, raised before any work."""
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / LOCK_NAME
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 512, 0).decode("utf-8", "replace").strip() or "an unknown process"
        os.close(fd)
        raise UserError(f"{run_dir}: in use by another hopsim batch ({holder}); wait for it to finish, or stop "
                        f"it, or choose another --out") from None
    try:
        os.ftruncate(fd, 0)
        started = dt.datetime.now().astimezone().isoformat(timespec="seconds")
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()}, started {started}\n".encode(), 0)
        yield
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
