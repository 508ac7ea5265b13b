"""Batch arguments: seed ranges, planner/scenario validation, default run dir, one-line CLI errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hopsim.batch.runner import run_batch
from hopsim.batch.spec import default_run_dir, format_seeds, make_spec, parse_seeds
from hopsim.errors import UserError

ROOT = Path(__file__).resolve().parent.parent
PLANNERS = ["normal", "protrusion"]


@pytest.mark.parametrize(("text", "seeds"), [
    ("0-4", [0, 1, 2, 3, 4]), ("7", [7]), ("3,1,3", [1, 3]), ("0-2,10-11", [0, 1, 2, 10, 11]), ("5-5", [5]),
])
def test_parse_seeds(text: str, seeds: list[int]) -> None:
    assert parse_seeds(text) == seeds
    assert parse_seeds(format_seeds(seeds)) == seeds


@pytest.mark.parametrize("text", ["5-2", "a-b", "", "1-", "-3", "1.5", "0-3,x"])
def test_bad_seed_ranges_are_one_line_user_errors(text: str) -> None:
    with pytest.raises(UserError) as exc:
        parse_seeds(text)
    assert "\n" not in str(exc.value) and "--seeds" in str(exc.value)


def test_unknown_planner_lists_valid_ones() -> None:
    with pytest.raises(UserError, match=r"unknown planner 'nope'; valid: normal, protrusion"):
        make_spec(["valley-plateau"], "normal,nope", "0-1", valid_planners=PLANNERS)


def test_unknown_planner_checked_against_registry() -> None:
    with pytest.raises(UserError, match="unknown planner 'nope'"):
        make_spec(["valley-plateau"], "nope", "0")


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"perception": "sonar"}, "--perception"), ({"executor": "slurm"}, "--executor"),
    ({"workers": 0}, "--workers"), ({"timeout_s": 0}, "--timeout"), ({"overrides": ["seed=3"]}, "--seeds"),
    ({"overrides": ["max_hops"]}, "KEY=VALUE"),
])
def test_bad_options(kwargs: dict, match: str) -> None:
    with pytest.raises(UserError, match=match):
        make_spec(["valley-plateau"], "normal", "0", valid_planners=PLANNERS, **kwargs)


def test_unknown_scenario() -> None:
    with pytest.raises(UserError, match="unknown scenario 'atlantis'"):
        make_spec(["atlantis"], "normal", "0", valid_planners=PLANNERS)


def test_bad_override_fails_before_any_mission(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="max_hops"):
        run_batch(["valley-plateau"], "normal", "0", out=tmp_path / "r", overrides=["max_hops=0"],
                  valid_planners=PLANNERS, progress=False, mission_fn=lambda *a, **k: {})
    assert not list((tmp_path / "r").glob("missions/*"))


def test_default_run_dir_is_derived_from_arguments() -> None:
    d = default_run_dir(["valley-plateau", "x/crater-field.yaml"], PLANNERS, [0, 1, 2, 3], "oracle")
    assert d == Path("runs/batch-valley-plateau+crater-field-normal+protrusion-s0-3-oracle")
    with_set = default_run_dir(["valley-plateau"], PLANNERS, [0], "vision", ["max_hops=3"])
    assert with_set.name.startswith("batch-valley-plateau-normal+protrusion-s0-vision-")
    spec = make_spec(["valley-plateau"], "normal", "0-9", valid_planners=PLANNERS)
    assert spec.run_dir == Path("runs/batch-valley-plateau-normal-s0-9-oracle")


def test_grid_is_seed_major() -> None:
    spec = make_spec(["valley-plateau"], PLANNERS, "0-1", valid_planners=PLANNERS)
    assert [(k.planner, k.seed) for k in spec.grid()] == [
        ("normal", 0), ("protrusion", 0), ("normal", 1), ("protrusion", 1)]


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hopsim", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=120, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


@pytest.mark.parametrize(("args", "needle"), [
    (["batch", "valley-plateau", "--planners", "nope", "--seeds", "0"], "unknown planner 'nope'"),
    (["batch", "valley-plateau", "--planners", "blind", "--seeds", "5-2"], "--seeds"),
    (["batch", "valley-plateau", "--planners", "blind", "--seeds", "a-b"], "--seeds"),
    (["compare", "no/such/run"], "no such run directory"),
    (["report", "no/such/run"], "no such run directory"),
    (["export", "no/such/run", "--format", "csv"], "no such run directory"),
    (["video", "no/such/mission"], "no such mission directory"),
])
def test_cli_errors_are_one_line_exit_2(args: list[str], needle: str, tmp_path: Path) -> None:
    res = _cli(*args, cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr


def test_cli_args_wiring() -> None:
    import argparse

    from hopsim.cli_batch import add_batch_parsers

    parser = argparse.ArgumentParser()
    add_batch_parsers(parser.add_subparsers(dest="cmd"))
    a = parser.parse_args(["batch", "flat-rocky", "crater-field", "--planners", "normal", "--seeds", "0-3",
                           "--workers", "2", "--set", "max_hops=3", "--set", "noise.position_m=0",
                           "--executor", "ray", "--timeout", "60"])
    assert (a.scenarios, a.planners, a.seeds, a.workers, a.executor, a.timeout) == (
        ["flat-rocky", "crater-field"], "normal", "0-3", 2, "ray", 60.0)
    assert a.overrides == ["max_hops=3", "noise.position_m=0"] and a.func.__name__ == "_batch"
    for cmd in (["export", "R", "--format", "parquet"], ["compare", "R"], ["report", "R"], ["video", "M"]):
        assert callable(parser.parse_args(cmd).func)
