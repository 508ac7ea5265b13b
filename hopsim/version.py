"""The code version every record carries: a hash of what decides a mission's outcome.

The package source (``hopsim/**/*.py``, less the test doubles of ``hopsim/testing``, which the wheel
leaves out) and its data folders (``models/``, ``scenarios/``,
``terrains/``, wherever :mod:`hopsim.paths` finds them) are hashed by relative path and content, so
the same checkout and the wheel built from it give the same version, and any edit to the code, a
model, a scenario or a terrain grid gives another. The regression suite reuses earlier results
only for the same version.
"""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

from hopsim.paths import data_dir

_PACKAGE = Path(__file__).resolve().parent
_DATA_SUFFIXES = {".xml", ".yaml", ".yml", ".npz", ".obj", ".stl", ".png"}


def _files() -> list[tuple[str, Path]]:
    out = [(f"hopsim/{p.relative_to(_PACKAGE).as_posix()}", p) for p in _PACKAGE.rglob("*.py")
           if not {"_data", "testing"} & set(p.relative_to(_PACKAGE).parts)]  # testing: not in the wheel
    for name in ("models", "scenarios", "terrains"):
        root = data_dir(name)  # type: ignore[arg-type]
        if root.is_dir():
            out += [(f"{name}/{p.relative_to(root).as_posix()}", p) for p in root.rglob("*")
                    if p.is_file() and p.suffix.lower() in _DATA_SUFFIXES]
    return sorted(out)


@lru_cache(maxsize=1)
def code_version() -> str:
    """16 hex digits of the SHA-256 over (relative path, content) of the files above."""
    h = hashlib.sha256()
    for rel, path in _files():
        h.update(rel.encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:16]
