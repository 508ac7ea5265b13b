"""The wheel carries its data: built, installed into a fresh directory and run from outside the checkout."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    dist, target = tmp_path_factory.mktemp("dist"), tmp_path_factory.mktemp("site")
    # from a copy of the sources: an in-tree build would leave build/ in the checkout, whose stale files
    # would then ride along in later wheels
    src = tmp_path_factory.mktemp("src")
    for name in ("hopsim", "models", "scenarios", "terrains"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "_data"))
    for name in ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    # an isolated build (pip fetches the build requirements); setup.py copies the data folders in
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q", "-w", str(dist)],
                   check=True, cwd=dist)
    wheel = next(dist.glob("hopsim-*.whl"))
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)],
                   check=True)
    return target


def _run(site: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(site)}  # before the checkout's editable install
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


def test_installed_package_finds_its_data(installed: Path, tmp_path: Path) -> None:
    probe = _run(installed, tmp_path, "-c", "import json, hopsim, hopsim.paths as p; print(json.dumps("
                 "[hopsim.__file__, str(p.data_dir('models')), str(p.data_dir('terrains'))]))")
    assert probe.returncode == 0, probe.stderr
    module, models, terrains = json.loads(probe.stdout)
    assert module.startswith(str(installed)) and models.startswith(str(installed))
    assert (Path(models) / "hopper" / "hopper.xml").is_file() and (Path(terrains) / "apollo15.npz").is_file()
    assert not (installed / "hopsim" / "testing").exists(), "the test doubles must not ship in the wheel"
    same_version = _run(installed, tmp_path, "-c", "from hopsim.version import code_version; print(code_version())")
    from hopsim.version import code_version

    assert same_version.stdout.strip() == code_version(), "the wheel and its checkout share one code version"
    listing = _run(installed, tmp_path, "-m", "hopsim.cli", "scenarios")
    assert listing.returncode == 0, listing.stderr
    for name in ("valley-plateau", "mars-hirise", "terraced-hill"):
        assert name in listing.stdout


def test_one_hop_mission_from_the_wheel(installed: Path, tmp_path: Path) -> None:
    r = _run(installed, tmp_path, "-m", "hopsim.cli", "run", "flat-rocky", "--set", "max_hops=1", "--no-artifacts",
             "--out", "out")
    assert r.returncode == 0, r.stderr[-2000:]
    record = json.loads((tmp_path / "out" / "record.json").read_text())
    assert record["n_hops"] == 1 and record["status"] in {"max_hops", "reached_goal"}
