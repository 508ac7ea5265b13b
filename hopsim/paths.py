"""The one resolver for hopsim's data folders: ``models/``, ``scenarios/``, ``terrains/``.

In a checkout they are top-level folders beside ``hopsim/``; a wheel carries them inside the
package as ``hopsim/_data/<name>`` (copied there by ``setup.py``'s build step), which is looked
for first so an installed package never reads a stray folder next to site-packages.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

DataFolder = Literal["models", "scenarios", "terrains"]

_PACKAGE = Path(__file__).resolve().parent
CHECKOUT_ROOT = _PACKAGE.parent  # the repository root in a checkout (site-packages when installed)


def data_dir(name: DataFolder) -> Path:
    """The folder holding ``name`` (wheel layout first, else the checkout's top level)."""
    packaged = _PACKAGE / "_data" / name
    if packaged.is_dir():
        return packaged
    return CHECKOUT_ROOT / name
