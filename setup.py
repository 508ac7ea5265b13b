"""Ship the top-level data folders inside the wheel as ``hopsim/_data/<name>`` (see hopsim/paths.py).

Everything else is configured in pyproject.toml; this only extends the build_py step, because
setuptools cannot map folders outside the package into it declaratively while packages are found
automatically. Editable installs skip the copy so they keep reading the checkout's own folders.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

DATA_FOLDERS = ("models", "scenarios", "terrains")


class BuildPyWithData(build_py):
    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        root = Path(__file__).resolve().parent
        for name in DATA_FOLDERS:
            shutil.copytree(root / name, Path(self.build_lib) / "hopsim" / "_data" / name, dirs_exist_ok=True)


setup(cmdclass={"build_py": BuildPyWithData})
