"""Property: any --set override or small scenario YAML, legal or not, loads or raises the one-line UserError.

Configs are only validated (no mission is flown). Hypothesis runs derandomised, so CI is reproducible.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import yaml
from configwalk import config_leaves
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hopsim.config import ScenarioConfig, apply_overrides, load_scenario, scenario_from_dict
from hopsim.errors import UserError

SETTINGS = settings(derandomize=True, max_examples=150, deadline=2000, database=None,
                    suppress_health_check=[HealthCheck.too_slow])
# errors that span fields name these instead of the field that was set
CROSS_FIELD = ("goal.x_m/goal.y_m", "start.x_m/start.y_m", "terrain.rocks.density", "terrain.texture_px",
               "terrain.resolution", "planner: ")


LEAVES = [path for path, _ in config_leaves(ScenarioConfig)]
scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.floats(-100, 100),
    st.text(max_size=8), st.sampled_from(["normal", "oracle", "rolling", "", "nan", "1e400", "-0"]),
)
values = st.one_of(scalars, st.lists(scalars, max_size=3), st.dictionaries(st.text(max_size=4), scalars, max_size=2))
paths = st.one_of(st.sampled_from(LEAVES), st.sampled_from(LEAVES).map(lambda p: p + "x"),
                  st.text(alphabet="abcz._", min_size=1, max_size=12))


def _check_one_line(exc: UserError, names: list[str]) -> None:
    msg = str(exc)
    assert "\n" not in msg
    assert any(n in msg for n in names) or any(c in msg for c in CROSS_FIELD), msg


@SETTINGS
@given(st.lists(st.tuples(paths, values), min_size=1, max_size=3))
def test_set_overrides_load_or_fail_in_one_line(items: list[tuple[str, Any]]) -> None:
    sets = [f"{p}={yaml.safe_dump(v, default_flow_style=True).strip().removesuffix('...').strip()}"
            for p, v in items]
    try:
        cfg = load_scenario("rolling-hills", sets)
    except UserError as exc:
        # the error names a set path, a section of it, or the cross-field rule it broke
        _check_one_line(exc, [p for p, _ in items] + [p.split(".")[0] for p, _ in items] + ["--set"])
    else:
        assert isinstance(cfg, ScenarioConfig)


sections = st.fixed_dictionaries({}, optional={
    "seed": values, "gravity_mps2": values, "max_hops": values,
    "goal": st.one_of(values, st.fixed_dictionaries({}, optional={"x_m": values, "y_m": values, "radius_m": values})),
    "terrain": st.one_of(values, st.fixed_dictionaries({}, optional={
        "size_m": values, "texture_px": values, "rocks": st.fixed_dictionaries({}, optional={"density": values})})),
    "planner": st.fixed_dictionaries({}, optional={"name": values, "d_min_m": values, "d_max_m": values}),
})


@SETTINGS
@given(st.one_of(sections.map(lambda d: yaml.safe_dump(d, allow_unicode=True)),
                 st.text(max_size=60), st.binary(max_size=40).map(lambda b: b.decode("latin-1"))))
def test_scenario_yaml_loads_or_fails_in_one_line(text: str) -> None:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "s.yaml"
        path.write_bytes(text.encode("utf-8", "surrogateescape"))
        try:
            cfg = load_scenario(str(path))
        except UserError as exc:
            assert "\n" not in str(exc) and str(path) in str(exc), str(exc)
        else:
            assert isinstance(cfg, ScenarioConfig)


@SETTINGS
@given(sections)
def test_legal_dicts_round_trip(data: dict[str, Any]) -> None:
    try:
        cfg = scenario_from_dict(apply_overrides(data, []))
    except UserError as exc:
        assert "\n" not in str(exc)
    else:
        again = scenario_from_dict(yaml.safe_load(yaml.safe_dump(cfg.model_dump(mode="json"))))
        assert again == cfg
