"""Route MuJoCo's warnings into Python logging instead of stdout and ``./MUJOCO_LOG.TXT``.

Without a user handler, ``mju_warning`` prints every message and appends it to MUJOCO_LOG.TXT in
the working directory (a batch would litter every cwd it runs from). With ``mju_user_warning`` set,
MuJoCo calls only the handler. Instabilities are still detected: ``mjData.warning`` counters are
kept either way, and the hop loop turns them into ``physics_error``.
"""

from __future__ import annotations

import logging

import mujoco

log = logging.getLogger("hopsim.mujoco")
_installed = False


def _on_warning(message: str) -> None:
    log.debug("mujoco: %s", message)


def install() -> None:
    """Idempotent; call before building any model (world and terrain modules do, on import)."""
    global _installed
    if not _installed:
        mujoco.set_mju_user_warning(_on_warning)
        _installed = True
