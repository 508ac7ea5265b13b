"""The package layers of docs/architecture.md hold: import-linter's ``layers`` contract in pyproject.toml.

A module may import only from the layers below its own (type-checking imports aside); the contract lists
no exceptions (no ``ignore_imports``), so any upward import fails here.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _lint_imports() -> list[str]:
    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    return [exe]


def test_the_layer_contract_is_kept() -> None:
    proc = subprocess.run([*_lint_imports(), "--no-cache"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "1 kept, 0 broken" in proc.stdout, proc.stdout[-2000:]


def test_the_contract_has_no_exceptions() -> None:
    """Every back-edge was moved (issue 22); a new one is fixed in the code, not listed."""
    import tomllib

    contracts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
    assert all(not c.get("ignore_imports") for c in contracts)


def test_the_contract_sees_a_new_back_edge(tmp_path: Path) -> None:
    """A copy of the package with one more upward import (terrain -> mission) breaks the contract."""
    shutil.copytree(ROOT / "hopsim", tmp_path / "hopsim", ignore=shutil.ignore_patterns("__pycache__", "_data"))
    shutil.copy2(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    bad = tmp_path / "hopsim" / "terrain" / "backedge.py"
    bad.write_text("from hopsim.mission import loop  # noqa: F401\n")
    env = {"PYTHONPATH": str(tmp_path), "PATH": str(Path(sys.executable).parent)}
    proc = subprocess.run([*_lint_imports(), "--no-cache"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300, env=env)
    assert proc.returncode != 0 and "hopsim.terrain.backedge -> hopsim.mission.loop" in proc.stdout, proc.stdout
