"""Scenario loading: every shipped scenario validates; mistakes are one-line errors naming the field."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from pydantic import BaseModel

from hopsim.config import SCENARIO_DIR, ScenarioConfig, dump_scenario, load_scenario, scenario_from_dict
from hopsim.errors import UserError
from hopsim.perception.config import MOVED_VISION_KEYS
from hopsim.planning.config import MOVED_PLANNER_KEYS

SCENARIOS = sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def test_the_four_required_scenarios_ship() -> None:
    assert {"flat-rocky", "rolling-hills", "valley-plateau", "crater-field"} <= set(SCENARIOS)


@pytest.mark.parametrize("name", SCENARIOS)
def test_scenario_loads_and_round_trips(name: str) -> None:
    cfg = load_scenario(name)
    assert cfg.name == name
    import yaml

    assert scenario_from_dict(yaml.safe_load(dump_scenario(cfg))) == cfg


def _walk(model: type[BaseModel], prefix: str = ""):
    for fname, field in model.model_fields.items():
        yield prefix + fname, field
        ann = field.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            yield from _walk(ann, prefix + fname + ".")


def test_every_field_has_a_unit_and_a_description() -> None:
    missing = [name for name, f in _walk(ScenarioConfig)
               if not f.description or not (f.json_schema_extra or {}).get("unit")]
    assert missing == []


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("terrain.rocks.density=-1", "terrain.rocks.density: must be >= 0"),
        ("terrain.rockz=3", "terrain.rockz: unknown key"),
        ("max_hops=many", "max_hops: input should be a valid integer"),
        ("camera.fovy_deg=200", "camera.fovy_deg: must be < 170"),
        ("perception.mode=sonar", "perception.mode: input should be 'oracle' or 'vision'"),
    ],
)
def test_bad_values_name_the_field(override: str, message: str) -> None:
    with pytest.raises(UserError) as err:
        load_scenario("valley-plateau", [override])
    text = str(err.value)
    assert text.startswith("scenarios/valley-plateau.yaml: ") or "valley-plateau.yaml: " in text
    assert message in text
    assert "\n" not in text


MOVED = [(f"perception.vision.{old}", f"perception.vision.{new}") for old, new in MOVED_VISION_KEYS.items()] + [
    (f"planner.{old}", f"planner.{new}") for old, new in MOVED_PLANNER_KEYS.items()]


@pytest.mark.parametrize(("old", "new"), MOVED, ids=[old for old, _ in MOVED])
def test_a_flat_key_of_before_the_sections_names_its_new_key(old: str, new: str) -> None:
    """Every key the vision and planner sections took in: its old spelling is a one-line error naming the
    new one, and the new one is a real field that takes the default's value."""
    default = load_scenario("valley-plateau")
    value = default
    for part in new.split("."):
        value = getattr(value, part)
    with pytest.raises(UserError) as exc:
        load_scenario("valley-plateau", [f"{old}={json.dumps(value)}"])
    msg = str(exc.value)
    assert "\n" not in msg and msg.endswith(f"moved: use {new}"), msg
    assert load_scenario("valley-plateau", [f"{new}={json.dumps(value)}"]) == default


def test_override_sets_nested_field() -> None:
    cfg = load_scenario("valley-plateau", ["planner.d_max_m=6.5", "planner.name=protrusion"])
    assert cfg.planner.d_max_m == 6.5 and cfg.planner.name == "protrusion"


def test_malformed_yaml_and_missing_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("terrain: [unclosed\n")
    with pytest.raises(UserError, match="not valid YAML"):
        load_scenario(str(bad))
    with pytest.raises(UserError, match="no such scenario file"):
        load_scenario(str(tmp_path / "nope.yaml"))
    with pytest.raises(UserError, match="unknown scenario 'nope'; valid: "):
        load_scenario("nope")


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "hopsim", *args], capture_output=True, text=True, timeout=120)


def test_cli_malformed_scenario_exits_2_with_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "x.yaml"
    bad.write_text("terrain:\n  rocks:\n    density: -2\n")
    res = _cli("run", str(bad))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "terrain.rocks.density: must be >= 0" in lines[0]


def test_cli_unknown_planner_lists_valid_names() -> None:
    res = _cli("run", "valley-plateau", "--planner", "teleport")
    assert res.returncode == 2
    assert "unknown planner 'teleport'; valid: " in res.stderr and "blind" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_cli_plan_on_a_cloud_file(tmp_path: Path) -> None:
    from hopsim.testing.clouds import flat_ground, terrain_cloud

    cloud = tmp_path / "flat.ply"
    terrain_cloud(flat_ground, 50_000, radius=9.0, seed=0).save_ply(cloud)
    out = tmp_path / "plan"
    res = _cli("plan", str(cloud), "--position", "0,0,0", "--goal", "20,0", "--planner", "protrusion",
               "--out", str(out))
    assert res.returncode == 0, res.stderr
    import json

    plan = json.loads((out / "plan.json").read_text())
    assert plan["status"] == "ok"
    assert 2.0 <= plan["distance_m"] <= 7.0 and abs(plan["deviation_deg"]) < 5.0
    assert {"target", "heading_deg", "launch_angle_deg", "launch_speed", "ellipse"} <= set(plan)
    assert any(out.rglob("*.png"))


def test_a_cloud_with_some_nan_points_plans_like_the_clean_one(tmp_path: Path) -> None:
    """NaN points are dropped on load: the plan equals the clean cloud's, and no warning is printed."""
    import json
    import warnings

    import numpy as np

    from hopsim.cli import main
    from hopsim.perception.cloud import PointCloud
    from hopsim.testing.clouds import flat_ground, terrain_cloud

    clean = terrain_cloud(flat_ground, 20_000, radius=9.0, seed=0)
    rng = np.random.default_rng(1)
    bad = rng.random(len(clean.points)) < 0.1
    pts, nrm = clean.points.copy(), clean.normals.copy()
    pts[bad[:] & (rng.random(len(pts)) < 0.5), 2] = np.nan
    nrm[bad, :] = np.where(rng.random((int(bad.sum()), 1)) < 0.5, np.nan, nrm[bad, :])
    PointCloud(pts, nrm, clean.colors).save_ply(tmp_path / "dirty.ply")
    ok = np.isfinite(pts).all(axis=1) & np.isfinite(nrm).all(axis=1)
    PointCloud(pts[ok], nrm[ok], clean.colors[ok]).save_ply(tmp_path / "clean.ply")
    plans = []
    for name in ("dirty", "clean"):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert main(["plan", str(tmp_path / f"{name}.ply"), "--position", "0,0,0", "--goal", "20,0",
                         "--out", str(tmp_path / name)]) == 0
        plan = json.loads((tmp_path / name / "plan.json").read_text())
        plans.append({k: plan[k] for k in ("status", "target", "distance_m", "deviation_deg", "launch_speed",
                                           "ellipse")})
    assert plans[0] == plans[1]


def test_cli_plan_missing_file_and_bad_position(tmp_path: Path) -> None:
    res = _cli("plan", str(tmp_path / "none.ply"), "--position", "0,0,0", "--goal", "1,0", "--out", str(tmp_path))
    assert res.returncode == 2 and "none.ply: no such file" in res.stderr
    res = _cli("plan", str(tmp_path / "none.ply"), "--position", "0,0", "--goal", "1,0", "--out", str(tmp_path))
    assert res.returncode == 2 and "--position: expected 3" in res.stderr
