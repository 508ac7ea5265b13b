"""Every user mistake of issue 12, parts 1-2: one line ``hopsim: error: <where>: <what>``, exit 2.

In-process through ``hopsim.cli.main`` (fast); each case fails before any world is built.
"""

from __future__ import annotations

import types
from pathlib import Path
from typing import Any, get_args

import numpy as np
import pytest
from configwalk import config_leaves

from hopsim import cli
from hopsim.config import ScenarioConfig, load_scenario
from hopsim.errors import UserError


@pytest.fixture()
def fx(tmp_path: Path) -> dict[str, str]:
    (tmp_path / "file").write_text("x")
    (tmp_path / "dir").mkdir()
    (tmp_path / "latin1.yaml").write_bytes("description: caf\xe9\n".encode("latin-1"))
    (tmp_path / "cloud.ply").write_text("ply\n")
    write_ascii_ply(tmp_path / "nan.ply", np.full((50, 3), np.nan), np.tile([0.0, 0.0, 1.0], (50, 1)))
    mdir = tmp_path / "mission"
    mdir.mkdir()
    (mdir / "record.json").write_text('{"status": "reached_goal", "hops": [')
    (mdir / "config.yaml").write_text("name: x\n")
    return {"file": str(tmp_path / "file"), "dir": str(tmp_path / "dir"), "latin1": str(tmp_path / "latin1.yaml"),
            "cloud": str(tmp_path / "cloud.ply"), "mission": str(mdir), "sub": str(tmp_path / "file" / "sub"),
            "run": str(tmp_path / "norun"), "nancloud": str(tmp_path / "nan.ply")}


def write_ascii_ply(path: Path, points: np.ndarray, normals: np.ndarray) -> None:
    """A PLY with x y z nx ny nz per vertex (NaN written as 'nan', as numpy prints it)."""
    rows = "\n".join(" ".join(f"{v:.6f}" for v in (*p, *n)) for p, n in zip(points, normals, strict=True))
    path.write_text("ply\nformat ascii 1.0\n" f"element vertex {len(points)}\n"
                    + "".join(f"property float {c}\n" for c in ("x", "y", "z", "nx", "ny", "nz"))
                    + "end_header\n" + rows + "\n")


S = "flat-rocky"
CASES: list[tuple[str, str]] = [
    # part 1: argparse usage errors, every subcommand
    ("run --seed abc " + S, "run: --seed: invalid int value: 'abc'"),
    (f"run {S} --perception lidar", "run: --perception: invalid choice: 'lidar'"),
    ("batch", "batch: the following arguments are required: SCENARIO"),
    ("compare", "compare: the following arguments are required"),
    ("terrain import", "terrain import: the following arguments are required: file"),
    (f"dispersion {S} --hops x", "dispersion: --hops: invalid int value"),
    ("report {run} --sample-seeds x", "report: --sample-seeds: invalid int value"),
    (f"run {S} --bogus", "unrecognized arguments: --bogus"),
    ("teleport", "invalid choice: 'teleport'"),
    # part 1: --out an existing file or an unwritable place, before any work
    (f"run {S} --out {{file}}", "--out: {file} exists and is not a directory"),
    (f"run {S} --out {{sub}}", "--out: {sub}: not writable"),
    (f"run {S} --out /proc/hopsim-x", "--out: /proc/hopsim-x: not writable"),
    ("plan {cloud} --position 0,0,0 --goal 5,0 --out {file}", "--out: {file} exists and is not a directory"),
    (f"batch {S} --out {{file}}", "--out: {file} exists and is not a directory"),
    ("export {run} --out {file}", "--out: {file} exists and is not a directory"),
    ("report {run} --out {dir}", "--out: {dir} is a directory, not a file"),
    ("report {run} --out {sub}/r.html", "--out: {sub}/r.html: not writable"),
    ("video {mission} --out {dir}", "--out: {dir} is a directory, not a file"),
    (f"dispersion {S} --out {{file}}", "--out: {file} exists and is not a directory"),
    ("compare {run} --out {file}", "--out: {file} exists and is not a directory"),
    # part 1: unreadable inputs
    ("run {latin1}", "latin1.yaml: not UTF-8 text (byte 16)"),
    ("video {mission}", "record.json: unreadable or corrupt record"),
    ("report {run}", "no such run directory"),
    # part 2: planner, report
    (f"run {S} --planner ''", "planner.name: string should have at least 1 character"),
    ("plan {cloud} --position 0,0,0 --goal 5,0 --planner '' --out {dir}", "planner.name"),
    (f"dispersion {S} --planner ''", "planner.name"),
    ("report {run} --sample-seeds -1", "report: --sample-seeds: must be >= 0, got -1"),
    ("plan {cloud} --position nan,0,0 --goal 5,0 --out {dir}", "--position and --goal must be finite"),
    ("plan {nancloud} --position 0,0,0 --goal 5,0 --out {dir}/p",
     "nan.ply: none of its 50 points has a finite position and normal"),
    # part 2: numbers
    (f"run {S} --set gravity_mps2=.nan", "gravity_mps2: must be a finite number"),
    (f"run {S} --set gravity_mps2=.inf", "gravity_mps2: must be a finite number"),
    (f"run {S} --set planner.d_max_m=-.inf", "planner.d_max_m: must be a finite number"),
    (f"run {S} --set gravity_mps2=nan", "gravity_mps2: must be a finite number"),
    (f"run {S} --set gravity_mps2=0.01", "gravity_mps2: must be >= 0.1"),
    (f"run {S} --set gravity_mps2=11", "gravity_mps2: must be <= 10"),
    (f"run {S} --seed -1", "seed: must be >= 0"),
    (f"run {S} --seed 9223372036854775808", "seed: must be <= 9223372036854775807"),
    (f"run {S} --set perception.vision.sfm.seed=-3", "perception.vision.sfm.seed: must be >= 0"),
    (f"run {S} --set perception.vision.icp_enabled=false", "'icp_enabled' moved: use perception.vision.icp.enabled"),
    (f"run {S} --set planner.confidence=0.5", "'confidence' moved: use planner.ellipse.confidence"),
    (f"batch {S} --seeds -1", "--seeds"),
    (f"run {S} --set terrain.size_m=5000", "terrain.size_m: must be <= 1000"),
    (f"run {S} --set terrain.rocks.density=20", "terrain.rocks.density: must be <= 10"),
    # part 2: cross-field checks, naming both fields
    (f"run {S} --set goal.x_m=1 --set goal.y_m=0.5", "goal.x_m/goal.y_m: the goal (1, 0.5) is within goal.radius_m"),
    (f"run {S} --set goal.x_m=28", "goal.x_m/goal.y_m: the goal disk (28, 0) radius goal.radius_m 2 must lie 1 m "
                                   "inside the terrain square of terrain.size_m 60"),
    (f"run {S} --set start.y_m=-29.5", "start.x_m/start.y_m: (0, -29.5) must lie 1 m inside"),
    (f"run {S} --set terrain.size_m=20", "goal.x_m/goal.y_m: the goal disk (20, 0)"),
    (f"run {S} --set planner.d_min_m=8", "planner: d_max_m must be > d_min_m"),
    # part 3: the world's memory budget, naming the field
    (f"run {S} --set terrain.rocks.density=5", "terrain.rocks.density: the world would need ~5.6 GiB"),
    (f"run {S} --set terrain.texture_px=8192", "terrain.texture_px: the world would need"),
    (f"batch {S} --set terrain.rocks.density=2 --set terrain.size_m=100", "terrain.rocks.density: the world would"),
]


@pytest.mark.filterwarnings("error::RuntimeWarning")  # no numpy warning may reach a user on the way
@pytest.mark.parametrize(("line", "expected"), CASES, ids=[c[0] for c in CASES])
def test_one_line_exit_2(fx: dict[str, str], line: str, expected: str, capsys: pytest.CaptureFixture[str]) -> None:
    import shlex

    argv = [a.format(**fx) for a in shlex.split(line)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("hopsim: error: ")
    assert expected.format(**fx) in lines[0]


def test_internal_error_exits_1_with_a_log(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    def boom(args: Any) -> int:
        raise RuntimeError("bug\nwith two lines")

    monkeypatch.setattr(cli, "cmd_scenarios", boom)
    assert cli.main(["scenarios"]) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hopsim: internal error: RuntimeError: bug with two lines")
    log = Path(lines[0].rsplit("traceback in ", 1)[1])
    assert "Traceback" in log.read_text() and "boom" in log.read_text()
    log.unlink()


FLOAT_FIELDS = [path for path, ann in config_leaves(ScenarioConfig)
                if ann is float or (isinstance(ann, types.UnionType) and float in get_args(ann))]


def test_the_walk_finds_every_float_field() -> None:
    assert len(FLOAT_FIELDS) > 100 and "terrain.dem.center_x_m" in FLOAT_FIELDS and "gravity_mps2" in FLOAT_FIELDS


@pytest.mark.parametrize("value", [".nan", ".inf", "-.inf"])
def test_no_float_field_takes_nan_or_inf(value: str) -> None:
    for path in FLOAT_FIELDS:
        with pytest.raises(UserError, match=f": {path}: must be a finite number"):
            load_scenario(S, [f"{path}={value}"])


def test_every_shipped_scenario_still_loads() -> None:
    from hopsim.config import SCENARIO_DIR

    names = [p.stem for p in SCENARIO_DIR.glob("*.yaml")]
    assert len(names) >= 6
    for name in names:
        load_scenario(name)
