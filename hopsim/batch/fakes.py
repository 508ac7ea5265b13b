"""Stand-in mission functions with the real record schema, for tests and runner benchmarks.

They live in the package (not in tests/) because worker processes and Ray workers must import
them by name. Everything is a pure function of (scenario, seed, planner): the "terrain" and the
injected noise depend on (scenario, seed) only, as in the real mission, and the outcome also on
the planner, so paired comparisons have something to find.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np

from hopsim.config import ScenarioConfig, dump_scenario

# Per-planner success probability of the fake (so compare/McNemar see a real difference).
FAKE_SKILL = {"normal": 0.8, "protrusion": 0.5, "blind": 0.3}
FAKE_FAILURES = ("collision", "unsafe_landing", "tipped", "no_safe_target", "max_hops")


def _stable(*parts: object) -> int:
    return int.from_bytes(hashlib.sha256("/".join(map(str, parts)).encode()).digest()[:8], "little")


def fake_record(cfg: ScenarioConfig) -> dict[str, Any]:
    """A deterministic record in the mission schema."""
    world = np.random.default_rng(_stable(cfg.name, cfg.seed, "world"))  # planner-independent
    luck = np.random.default_rng(_stable(cfg.name, cfg.seed, cfg.planner.name, "luck"))
    start = np.array([cfg.start.x_m, cfg.start.y_m, 0.0])
    goal = np.array([cfg.goal.x_m, cfg.goal.y_m])
    terrain_hash = hashlib.sha256(f"{cfg.name}/{cfg.terrain.model_dump_json()}/{cfg.seed}".encode()).hexdigest()
    success = luck.random() < FAKE_SKILL.get(cfg.planner.name, 0.5)
    n_hops = int(luck.integers(3, min(cfg.max_hops, 8) + 1))
    pos, hops = start.copy(), []
    total = float(np.linalg.norm(goal - start[:2]))
    reach = 1.0 if success else float(luck.uniform(0.1, 0.8))
    for k in range(n_hops):
        noise = world.normal(size=4)  # one draw per hop whatever the planner: the pairing invariant
        nxt = start.copy()
        nxt[:2] = start[:2] + (goal - start[:2]) * reach * (k + 1) / n_hops
        nxt[2] = 0.3 * math.sin(nxt[0] / 3.0)
        traj = [[0.05 * i, *(pos + (nxt - pos) * i / 10 + np.array([0, 0, 2.0 * math.sin(math.pi * i / 10)])),
                 1.0, 0.0, 0.0, 0.0] for i in range(11)]
        last = k == n_hops - 1
        outcome = "ok" if success or not last else str(luck.choice(FAKE_FAILURES))
        hops.append({
            "index": k, "start_true": pos.tolist(), "start_estimate": (pos + 0.01 * noise[:3]).tolist(),
            "target": nxt.tolist(), "heading_deg": float(np.degrees(np.arctan2(*(nxt - pos)[1::-1]))),
            "launch_angle_deg": 45.0, "speed_commanded": 1.5, "speed_actual": 1.5 + 0.05 * noise[3],
            "touchdown_true": nxt.tolist(), "rest_true": nxt.tolist(),
            "rest_estimate": (nxt + np.array([0.1 * noise[0], 0.1 * noise[1], 0.0])).tolist(), "outcome": outcome,
            "timing_s": {"plan": 0.01, "perception": 0.02}, "trajectory": traj,
            "plan": {"score": float(luck.random())}, "perception": {"n_points": 1000 + k},
            "noise": {"speed_error_mps": float(noise[3]), "tilt_rad": float(noise[0])},
        })
        pos = nxt
    final = float(np.linalg.norm(goal - pos[:2]))
    status = "reached_goal" if success else hops[-1]["outcome"]
    return {
        "status": status, "scenario": cfg.name, "planner": cfg.planner.name, "perception": cfg.perception.mode,
        "seed": cfg.seed, "goal": goal.tolist(), "start": start.tolist(), "final_distance_to_goal": final,
        "progress_m": total - final, "n_hops": n_hops, "wall_time_s": 0.0, "terrain_hash": terrain_hash,
        "hops": hops,
    }


def fake_mission(cfg: ScenarioConfig, out_dir: Path, *, save_artifacts: bool = True,
                 delay_s: float = 0.0) -> dict[str, Any]:
    """Write config.yaml and record.json like the real mission, optionally taking ``delay_s``."""
    t0 = time.perf_counter()
    if delay_s:
        time.sleep(delay_s)
    rec = fake_record(cfg)
    rec["wall_time_s"] = time.perf_counter() - t0
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "config.yaml").write_text(dump_scenario(cfg))
    if save_artifacts:
        (out_dir / "hop_00").mkdir(exist_ok=True)
    (out_dir / "record.json").write_text(json.dumps(rec))
    return rec


def crashing_mission(cfg: ScenarioConfig, out_dir: Path, *, save_artifacts: bool = True) -> dict[str, Any]:
    """Raises on seeds ≡ 1 (mod 3), otherwise behaves like :func:`fake_mission`."""
    if cfg.seed % 3 == 1:
        raise RuntimeError(f"fake crash on seed {cfg.seed}")
    return fake_mission(cfg, out_dir, save_artifacts=save_artifacts)


def hanging_mission(cfg: ScenarioConfig, out_dir: Path, *, save_artifacts: bool = True) -> dict[str, Any]:
    """Never returns on seed 1 (the executor must kill it at the wall-time limit)."""
    if cfg.seed == 1:
        while True:
            time.sleep(0.1)
    return fake_mission(cfg, out_dir, save_artifacts=save_artifacts)


def segfault_mission(cfg: ScenarioConfig, out_dir: Path, *, save_artifacts: bool = True) -> dict[str, Any]:
    """Its process dies by a signal on seed 2 (what a MuJoCo/GL crash looks like)."""
    if cfg.seed == 2:
        os.kill(os.getpid(), signal.SIGKILL)
    return fake_mission(cfg, out_dir, save_artifacts=save_artifacts)


def busy_mission(cfg: ScenarioConfig, out_dir: Path, *, save_artifacts: bool = True,
                 work_s: float = 1.0) -> dict[str, Any]:
    """Burns ``work_s`` of CPU (pure Python) before writing the fake record: for scaling benchmarks."""
    t_end = time.process_time() + work_s
    x = 0.0
    while time.process_time() < t_end:
        for i in range(10_000):
            x += math.sqrt(i)
    return fake_mission(cfg, out_dir, save_artifacts=save_artifacts)
