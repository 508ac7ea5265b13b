"""Probes for the optional external things a test may be skipped for, and only those.

A skip names what is missing. hopsim's own modules are imported plainly, so their breakage fails.
The off-screen GL backend is not optional (every mission renders its camera): tests/conftest.py
probes EGL, then OSMesa, before MuJoCo is imported and stops the session with the install command
when neither renders (scripts/setup.sh installs both), so rendering tests need no probe of their own.
"""

from __future__ import annotations

import importlib.util

import pytest


def has_module(name: str) -> bool:
    """``name`` is installed. Found, not imported: an installed but broken package fails its tests."""
    return importlib.util.find_spec(name) is not None


def require_module(name: str, install: str) -> None:
    """Skip the calling test or fixture unless the optional package ``name`` is installed."""
    if not has_module(name):
        pytest.skip(f"optional package {name!r} not installed ({install})")
