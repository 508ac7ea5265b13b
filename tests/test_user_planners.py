"""User planners: `module:Class` and the `hopsim.planners` entry points run like the built-in ones."""

from __future__ import annotations

import json
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest

from hopsim.batch.compare import compare_store
from hopsim.batch.runner import run_batch
from hopsim.errors import UserError
from hopsim.planning import factory as base

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "hopsim-roughness-planner"
NAME = "hopsim_roughness_planner:RoughnessPlanner"


@pytest.fixture
def example_on_path(monkeypatch: pytest.MonkeyPatch) -> None:
    # workers are separate processes: PYTHONPATH reaches them, sys.path alone would not
    monkeypatch.syspath_prepend(str(EXAMPLE))
    monkeypatch.setenv("PYTHONPATH", f"{EXAMPLE}:{':'.join(p for p in sys.path if p)}")


def test_module_class_and_entry_point_resolve(example_on_path, monkeypatch: pytest.MonkeyPatch) -> None:
    cls = base.planner_factory(NAME)
    assert cls.__name__ == "RoughnessPlanner"
    ep = EntryPoint(name="roughness", value=NAME, group=base.ENTRY_POINT_GROUP)
    monkeypatch.setattr(base, "_entry_points", lambda: {"roughness": ep})
    assert base.planner_factory("roughness") is cls
    assert "roughness" in base.planner_names() and "normal" in base.planner_names()


@pytest.mark.parametrize(("name", "message"), [
    ("nope", "unknown planner 'nope'; valid: blind, normal, protrusion"),
    ("no_such_module:X", "cannot import 'X' from 'no_such_module'"),
    ("hopsim.planning.base:PlanResult", "is no planner class"),
])
def test_bad_planner_names_are_one_line_errors(name: str, message: str) -> None:
    with pytest.raises(UserError, match=message.replace("(", r"\(")) as e:
        base.planner_factory(name)
    assert "\n" not in str(e.value)


def test_a_batch_with_the_example_planner(example_on_path, tmp_path: Path) -> None:
    """The real loop, reduced: a two-hop mission of the example planner beside one of normal (the
    first hop is the blind bootstrap, the second is planned by the example)."""
    out = tmp_path / "run"
    run_batch(["flat-rocky"], f"normal,{NAME}", "0", out=out, workers=1, overrides=["max_hops=2"],
              save_artifacts=False, progress=False)
    c = compare_store(out)
    planners = {r.planner for r in c.rows}
    assert planners == {"normal", NAME}
    for r in c.rows:
        assert r.n == 1 and sum(r.failures.values()) + r.successes == 1
    rec = next(p for p in (out / "missions").rglob("record.json") if "roughness" in str(p).lower())
    hops = json.loads(rec.read_text())["hops"]
    assert [h["planner_used"] for h in hops] == ["blind", NAME]
    assert '"rough_fraction"' in rec.read_text()  # its own flat mask's number, in the planned hop's record
