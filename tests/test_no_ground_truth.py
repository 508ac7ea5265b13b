"""Ground truth does not reach the rover's loop: the stages never import hopsim.terrain.groundtruth.

Only evaluation code (hopsim/evaluation, the mission's bookkeeping, the terrain package itself)
may read the truth. The oracle perception stands in for perfect perception by design: it is handed
the true poses by the mission, but it too must not read the terrain's ground truth.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import hopsim

PACKAGE_ROOT = Path(hopsim.__file__).resolve().parent
GROUNDTRUTH = "hopsim.terrain.groundtruth"
LOOP_PACKAGES = ("perception", "planning", "sim", "robot", "render", "physics")
VISION_MODULES = ("vision", "sfm", "dense", "scale", "icp")


def _modules(packages: tuple[str, ...]) -> list[Path]:
    return sorted(p for pkg in packages for p in (PACKAGE_ROOT / pkg).rglob("*.py"))


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE_ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _resolve(module: str | None, level: int, importer: str, is_package: bool) -> str:
    """Absolute module of ``from <level dots><module> import ...`` inside ``importer``."""
    if level == 0:
        return module or ""
    base = importer.split(".")
    base = base if is_package else base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join([*base, module] if module else base)


def _is_groundtruth(name: str) -> bool:
    return name == GROUNDTRUTH or name.startswith(GROUNDTRUTH + ".")


def groundtruth_imports(source: str, importer: str, is_package: bool = False) -> list[str]:
    """Every way ``source`` reaches hopsim.terrain.groundtruth, as 'line N: <what>' (anywhere in the
    module, functions and conditional blocks included; importlib/__import__ with a literal name too)."""
    hits: list[str] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            hits += [f"line {node.lineno}: import {a.name}" for a in node.names if _is_groundtruth(a.name)]
        elif isinstance(node, ast.ImportFrom):
            mod = _resolve(node.module, node.level, importer, is_package)
            if _is_groundtruth(mod):
                hits.append(f"line {node.lineno}: from {mod} import ...")
            else:
                hits += [f"line {node.lineno}: from {mod} import {a.name}" for a in node.names
                         if _is_groundtruth(f"{mod}.{a.name}")]
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
            fn = node.func
            name = fn.attr if isinstance(fn, ast.Attribute) else fn.id if isinstance(fn, ast.Name) else ""
            arg = node.args[0].value
            if name in ("import_module", "__import__") and isinstance(arg, str) and _is_groundtruth(arg):
                hits.append(f"line {node.lineno}: {name}({arg!r})")
    return hits


@pytest.mark.parametrize("source", [
    "from hopsim.terrain.groundtruth import ground_normal",
    "from hopsim.terrain import groundtruth",
    "from hopsim.terrain import types, groundtruth as gt",
    "import hopsim.terrain.groundtruth",
    "import hopsim.terrain.groundtruth as gt",
    "def f():\n    if True:\n        from hopsim.terrain.groundtruth import safety_map\n",
    "from ..terrain.groundtruth import ground_height",
    "from ..terrain import groundtruth",
    "import importlib\ngt = importlib.import_module('hopsim.terrain.groundtruth')",
])
def test_the_detector_sees_every_form(source: str) -> None:
    assert groundtruth_imports(source, "hopsim.sim.hop")


@pytest.mark.parametrize("source", [
    "from hopsim.terrain.types import Terrain",
    "from hopsim.terrain import types",
    "import hopsim.terrain",
    "from .groundtruth_like import x",
    "# from hopsim.terrain.groundtruth import x\ns = 'hopsim.terrain.groundtruth'",
])
def test_the_detector_passes_innocent_imports(source: str) -> None:
    assert not groundtruth_imports(source, "hopsim.sim.hop")


def test_the_loop_never_imports_ground_truth() -> None:
    modules = _modules(LOOP_PACKAGES)
    assert len(modules) > 20  # the walk found the packages
    offenders = {}
    for path in modules:
        hits = groundtruth_imports(path.read_text(), _module_name(path), path.name == "__init__.py")
        if hits:
            offenders[str(path.relative_to(PACKAGE_ROOT.parent))] = hits
    assert not offenders, f"ground truth reaches the loop (only hopsim/evaluation may read it): {offenders}"


def _truth_named(name: str) -> bool:
    n = name.lower()
    return n.endswith("_true") or n.startswith("true_") or n in ("truth", "ground_truth", "gt") or "_true_" in n


def test_vision_stages_take_no_true_quantities() -> None:
    """Vision sees images, times, the commanded heading and its own estimates, never a ``*_true``."""
    offenders = []
    for stem in VISION_MODULES:
        path = PACKAGE_ROOT / "perception" / f"{stem}.py"
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                a = node.args
                args = [*a.posonlyargs, *a.args, *a.kwonlyargs, *(x for x in (a.vararg, a.kwarg) if x)]
                fn = getattr(node, "name", "<lambda>")
                offenders += [f"{stem}.{fn}({x.arg})" for x in args if _truth_named(x.arg)]
    assert not offenders, f"vision stages take true quantities: {offenders}"
