"""What a batch is: the scenario × planner × seed grid, parsed and validated from plain arguments.

Every user mistake (bad seed range, unknown planner or scenario, bad ``--set``) becomes a one-line
:class:`~hopsim.errors.UserError` *before* any mission starts, so a typo never costs a worker slot.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from hopsim.errors import UserError
from hopsim.status import EXECUTORS, LOCAL_EXECUTOR, ORACLE, PERCEPTION_MODES

__all__ = ["PERCEPTION_MODES"]  # re-exported from hopsim.status, the one vocabulary
DEFAULT_TIMEOUT_S = 1800.0  # one mission; a vision mission of 12 hops takes minutes, not half an hour

_RANGE = re.compile(r"^(\d+)\s*-\s*(\d+)$")
_NAME_SAFE = re.compile(r"[^A-Za-z0-9_.+-]+")


def parse_seeds(text: str) -> list[int]:
    """``"0-99"``, ``"7"``, ``"0,3,9"`` or ``"0-4,10-14"`` -> sorted unique seeds (inclusive ranges)."""
    seeds: set[int] = set()
    parts = [p.strip() for p in str(text).split(",")]
    if not text or not any(parts):
        raise UserError("--seeds: empty; expected e.g. 0-99, 7 or 0,3,9")
    for part in parts:
        if not part:
            continue
        if part.isdigit():
            seeds.add(int(part))
            continue
        m = _RANGE.match(part)
        if not m:
            raise UserError(f"--seeds: {part!r}: expected N or A-B with integers A <= B (e.g. 0-99)")
        lo, hi = int(m.group(1)), int(m.group(2))
        if lo > hi:
            raise UserError(f"--seeds: {part!r}: range start {lo} is greater than its end {hi}")
        seeds.update(range(lo, hi + 1))
    return sorted(seeds)


def format_seeds(seeds: Sequence[int]) -> str:
    """The compact inverse of :func:`parse_seeds` (``[0,1,2,5]`` -> ``"0-2,5"``)."""
    out: list[str] = []
    s = sorted(set(seeds))
    i = 0
    while i < len(s):
        j = i
        while j + 1 < len(s) and s[j + 1] == s[j] + 1:
            j += 1
        out.append(str(s[i]) if i == j else f"{s[i]}-{s[j]}")
        i = j + 1
    return ",".join(out)


def parse_list(text: str | Sequence[str], what: str) -> list[str]:
    """A comma-separated list (or a list of such strings), order kept, duplicates dropped."""
    items = [text] if isinstance(text, str) else list(text)
    names: list[str] = []
    for item in items:
        for name in str(item).split(","):
            name = name.strip()
            if name and name not in names:
                names.append(name)
    if not names:
        raise UserError(f"--{what}: empty list")
    return names


def check_planners(planners: Iterable[str], valid: Sequence[str] | None = None) -> None:
    if valid is not None:
        for p in planners:
            if p not in valid:
                raise UserError(f"unknown planner {p!r}; valid: {', '.join(sorted(valid))}")
        return
    from hopsim.planning.factory import planner_factory

    for p in planners:
        planner_factory(p)  # one-line UserError for an unknown or broken planner


def scenario_label(name_or_path: str) -> str:
    """The name a scenario gets in paths and tables: a shipped name, or a YAML file's stem."""
    p = Path(name_or_path)
    return p.stem if p.suffix in (".yaml", ".yml") else name_or_path


def overrides_digest(overrides: Sequence[str]) -> str:
    return hashlib.sha1("\n".join(overrides).encode()).hexdigest()[:8]


def default_run_dir(scenarios: Sequence[str], planners: Sequence[str], seeds: Sequence[int],
                    perception: str, overrides: Sequence[str] = ()) -> Path:
    """``runs/batch-<scenarios>-<planners>-s<seeds>-<perception>[-<hash of --set>]``.

    The ``--set`` hash keeps runs with different settings apart (resume would otherwise mix them).
    """
    scen = "+".join(scenario_label(s) for s in scenarios)
    parts = ["batch", scen, "+".join(planners), "s" + format_seeds(seeds), perception]
    if overrides:
        parts.append(overrides_digest(overrides))
    name = _NAME_SAFE.sub("_", "-".join(parts))
    if len(name) > 120:  # long scenario lists: keep the name readable and unique
        name = name[:100] + "-" + hashlib.sha1(name.encode()).hexdigest()[:8]
    return Path("runs") / name


@dataclass(frozen=True, order=True)
class MissionKey:
    """One cell of the grid. The perception mode is fixed per run directory (see the store)."""

    scenario: str  # label (shipped name or file stem)
    planner: str
    seed: int

    def rel_dir(self) -> Path:
        return Path("missions") / self.scenario / self.planner / f"seed_{self.seed}"


@dataclass(frozen=True)
class BatchSpec:
    """A validated batch request (all plain values, so it pickles to workers and Ray)."""

    scenarios: tuple[str, ...]  # names or YAML paths, as given
    planners: tuple[str, ...]
    seeds: tuple[int, ...]
    perception: str = ORACLE
    overrides: tuple[str, ...] = ()  # --set k=v, applied before seed/planner/perception
    workers: int = 1
    executor: str = LOCAL_EXECUTOR
    timeout_s: float = DEFAULT_TIMEOUT_S  # wall-time limit of one mission, s
    address: str | None = None  # Ray cluster address (None: start a local instance)
    run_dir: Path = field(default_factory=lambda: Path("runs"))
    save_artifacts: bool = True
    retry_failed: bool = False  # re-run missions recorded as crashed/timeout on resume

    @property
    def labels(self) -> dict[str, str]:
        return {s: scenario_label(s) for s in self.scenarios}

    def grid(self) -> list[MissionKey]:
        """Grid order: seed-major, so paired results (same seed, every planner) finish together."""
        return [MissionKey(scenario_label(s), p, seed)
                for seed in self.seeds for s in self.scenarios for p in self.planners]


def make_spec(scenarios: Sequence[str], planners: str | Sequence[str], seeds: str | Sequence[int], *,
              perception: str = ORACLE, overrides: Sequence[str] = (), workers: int = 1,
              executor: str = LOCAL_EXECUTOR, timeout_s: float = DEFAULT_TIMEOUT_S, address: str | None = None,
              run_dir: str | Path | None = None, save_artifacts: bool = True, retry_failed: bool = False,
              valid_planners: Sequence[str] | None = None) -> BatchSpec:
    """Validate plain CLI-style arguments into a :class:`BatchSpec` (raises UserError)."""
    from hopsim.config import resolve_scenario_path

    scen = parse_list(list(scenarios), "scenarios") if scenarios else []
    if not scen:
        raise UserError("batch: give at least one scenario (e.g. valley-plateau)")
    for s in scen:
        resolve_scenario_path(s)  # raises the config module's one-line error
    labels = [scenario_label(s) for s in scen]
    if len(set(labels)) != len(labels):
        raise UserError(f"batch: two scenarios share the name {labels}; rename one of the files")
    plan = parse_list(planners, "planners")
    check_planners(plan, valid_planners)
    seed_list = parse_seeds(seeds) if isinstance(seeds, str) else sorted({int(s) for s in seeds})
    if not seed_list or min(seed_list) < 0:
        raise UserError("--seeds: seeds must be non-negative integers")
    if perception not in PERCEPTION_MODES:
        raise UserError(f"--perception: unknown mode {perception!r}; valid: {', '.join(PERCEPTION_MODES)}")
    if executor not in EXECUTORS:
        raise UserError(f"--executor: unknown executor {executor!r}; valid: {', '.join(EXECUTORS)}")
    if workers < 1:
        raise UserError(f"--workers: must be >= 1 (got {workers})")
    if not timeout_s > 0:
        raise UserError(f"--timeout: must be > 0 seconds (got {timeout_s})")
    for o in overrides:
        if "=" not in o:
            raise UserError(f"--set: {o!r}: expected KEY=VALUE, e.g. max_hops=8")
        key = o.split("=", 1)[0].strip()
        if key in ("seed", "planner.name", "perception.mode"):
            raise UserError(f"--set {key}: use --seeds/--planners/--perception instead")
    out = Path(run_dir) if run_dir else default_run_dir(scen, plan, seed_list, perception, overrides)
    return BatchSpec(tuple(scen), tuple(plan), tuple(seed_list), perception, tuple(overrides), workers,
                     executor, float(timeout_s), address, out, save_artifacts, retry_failed)


def mission_overrides(spec: BatchSpec, key: MissionKey) -> list[str]:
    """The overrides that turn a scenario file into this cell's config (user's --set first)."""
    return [*spec.overrides, f"seed={key.seed}", f"planner.name={key.planner}",
            f"perception.mode={spec.perception}"]
