"""The scenario: one typed, nested config tree loaded from YAML, with ``--set a.b=value`` overrides.

Errors are reported as one line naming the file and the field, e.g.
``scenarios/x.yaml: terrain.rocks.density: must be >= 0``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import ValidationError, model_validator

from hopsim.configbase import MAX_SEED, Section, param
from hopsim.errors import UserError
from hopsim.mapping.config import MapConfig
from hopsim.paths import data_dir
from hopsim.perception.config import PerceptionConfig
from hopsim.planning.config import PlannerConfig
from hopsim.render.config import CameraConfig, SunConfig
from hopsim.robot.config import RoverConfig
from hopsim.sim.config import NoiseConfig, PhysicsConfig
from hopsim.terrain.config import TerrainConfig

SCENARIO_DIR = data_dir("scenarios")
EDGE_CLEARANCE_M = 1.0  # start, and the goal's whole disk, this far inside the terrain square


class StartConfig(Section):
    """Where the rover starts (its z is taken from the terrain)."""

    x_m: float = param(0.0, unit="m", doc="start x")
    y_m: float = param(0.0, unit="m", doc="start y")
    heading_deg: float = param(0.0, unit="deg", doc="initial heading, counter-clockwise from +x")


class GoalConfig(Section):
    """The goal the rover must reach."""

    x_m: float = param(20.0, unit="m", doc="goal x")
    y_m: float = param(0.0, unit="m", doc="goal y")
    radius_m: float = param(2.0, unit="m", doc="the goal counts as reached within this distance", gt=0)


# Presets: one switch to a whole method (issues 23, 24 extend them). A preset fills only the keys the
# scenario file and --set leave out, so an explicit value always wins; config.yaml holds the resolved
# values (and the preset's name). "default" is the shipped defaults; "legacy" is the behaviour before the
# fused map (2026-12-21): each hop plans on its last flight; "paper" is the method as published, the Fig. 15
# settings: the bare 1-σ ellipse (p = 0.3935, no footprint), Eq. (2) for level ground, the landing site
# checked alone (no flight path), the per-hop map.
PRESETS: dict[str, dict[str, Any]] = {
    "default": {},
    "legacy": {"mapping": {"mode": "last_flight"},
               "mission": {"recovery": False, "goal_approach": "cut", "righting": {"enabled": False}},
               "perception": {"vision": {"rest_height_from_map": False}}},
    "paper": {
        "mapping": {"mode": "last_flight"},
        "perception": {"vision": {"rest_height_from_map": False}},
        "mission": {"recovery": False, "goal_approach": "cut", "righting": {"enabled": False}},
        "planner": {"ellipse": {"confidence": 0.3935, "add_footprint": False, "landing_slope": False},
                    "flight_path": {"enabled": False}},
    },
}
Preset = Literal["default", "legacy", "paper"]


def _under(data: dict[str, Any], defaults: dict[str, Any]) -> dict[str, Any]:
    """``defaults`` deep-merged under ``data`` (a key ``data`` sets wins)."""
    out = dict(data)
    for key, value in defaults.items():
        mine = out.get(key)
        if isinstance(value, dict) and isinstance(mine, dict):
            out[key] = _under(mine, value)
        elif key not in out:
            out[key] = value
    return out


class RightingConfig(Section):
    """The righting hop: a rover that comes to rest lying on its shell stands itself up before it plans.

    A rest tilted past ``tilt_deg`` but under ``rover.max_tip_deg`` (60 deg: still "landed") is the
    lying-on-the-shell mode (35-60 deg; no landing at rest falls in 30-38 deg, docs/usage.md); a hop
    planned from it fails 24-30 % of the time against ~3 % (docs/results.md). The rover then hops once
    along its spring as it lies, with no turn, at sqrt(2 g h): a fixed lift height ``height_m`` keeps
    the airtime the body needs to swing upright, ~v/g, as the push's spin, ~v, grows (the turned angle
    goes as v^2/g), so one value holds at any gravity (benchmarks/bench_lying_rest.py). Off by default: in
    oracle missions it stands 21 of 22 lying rovers up, but the unplanned hop lands on ground steeper
    than α often enough (the real-relief worlds) that missions gain no more than they lose
    (docs/results.md, "The righting hop").
    """

    enabled: bool = param(
        False, unit="bool",
        doc="right the rover when it rests lying; off by default: not significantly better, docs/results.md")
    tilt_deg: float = param(
        35.0, unit="deg", gt=0, lt=90,
        doc="sensed tilt at rest (IMU) above which the rover counts as lying and hops to right itself")
    height_m: float = param(
        0.15, unit="m", gt=0,
        doc="lift height of the righting hop: speed sqrt(2 g h) along the spring (0.70 m/s on the Moon, "
            "1.05 on Mars; measured best 0.6-0.8 on the Moon, 0.9-1.5 on Mars)")
    max_tries: int = param(2, unit="hops", ge=1, doc="righting hops per rest before the rover plans from "
                                                    "where it lies")


class MissionConfig(Section):
    """How the mission as a whole is run."""

    preset: Preset = param(
        "default", unit="name",
        doc="'default' (the shipped defaults), 'legacy' (before the fused map: plan on the last flight) or "
            "'paper' (the published method, the Fig. 15 settings); fills only keys left unset (hopsim/config.py)")
    recovery: bool = param(
        True, unit="bool",
        doc="when the planner finds no safe target in d_min..d_max, plan again from short_hop_min_m before "
            "ending the mission no_safe_target (hopsim/mission/planners.py, docs/usage.md; on since "
            "2026-12-25, off in the legacy and paper presets)")
    goal_approach: Literal["cut", "disk"] = param(
        "disk", unit="name",
        doc="the annulus once the goal is nearer than d_max: 'disk' holds the inner half of the goal disk "
            "(up to dist + r/2, from d_min or dist - r/2, no shorter than short_hop_min_m); 'cut' (before "
            "2026-12-21) is "
            "d_min..max(dist, d_min + 0.5), half a metre wide near the goal (hopsim/mission/planners.py)")
    short_hop_min_m: float = param(
        1.5, unit="m", gt=0,
        doc="shortest hop the mission plans below planner.d_min_m (recovery hops, the hop into the goal "
            "disk): at 45 deg and 1.62 m/s^2 a 1.5 m hop flies 1.36 s, 9 frames at the default "
            "0.15 s, and vision needs 5 registered (perception.vision.sfm.min_registered, 60 %); on other "
            "bodies the flight time scales as sqrt(d / g)")
    righting: RightingConfig = param(RightingConfig, unit="-",
                                     doc="the righting hop from a rest lying on the shell")


class ScenarioConfig(Section):
    """A complete mission definition."""

    name: str = param("unnamed", unit="name", doc="scenario name (file stem)")
    description: str = param("", unit="text", doc="one-line description")
    seed: int = param(0, unit="-", doc="master seed: terrain and every noise stream derive from it",
                      ge=0, le=MAX_SEED)
    gravity_mps2: float = param(
        1.62, unit="m/s^2", ge=0.1, le=10.0,
        doc="gravity magnitude (lunar by default); the launch calibration is physical over 0.1..10 "
            "(below 0.1 the rover never settles before the push; above ~10 the spring's low-compression "
            "launches leave at wrong elevations)")
    max_hops: int = param(12, unit="hops", doc="hop limit of the mission", ge=1)
    bootstrap_distance_m: float = param(
        4.0, unit="m", doc="length of the first, blind hop toward the goal that yields the first map", gt=0)
    terrain: TerrainConfig = param(TerrainConfig, unit="-", doc="terrain generator")
    start: StartConfig = param(StartConfig, unit="-", doc="rover start")
    goal: GoalConfig = param(GoalConfig, unit="-", doc="goal")
    rover: RoverConfig = param(RoverConfig, unit="-", doc="rover model")
    noise: NoiseConfig = param(NoiseConfig, unit="-", doc="injected execution errors")
    camera: CameraConfig = param(CameraConfig, unit="-", doc="body camera")
    sun: SunConfig = param(SunConfig, unit="-", doc="the light: the sun and its shadows, or the legacy lighting")
    physics: PhysicsConfig = param(PhysicsConfig, unit="-", doc="physics and settling")
    perception: PerceptionConfig = param(PerceptionConfig, unit="-", doc="perception pipeline")
    planner: PlannerConfig = param(PlannerConfig, unit="-", doc="landing-site planner")
    mapping: MapConfig = param(MapConfig, unit="-", doc="the map the planner plans on: last flight or fused")
    mission: MissionConfig = param(MissionConfig, unit="-", doc="the mission as a whole: its preset")

    @model_validator(mode="before")
    @classmethod
    def _apply_preset(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        mission = data.get("mission")
        preset = mission.get("preset", "default") if isinstance(mission, dict) else "default"
        return _under(data, PRESETS[preset]) if preset in PRESETS else data  # an unknown one: the field's error


def _format_error(source: str, err: ValidationError) -> str:
    e = err.errors()[0]
    loc = ".".join(str(p) for p in e["loc"]) or "(top level)"
    ctx = e.get("ctx", {})
    kind = e["type"]
    def num(key: str) -> str:
        v = ctx.get(key)
        return f"{v:g}" if isinstance(v, float) else str(v)

    messages = {
        "greater_than_equal": f"must be >= {num('ge')}",
        "greater_than": f"must be > {num('gt')}",
        "less_than_equal": f"must be <= {num('le')}",
        "less_than": f"must be < {num('lt')}",
        "extra_forbidden": "unknown key",
        "missing": "required field is missing",
        "finite_number": "must be a finite number",
    }
    msg = messages.get(kind, e["msg"].removeprefix("Value error, ") if kind == "value_error" else e["msg"].lower())
    if kind not in messages and "input" in e and not isinstance(e["input"], dict):
        msg += f" (got {e['input']!r})"
    return f"{source}: {loc}: {msg}"


def _parse_value(text: str) -> Any:
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def apply_overrides(data: dict[str, Any], overrides: list[str], source: str = "--set") -> dict[str, Any]:
    """Apply ``a.b.c=value`` strings (values parsed as YAML) to a nested dict, in place."""
    for item in overrides:
        if "=" not in item:
            raise UserError(f"{source}: {item!r}: expected KEY=VALUE, e.g. planner.name=protrusion")
        key, value = item.split("=", 1)
        parts = key.strip().split(".")
        node = data
        for p in parts[:-1]:
            child = node.setdefault(p, {})
            if not isinstance(child, dict):
                raise UserError(f"{source}: {key}: {p} is not a section")
            node = child
        node[parts[-1]] = _parse_value(value)
    return data


def resolve_scenario_path(name_or_path: str) -> Path:
    """A shipped scenario name (``valley-plateau``) or a path to a YAML file."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        if not p.is_file():
            raise UserError(f"{p}: no such scenario file")
        return p
    candidate = SCENARIO_DIR / f"{name_or_path}.yaml"
    if candidate.is_file():
        return candidate
    valid = ", ".join(sorted(x.stem for x in SCENARIO_DIR.glob("*.yaml")))
    raise UserError(f"unknown scenario {name_or_path!r}; valid: {valid} (or a path to a .yaml file)")


def _anchor_dem_path(data: dict[str, Any], folder: Path) -> None:
    """A relative ``terrain.dem.path`` written in a scenario file is relative to that file's folder.

    Only the file's own value: a ``--set`` override stays relative to the working directory.
    """
    dem = (data.get("terrain") or {}).get("dem") if isinstance(data.get("terrain"), dict) else None
    text = dem.get("path") if isinstance(dem, dict) else None
    if not isinstance(text, str):
        return
    p = Path(text).expanduser()
    if not p.is_absolute() and (p.suffix or len(p.parts) > 1) and (folder / p).is_file():
        dem["path"] = str((folder / p).resolve())


def load_scenario(name_or_path: str, overrides: list[str] | None = None) -> ScenarioConfig:
    """Load and validate a scenario; every user mistake becomes a one-line UserError."""
    path = resolve_scenario_path(name_or_path)
    try:
        source = str(path.relative_to(Path.cwd()))
    except ValueError:
        source = str(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UserError(f"{source}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise UserError(f"{source}: cannot read ({exc.strerror or exc})") from None
    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        where = f" (line {line + 1})" if line is not None else ""
        raise UserError(f"{source}: not valid YAML{where}") from None
    if not isinstance(data, dict):
        raise UserError(f"{source}: expected a mapping of sections at the top level")
    data.setdefault("name", path.stem)
    _anchor_dem_path(data, path.parent)
    apply_overrides(data, list(overrides or []))
    return scenario_from_dict(data, source)


def scenario_from_dict(data: dict[str, Any], source: str = "config") -> ScenarioConfig:
    """Validate fields, then the checks that span fields, then the world's resource budget."""
    try:
        cfg = ScenarioConfig.model_validate(data)
    except ValidationError as err:
        raise UserError(_format_error(source, err)) from None
    check_scenario(cfg, source)
    return cfg


def check_scenario(cfg: ScenarioConfig, source: str = "config") -> None:
    """Cross-field rules: a goal away from the start, both on the terrain (EDGE_CLEARANCE_M inside
    its edge, the goal with its whole disk), and a world that fits the memory budget."""
    from hopsim.terrain.budget import check_budget

    half = cfg.terrain.size_m / 2
    sx, sy, gx, gy, r = cfg.start.x_m, cfg.start.y_m, cfg.goal.x_m, cfg.goal.y_m, cfg.goal.radius_m
    if ((gx - sx) ** 2 + (gy - sy) ** 2) ** 0.5 <= r:
        raise UserError(f"{source}: goal.x_m/goal.y_m: the goal ({gx:g}, {gy:g}) is within goal.radius_m "
                        f"({r:g} m) of start.x_m/start.y_m ({sx:g}, {sy:g}); nothing to do")
    if max(abs(sx), abs(sy)) > half - EDGE_CLEARANCE_M:
        raise UserError(f"{source}: start.x_m/start.y_m: ({sx:g}, {sy:g}) must lie {EDGE_CLEARANCE_M:g} m inside "
                        f"the terrain square of terrain.size_m {cfg.terrain.size_m:g} (|x|, |y| <= "
                        f"{half - EDGE_CLEARANCE_M:g})")
    if max(abs(gx), abs(gy)) > half - EDGE_CLEARANCE_M - r:
        raise UserError(f"{source}: goal.x_m/goal.y_m: the goal disk ({gx:g}, {gy:g}) radius goal.radius_m "
                        f"{r:g} must lie {EDGE_CLEARANCE_M:g} m inside the terrain square of terrain.size_m "
                        f"{cfg.terrain.size_m:g} (|x|, |y| <= {half - EDGE_CLEARANCE_M - r:g})")
    check_budget(cfg.terrain, source)


def dump_scenario(cfg: ScenarioConfig) -> str:
    """The resolved config as YAML (round-trips through :func:`scenario_from_dict`)."""
    return yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False)
