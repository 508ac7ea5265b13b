"""The generated pages are in sync with their sources, and the README stays a short guide whose links resolve."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("script", ["scripts/results_page.py", "scripts/config_doc.py"])
def test_generated_pages_are_current(script: str) -> None:
    proc = subprocess.run([sys.executable, script, "--check"], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_readme_is_short_and_its_links_resolve() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 300, "README.md is for users: move measurements to docs/results.md"
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    missing = [link for link in links if not link.startswith("http") and not (ROOT / link).exists()]
    assert not missing, f"README.md links to missing files: {missing}"


def test_every_docs_page_is_reachable_from_the_readme() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    linked = set(re.findall(r"docs/([\w-]+\.md)", readme))
    for page in ("results.md", "config.md", "determinism.md", "regression.md", "scenarios.md", "paper.md",
                 "usage.md", "planners.md", "history.md"):
        assert page in linked or f"docs/{page}" in readme, f"docs/{page} is not linked from README.md"
