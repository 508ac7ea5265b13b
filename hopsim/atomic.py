"""Atomic file replacement for hopsim's disk caches (terrain, world, calibration, bounce model)."""

from __future__ import annotations

import errno
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO


@contextmanager
def atomic_file(path: Path, mode: str = "wb") -> Iterator[IO]:
    """A temp file beside ``path`` to write; when the block ends without error it replaces ``path``.

    Readers see the old file or the new one, never a partial one; concurrent writers of the same
    key are safe (the last one wins). On an error the temp file is removed and ``path`` is untouched.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as f:
            yield f
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_image(path: str | Path, image: object, params: tuple[int, ...] | list[int] = ()) -> None:
    """``cv2.imwrite``, but a failed write raises: OpenCV's own returns False (a full disk would pass
    unseen, and SfM would later find the frame missing). The same encoder, so the same bytes."""
    import cv2

    p = Path(path)
    ok, buf = cv2.imencode(p.suffix or ".png", image, list(params))
    if not ok:
        raise ValueError(f"{p}: OpenCV could not encode the image as {p.suffix}")
    p.write_bytes(buf.tobytes())


def write_failed(path: Path, what: str) -> OSError:
    """The error for a library's write that failed without saying why (it returned False): ENOSPC when
    the file system has no free block left, so a full disk is recognised (:func:`hopsim.errors.disk_full`)."""
    try:
        full = os.statvfs(path.parent).f_bavail == 0
    except OSError:
        full = False
    return OSError(errno.ENOSPC if full else errno.EIO, f"{what}{' (no space left on device)' if full else ''}",
                   str(path))
