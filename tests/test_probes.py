"""The probes a test may be skipped by (tests/probes.py) find what is there and name what is not."""

from __future__ import annotations

import pytest
from probes import has_module, require_module


def test_has_module() -> None:
    assert has_module("numpy")
    assert not has_module("hopsim_no_such_package")


def test_require_module_skips_naming_the_package() -> None:
    require_module("numpy", "never shown")  # present: no skip
    with pytest.raises(pytest.skip.Exception, match=r"'hopsim_no_such_package' not installed \(pip install it\)"):
        require_module("hopsim_no_such_package", "pip install it")
