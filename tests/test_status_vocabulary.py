"""One vocabulary: outside hopsim/status.py no module of hopsim spells a status, outcome, perception-mode,
stage-status, built-in planner or executor word as a string literal (docstrings aside), so a new copy of
a list fails here."""

from __future__ import annotations

import ast
from pathlib import Path

from hopsim import status

ROOT = Path(__file__).resolve().parents[1] / "hopsim"
WORDS = {*status.HOP_OUTCOMES, *status.MISSION_STATUSES, *status.INFRA_STATUSES, *status.PERCEPTION_MODES,
         status.OK, status.FAILED, *status.BUILTIN_PLANNERS, *status.EXECUTORS}
# The same spelling meaning something else, with the reason.
PENDING: dict[str, set[str]] = {
    "mission/perceive.py": {status.VISION},  # VISION_DIR: "vision" names the hop's folder, not the mode
    "config.py": {status.VISION},  # the presets' "perception": {"vision": ...}: the config section, not the mode
    "batch/store.py": {status.OK},  # SQLite's own answer to PRAGMA integrity_check
}


def _docstrings(tree: ast.AST) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                ids.add(id(first.value))
    return ids


def status_literals(source: str) -> list[tuple[int, str]]:
    """(line, word) of every string constant that is a vocabulary word, docstrings excluded."""
    tree = ast.parse(source)
    skip = _docstrings(tree)
    return sorted((n.lineno, n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and n.value in WORDS and id(n) not in skip)


def test_no_status_word_is_spelled_outside_the_vocabulary() -> None:
    found = []
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel == "status.py" or rel.startswith("_data/"):
            continue
        allowed = PENDING.get(rel, set())
        found += [f"hopsim/{rel}:{line}: {word!r}" for line, word in status_literals(path.read_text())
                  if word not in allowed]
    assert not found, "import these from hopsim.status instead:\n" + "\n".join(found)


def test_the_check_sees_a_copy() -> None:
    src = '"""Docstring naming collision is fine."""\nFAILS = ("collision", "tipped")\nmode = "vision"\n'
    assert status_literals(src) == [(2, "collision"), (2, "tipped"), (3, "vision")]


def test_vocabulary_is_consistent() -> None:
    assert len(set(status.STATUS_ORDER)) == len(status.STATUS_ORDER)
    assert status.STATUS_ORDER[0] == status.SUCCESS == status.REACHED_GOAL
    assert set(status.FATAL_HOP_OUTCOMES) <= set(status.HOP_OUTCOMES) - {status.LANDED}
    assert set(status.FATAL_HOP_OUTCOMES.values()) <= set(status.MISSION_STATUSES)
    assert set(status.HopRecordOutcome.__args__) == {*status.HOP_OUTCOMES, status.NO_SAFE_TARGET}
    assert status.NO_SAFE_TARGET in status.PlanStatus.__args__
    assert set(status.PlanStatus.__args__) == {status.OK, status.NO_SAFE_TARGET}
    assert set(status.PerceptionStatus.__args__) == {status.OK, status.FAILED}


def test_builtin_planners_and_executors_are_the_registered_ones() -> None:
    from hopsim.planning.factory import planner_names

    assert set(status.BUILTIN_PLANNERS) <= set(planner_names())
    from hopsim.batch.spec import EXECUTORS

    assert EXECUTORS == status.EXECUTORS
    assert set(status.PERCEPTION_MODES) == {status.ORACLE, status.VISION}
    assert not set(status.INFRA_STATUSES) & set(status.MISSION_STATUSES)


def test_pending_copies_agree_with_the_vocabulary() -> None:
    from hopsim.perception.config import PerceptionConfig

    assert PerceptionConfig.model_fields["mode"].annotation.__args__ == status.PERCEPTION_MODES
