"""The regression suite runs only when asked for (``pytest -m regression``): it takes up to 30 min."""

from __future__ import annotations

import pytest


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if "regression" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="success-rate regression suite: run with -m regression")
    for item in items:
        if "regression" in item.keywords:
            item.add_marker(skip)
