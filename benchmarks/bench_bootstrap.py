"""How often does the blind bootstrap hop end the mission, against its length? (issues 23, 24)

    python benchmarks/bench_bootstrap.py --seeds 200-239 --distances 4 3 2.5 2 [--scenarios ...] \\
        [--workers 2] [--json benchmarks/results/bootstrap_hop.json]

The first hop of every mission is blind: there is no map yet, so the rover hops
``bootstrap_distance_m`` straight at the goal to film its first one. On seeds 100-119 of the nine shipped
scenarios it ended 16 of the normal planner's 53 failed oracle missions (collision 14, tipped 2).

Per (scenario, seed) this builds the mission's world once and flies only that first hop, exactly as
``hopsim run`` does (the same start, noise streams, IMU attitude, blind plan and execution; no camera),
once per ``--distances`` from the same start with the same draws (common random numbers: the arms differ
only in the hop's length). At the scenario's own distance its outcome is the mission's hop 0 outcome.
Ground truth and the simulator only: this measures the hop, it is no mission; whether a shorter first
map costs the later hops more than the saved first hops gain is for missions to show.
"""

from __future__ import annotations

import hopsim  # noqa: F401  # before numpy: it pins numpy's SIMD dispatch (hopsim/dispatch.py)

# isort: split

import argparse
import json
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from hopsim.batch.spec import parse_seeds
from hopsim.batch.stats import mcnemar_exact, wilson_interval
from hopsim.config import load_scenario
from hopsim.machine import machine_facts
from hopsim.perception.cloud import PointCloud
from hopsim.status import LANDED

SCENARIOS = ("flat-rocky", "rolling-hills", "valley-plateau", "crater-field", "terraced-hill", "crater-exit",
             "mesa-goal", "mars-hirise", "apollo15")


def bootstrap_outcomes(scenario: str, seed: int, distances: list[float],
                       overrides: tuple[str, ...] = ()) -> dict[str, Any]:
    """The blind first hop of (scenario, seed) flown at each distance from the mission's start: its outcome,
    where it came to rest (m, true) and how far from the start."""
    from hopsim.mission.execute import build_mission_world, execute_plan, start_estimator
    from hopsim.mission.noise import NoiseStreams
    from hopsim.planning.planners.blind import BlindPlanner
    from hopsim.sim.aim import sensed_launch_attitude
    from hopsim.sim.stance import place_rover

    cfg = load_scenario(scenario, [*overrides, f"seed={seed}"])
    mw = build_mission_world(cfg, with_texture=False)
    world = mw.world
    heading = np.deg2rad(cfg.start.heading_deg)
    goal = np.array([cfg.goal.x_m, cfg.goal.y_m])
    blind = BlindPlanner(cfg.planner, mw.ctx)
    out: dict[str, Any] = {"scenario": scenario, "seed": seed, "outcomes": {}, "rest_m": {}, "rest_true": {}}
    for d in distances:
        place_rover(world, cfg.start.x_m, cfg.start.y_m, heading)  # as the mission starts (loop._start)
        streams = NoiseStreams(cfg.seed, cfg.noise)
        estimator = start_estimator(world, cfg, streams.imu_rng(), heading)
        estimate = world.cog_position().copy()
        ground = estimate - np.array([0.0, 0.0, world.standing_cog_height])
        attitude = sensed_launch_attitude(world, estimator)
        plan = blind.plan(PointCloud.empty(), ground, goal, attitude=attitude, distance=d)
        ex = execute_plan(world, None, plan, estimate, streams.draw(), streams, estimator, attitude, cfg,
                          mw.max_speed_mps, mw.judge_slope)
        rest = np.asarray(ex.hop.rest_true, float)
        out["outcomes"][f"{d:g}"] = ex.hop.outcome
        out["rest_m"][f"{d:g}"] = float(np.hypot(*(rest[:2] - ground[:2])))
        out["rest_true"][f"{d:g}"] = rest.tolist()
    return out


def _job(args: tuple[str, int, list[float]]) -> dict[str, Any]:
    return bootstrap_outcomes(*args)


def summarise(results: list[dict], distances: list[float]) -> tuple[list[str], list[list[str]]]:
    """Per distance: hops that ended the mission (Wilson 95 %), by outcome, and McNemar p against the first."""
    keys = [f"{d:g}" for d in distances]
    failed = {k: [r["outcomes"][k] != LANDED for r in results] for k in keys}
    rows = []
    for k in keys:
        n_fail = sum(failed[k])
        lo, hi = wilson_interval(n_fail, len(results))
        causes = Counter(r["outcomes"][k] for r in results if r["outcomes"][k] != LANDED)
        b = sum(x and not y for x, y in zip(failed[keys[0]], failed[k], strict=True))  # baseline fails, arm not
        c = sum(y and not x for x, y in zip(failed[keys[0]], failed[k], strict=True))
        p = "–" if k == keys[0] else f"{mcnemar_exact(b, c).p_value:.3g} ({b}/{c})"
        rest = float(np.median([r["rest_m"][k] for r in results]))
        rows.append([f"{k} m", f"{n_fail}/{len(results)} ({100 * lo:.1f}–{100 * hi:.1f} %)",
                     ", ".join(f"{o} {n}" for o, n in sorted(causes.items())) or "–", p, f"{rest:.2f}"])
    return ["bootstrap distance", "hops ending the mission", "by outcome", "McNemar p (saved/lost)",
            "median rest distance m"], rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", required=True, help="terrain seeds, e.g. 200-239")
    ap.add_argument("--distances", type=float, nargs="+", default=[4.0, 3.0, 2.5, 2.0],
                    help="bootstrap lengths (m), the baseline first")
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path, help="write the result file the results page renders")
    ap.add_argument("--per-hop", type=Path, help="write every (scenario, seed)'s outcomes here (JSON)")
    ap.add_argument("--order", type=int, default=21, help="the result file's place on the page")
    ap.add_argument("--summary", default="", help="the result file's summary line")
    ap.add_argument("--note", action="append", default=[], help="a note under the table")
    ap.add_argument("--load", type=Path, help="summarise a --per-hop file of an earlier run instead of flying")
    args = ap.parse_args()
    if args.load:
        results = json.loads(args.load.read_text())
    else:
        jobs = [(s, seed, args.distances) for s in args.scenarios for seed in parse_seeds(args.seeds)]
        with ProcessPoolExecutor(args.workers) as pool:
            results = list(pool.map(_job, jobs))
    columns, rows = summarise(results, args.distances)
    print("| " + " | ".join(columns) + " |\n|" + "---|" * len(columns))
    for r in rows:
        print("| " + " | ".join(r) + " |")
    if args.per_hop:
        args.per_hop.write_text(json.dumps(results, indent=1) + "\n")
    if args.json:
        _write(args, columns, rows)


def _write(args: argparse.Namespace, columns: list[str], rows: list[list[str]]) -> None:
    import datetime

    from hopsim.version import code_version

    scen = "all nine shipped scenarios" if list(args.scenarios) == list(SCENARIOS) else ", ".join(args.scenarios)
    out = {
        "order": args.order, "readme": False,
        "title": "The blind bootstrap hop: how often it ends the mission, against its length (no map, oracle)",
        "summary": args.summary,
        "command": f"python benchmarks/bench_bootstrap.py --seeds {args.seeds} --distances "
                   + " ".join(f"{d:g}" for d in args.distances)
                   + ("" if list(args.scenarios) == list(SCENARIOS) else " --scenarios " + " ".join(args.scenarios)),
        "seeds": f"{scen}, seeds {args.seeds}", "code_version": code_version(),
        "date": datetime.date.today().isoformat(), "machine": machine_facts()["cpu_model"],
        "provenance": "measured with the command above", "columns": columns, "rows": rows,
        "notes": ["Each (scenario, seed) flies its first hop once per length from the same start with the same "
                  "noise draws; p: exact McNemar against the first length, seeds whose hop failed only at the "
                  "first / only at this one.", *args.note],
    }
    args.json.write_text(json.dumps(out, indent=2, ensure_ascii=False) + "\n")


if __name__ == "__main__":
    main()
