"""No function in hopsim/ is longer than MAX_LINES: a longer one is split into named steps."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MAX_LINES = 60  # from `def` to the last line, docstring included



def _lengths(path: Path) -> dict[str, int]:
    """Line count of every function and method in ``path``, by qualified name (nested ones too)."""
    out: dict[str, int] = {}

    def walk(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    out[name] = child.end_lineno - child.lineno + 1  # type: ignore[operator]
                walk(child, f"{name}.")
            else:
                walk(child, prefix)

    walk(ast.parse(path.read_text(), str(path)), "")
    return out


def _all_lengths() -> dict[str, int]:
    return {f"{p.relative_to(ROOT).as_posix()}:{name}": n
            for p in sorted((ROOT / "hopsim").rglob("*.py")) for name, n in _lengths(p).items()}


def test_no_new_long_functions() -> None:
    lengths = _all_lengths()
    assert len(lengths) > 500  # the walk found the package
    long = {k: n for k, n in lengths.items() if n > MAX_LINES}
    assert not long, f"functions over {MAX_LINES} lines (split them into named steps): {long}"


def test_lengths_count_methods_and_nested_functions(tmp_path: Path) -> None:
    src = tmp_path / "m.py"
    src.write_text("class A:\n    def f(self):\n        def g():\n            pass\n        return g\n\n\n"
                   "async def h():\n    pass\n")
    assert _lengths(src) == {"A.f": 4, "A.f.g": 2, "h": 2}
