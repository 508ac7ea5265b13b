"""The record schema: pre-schema records migrate, other versions are refused by name, writers cannot drift,
and plan.json has one layout whichever command writes it."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from hopsim.batch.spec import MissionKey
from hopsim.batch.store import Store
from hopsim.batch.worker import MissionTask, failure_record
from hopsim.cli_plan import run_plan
from hopsim.config import ScenarioConfig, load_scenario
from hopsim.errors import UserError
from hopsim.mission.artifacts import save_hop_artifacts
from hopsim.planning.base import PlanResult, plan_context
from hopsim.planning.factory import make_planner
from hopsim.records.schema import (
    SCHEMA_VERSION,
    FlownHopRecord,
    MissionRecord,
    UnflownHopRecord,
    load_record,
    parse_record,
)
from hopsim.status import CRASHED, HOP_OUTCOMES, MISSION_STATUSES, NO_SAFE_TARGET
from hopsim.testing import fakes
from hopsim.testing.clouds import rock, terrain_cloud

V1 = Path(__file__).parent / "data" / "record_v1.json"  # a real runs/ record (trajectories cut to 4 samples)


def test_pre_schema_record_is_migrated_with_its_keys_and_values() -> None:
    raw = json.loads(V1.read_text())
    assert "schema_version" not in raw and raw["record_version"] == 1 and "code_version" not in raw
    rec = load_record(V1)
    assert rec.schema_version == SCHEMA_VERSION and rec.status == NO_SAFE_TARGET
    assert rec.hops[0].noise is not None and rec.hops[1].outcome == NO_SAFE_TARGET
    out = rec.to_json()
    assert out.pop("schema_version") == SCHEMA_VERSION
    assert out.pop("timing_s") == {}  # set-up stage times: unknown before schema 6
    hops, raw_hops = out.pop("hops"), raw.pop("hops")
    assert out == raw  # every mission key and value as written
    for hop, raw_hop, kind in zip(hops, raw_hops, (FlownHopRecord, UnflownHopRecord), strict=True):
        assert set(hop) == set(kind.model_fields)  # the kind's every key; those the old writer lacked are None
        raw_plan = raw_hop.pop("plan", {})
        assert hop.pop("plan") == {k: v for k, v in raw_plan.items() if k not in ("criterion", "planner")}
        assert {k: hop[k] for k in raw_hop} == raw_hop and all(hop[k] is None for k in set(hop) - set(raw_hop))


def test_schema_3_loses_only_the_repeated_planner_identity() -> None:
    """Schema 4's one change: the plan numbers no longer repeat the planner (``planner_used`` is it)."""
    rec = fakes.fake_record(load_scenario("valley-plateau", ["seed=2"]))
    v3 = {**rec, "schema_version": 3, "hops": [{**h, "plan": {**h["plan"], "criterion": "normal", "planner": "normal"}}
                                              for h in rec["hops"]]}
    assert parse_record(v3, "v3").to_json() == rec


def test_schema_5_reads_with_no_set_up_times() -> None:
    """Schema 6's one change: the mission's set-up stage times (``timing_s``), unknown for schema 5."""
    rec = fakes.fake_record(load_scenario("valley-plateau", ["seed=2"]))
    v5 = {k: v for k, v in rec.items() if k != "timing_s"} | {"schema_version": 5}
    assert parse_record(v5, "v5").to_json() == {**rec, "timing_s": {}}


def test_a_hop_record_lacking_a_key_of_its_kind_fails_where_it_is_written() -> None:
    hop = fakes.fake_record(load_scenario("valley-plateau", ["seed=2"]))["hops"][0]
    assert FlownHopRecord.build(**hop).to_json() == hop
    with pytest.raises(ValidationError, match="rest_true"):
        FlownHopRecord.build(**{k: v for k, v in hop.items() if k != "rest_true"})
    with pytest.raises(ValidationError, match="reason"):
        UnflownHopRecord.build(index=0, planner_used="normal", start_estimate=[0, 0, 0], outcome=NO_SAFE_TARGET,
                               plan={}, timing_s={}, plan_score=None)


def test_record_without_any_version_reads_as_pre_schema(tmp_path: Path) -> None:
    raw = json.loads(V1.read_text())
    del raw["record_version"]
    assert parse_record(raw, "x").schema_version == SCHEMA_VERSION


@pytest.mark.parametrize(("change", "found"), [({"schema_version": 99}, "schema_version 99"),
                                               ({"schema_version": 1}, "schema_version 1"),
                                               ({"record_version": 7}, "record_version 7")])
def test_other_versions_are_refused_in_one_line_naming_file_and_versions(tmp_path: Path, change: dict,
                                                                         found: str) -> None:
    path = tmp_path / "record.json"
    path.write_text(json.dumps({**json.loads(V1.read_text()), **change}))
    with pytest.raises(UserError) as exc:
        load_record(path)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(f"{path}: ")
    assert found in msg and f"expected schema_version {SCHEMA_VERSION}" in msg


def test_invalid_and_corrupt_records_are_refused_naming_the_file(tmp_path: Path) -> None:
    path = tmp_path / "record.json"
    path.write_text(json.dumps({**json.loads(V1.read_text()), "status": "landed_somewhere"}))
    with pytest.raises(UserError, match=r"record\.json: not a valid mission record .*status"):
        load_record(path)
    path.write_text("{")
    with pytest.raises(UserError, match="unreadable or corrupt"):
        load_record(path)
    path.write_text("[]")
    with pytest.raises(UserError, match="not a mission record"):
        load_record(path)


def test_a_drifted_key_fails_where_it_is_written() -> None:
    with pytest.raises(ValidationError, match="terrain_hash"):
        MissionRecord.new(status=CRASHED, scenario="s", planner="normal", seed=0, terrain_hash="abc")
    with pytest.raises(ValidationError, match="outcome"):
        MissionRecord.new(status=CRASHED, scenario="s", planner="normal", seed=0, hops=[{"index": 0, "outcome": "ok"}])


@pytest.mark.parametrize("planner", ["normal", "protrusion", "blind"])
def test_fakes_build_valid_records(planner: str) -> None:
    for seed in range(6):
        rec = fakes.fake_record(load_scenario("valley-plateau", [f"seed={seed}", f"planner.name={planner}"]))
        model = MissionRecord.model_validate(rec)
        assert model.to_json() == rec and model.terrain_key
        assert rec["status"] in MISSION_STATUSES and all(h["outcome"] in (*HOP_OUTCOMES, NO_SAFE_TARGET)
                                                         for h in rec["hops"])
    cfg = load_scenario("valley-plateau", ["seed=1"])
    crash = failure_record(MissionTask(MissionKey("valley-plateau", "normal", 1), "oracle", cfg, "/x"), CRASHED,
                           "boom", 1.0)
    assert MissionRecord.model_validate(crash).to_json() == crash


def test_store_rebuild_migrates_pre_schema_and_refuses_other_versions(tmp_path: Path) -> None:
    run = tmp_path / "run"
    mdir = run / "missions" / "rolling-hills" / "protrusion" / "seed_15"
    mdir.mkdir(parents=True)
    (mdir / "record.json").write_text(V1.read_text())
    with Store(run) as store:
        rec = store.load(MissionKey("rolling-hills", "protrusion", 15))
        assert rec is not None and rec.schema_version == SCHEMA_VERSION
        assert [r.status for r in store.iter_records()] == [NO_SAFE_TARGET]
    other = run / "missions" / "rolling-hills" / "normal" / "seed_15"
    other.mkdir(parents=True)
    (other / "record.json").write_text(json.dumps({**json.loads(V1.read_text()), "schema_version": 99}))
    with pytest.raises(UserError, match=re.escape(f"{other / 'record.json'}: mission record schema_version 99")):
        Store(run)


def test_both_plan_json_writers_have_one_layout(tmp_path: Path) -> None:
    cloud = terrain_cloud(rock(4.0, -1.0, 0.5), 20_000, seed=3)
    ply = tmp_path / "cloud.ply"
    cloud.save_ply(ply)
    cfg = ScenarioConfig.model_validate({"planner": {"name": "normal", "pyramid_levels": [100, 200]}})
    pos, goal = np.zeros(3), np.array([10.0, 0.0])
    cli = run_plan(ply, pos, goal, cfg, tmp_path / "cli")
    plan = make_planner(cfg.planner, plan_context(cfg)).plan(cloud, pos, goal)
    save_hop_artifacts(tmp_path / "hop", plan=plan, cloud=None, frames=None, position=pos, goal=goal)
    hop = json.loads((tmp_path / "hop" / "plan.json").read_text())
    assert cli == json.loads((tmp_path / "cli" / "plan.json").read_text())
    assert cli["status"] == hop["status"] == "ok" and set(cli) == set(hop)
    assert cli["figures"] and all((tmp_path / "cli" / f).is_file() for f in cli["figures"])
    assert hop["figures"] and all((tmp_path / "hop" / f).is_file() for f in hop["figures"])
    none = tmp_path / "none"
    save_hop_artifacts(none, plan=PlanResult(NO_SAFE_TARGET, reason="r"), cloud=None, frames=None, position=pos,
                       goal=goal)
    empty = json.loads((none / "plan.json").read_text())
    assert set(empty) <= set(cli) and empty["target"] is None and empty["reason"] == "r"
    assert {"status", "reason", "planner", "target", "distance_m", "heading_deg", "launch_speed", "ellipse",
            "figures"} <= set(empty)
