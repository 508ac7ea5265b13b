"""mission.preset: a whole method one switch away. Explicit values win, config.yaml holds the resolved
values, ``legacy`` replays the records of before the fused map to the bit, ``paper`` reproduces Fig. 15."""

from __future__ import annotations

import gzip
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from legacy_reference import compact  # tests/ is on the path (as for probes.py)

from hopsim.config import PRESETS, ScenarioConfig, dump_scenario, load_scenario, scenario_from_dict
from hopsim.errors import UserError
from hopsim.machine import machine_facts

ROOT = Path(__file__).resolve().parents[1]
LEGACY = sorted((Path(__file__).parent / "data" / "legacy").glob("*.json"))


def _leaves(d: dict, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for k, v in d.items():
        out.update(_leaves(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return out


def _get(cfg: ScenarioConfig, dotted: str) -> object:
    value: object = cfg
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_a_preset_sets_its_keys_and_an_explicit_value_wins(preset: str) -> None:
    cfg = load_scenario("valley-plateau", [f"mission.preset={preset}"])
    for key, value in _leaves(PRESETS[preset]).items():
        assert _get(cfg, key) == value, key
        other = load_scenario("valley-plateau", [f"mission.preset={preset}", f"{key}={json.dumps(_other(value))}"])
        assert _get(other, key) == _other(value), f"--set {key} must win over the preset"
    again = scenario_from_dict(yaml.safe_load(dump_scenario(cfg)))  # config.yaml: the resolved values
    assert again == cfg and again.mission.preset == preset


def _other(value: object) -> object:
    """Another valid value of a preset's key."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, str):
        return {"last_flight": "fused", "cut": "disk"}[value]
    return 0.5


def test_an_unknown_preset_is_one_line_naming_the_choices() -> None:
    with pytest.raises(UserError, match=r"mission\.preset: input should be 'default', 'legacy' or 'paper'"):
        load_scenario("valley-plateau", ["mission.preset=papr"])


def _fly(tmp: Path, name: str, args: list[str]) -> dict:
    out = tmp / name
    proc = subprocess.run([sys.executable, "-m", "hopsim.cli", "run", *args, "--out", str(out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads((out / "record.json").read_text())


@pytest.mark.slow
@pytest.mark.parametrize("path", LEGACY, ids=[p.stem for p in LEGACY])
def test_legacy_replays_the_records_of_before_the_fused_map(path: Path, tmp_path: Path) -> None:
    """record.json files written by the code before issue 23 (tests/data/legacy: command and code version
    beside each), migrated to this schema: every key and value, trajectories to the bit, timings and
    versions aside."""
    meta = json.loads(path.read_text())
    raw = json.loads(gzip.decompress((path.parent / meta["record"]).read_bytes()))
    assert raw["schema_version"] == meta["schema_version"] and raw["code_version"] == meta["code_version"]
    recorded, here = raw["machine"]["numpy_simd"], machine_facts()["numpy_simd"]
    if recorded != here:  # another numpy dispatch (a process that imported numpy before hopsim)
        pytest.skip(f"recorded with numpy dispatch {recorded}, this process runs {here}: no bit-exact replay")
    got = _fly(tmp_path, path.stem, [*meta["command"].split()[2:], "--set", "mission.preset=legacy"])
    same = compact(got, "fresh") == compact(raw, meta["record"])
    other_kind = machine_facts()["cpu_avx512"] != meta["recorded_cpu_avx512"]
    if not same and other_kind:  # never observed: no AVX-512 machine has run this since the pin (docs/determinism.md)
        pytest.skip(f"{path.stem}: this AVX-512 machine does not replay the record of a machine without it, "
                    "numpy's dispatch pinned: a library other than numpy dispatches by processor (report it)")
    assert same


@pytest.mark.slow
def test_paper_reproduces_fig15(tmp_path: Path) -> None:
    """The first planned hop of valley-plateau seed 0 (the Fig. 15 comparison), as
    benchmarks/results/fig15.json records it, to its printed precision."""
    fig = json.loads((ROOT / "benchmarks" / "results" / "fig15.json").read_text())
    rows = {r[0]: r for r in fig["rows"]}
    for planner in ("protrusion", "normal"):
        dist, dev, lands = rows[f"hopsim, {planner}"][1:]
        rec = _fly(tmp_path, planner, ["valley-plateau", "--planner", planner, "--seed", "0", "--set", "max_hops=2",
                                       "--set", "mission.preset=paper", "--no-artifacts"])
        hop = rec["hops"][1]
        assert hop["planner_used"] == planner
        assert f"{hop['plan']['distance_m']:.2f} m" == dist
        assert f"{hop['plan']['deviation_deg']:.1f}°".replace("-", "−") == dev
        z = float(re.search(r"z = (-?[0-9.]+) m", lands).group(1))
        assert round(hop["target"][2], 2) == pytest.approx(z, abs=1e-9)
