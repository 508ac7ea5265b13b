"""Batch throughput: missions per hour at 1 and 2 workers, oracle and vision, and the 2-worker speed-up.

    .venv/bin/python benchmarks/bench_batch.py [--scenario valley-plateau] [--missions 8]
        [--perception oracle,vision] [--workers 1,2] [--set KEY=VALUE ...] [--fake-work S]

Every configuration runs the same seeds (0..missions-1) with the ``normal`` planner, artefacts off,
so only the worker count differs. ``--fake-work S`` replaces the mission by S seconds of pure-Python
CPU work (runner overhead and scaling without MuJoCo). The speed-up target is >= 1.8x at 2 workers:
it needs 2 idle cores and missions of similar length (more missions even out the tail).
"""

from __future__ import annotations

import argparse
import functools
import os
import tempfile
import time
from pathlib import Path

TARGET_SPEEDUP = 1.8


def run_one(scenario: str, perception: str, workers: int, n: int, overrides: list[str], fake_work: float | None,
            root: Path) -> tuple[float, dict[str, int]]:
    from hopsim.batch.runner import run_batch
    from hopsim.testing import fakes

    fn = functools.partial(fakes.busy_mission, work_s=fake_work) if fake_work else None
    out = root / f"{perception}-w{workers}"
    t0 = time.perf_counter()
    s = run_batch([scenario], "normal", f"0-{n - 1}", perception=perception, workers=workers, out=out,
                  overrides=overrides, save_artifacts=False, progress=False, mission_fn=fn,
                  valid_planners=["normal"] if fake_work else None)
    return time.perf_counter() - t0, s.statuses


def warm_up(scenario: str, n: int, overrides: list[str], fake_work: float | None, root: Path) -> None:
    """Untimed: generate (disk-cache) every seed's terrain and start the forkserver with its preload.

    Otherwise the first configuration alone pays terrain generation, the GL probe and the imports.
    """
    from hopsim.config import load_scenario

    if not fake_work:
        from hopsim.terrain.generators import generate_terrain

        for seed in range(n):
            cfg = load_scenario(scenario, [*overrides, f"seed={seed}"])
            generate_terrain(cfg.terrain, cfg.seed)
    run_one(scenario, "oracle", 1, 1, [*overrides, "max_hops=1"], fake_work, root / "warmup")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="valley-plateau")
    ap.add_argument("--missions", type=int, default=8)
    ap.add_argument("--perception", default="oracle,vision")
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--fake-work", type=float, default=None, metavar="S")
    args = ap.parse_args()
    workers = [int(w) for w in args.workers.split(",")]
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp:
        warm_up(args.scenario, args.missions, args.overrides, args.fake_work, Path(tmp))
        for perception in args.perception.split(","):
            base = None
            for w in workers:
                wall, statuses = run_one(args.scenario, perception, w, args.missions, args.overrides,
                                         args.fake_work, Path(tmp))
                mph = args.missions / wall * 3600
                base = base or (mph if w == workers[0] else None)
                rows.append((perception, w, args.missions, wall, mph, mph / base if base else float("nan"),
                             statuses))
    print(f"\nscenario {args.scenario}, {os.cpu_count()} CPUs"
          + (f", fake work {args.fake_work:g} s/mission" if args.fake_work else "")
          + (f", --set {' '.join(args.overrides)}" if args.overrides else ""))
    print("| perception | workers | missions | wall s | missions/h | speed-up | statuses |")
    print("|---|---|---|---|---|---|---|")
    for p, w, n, wall, mph, su, st in rows:
        print(f"| {p} | {w} | {n} | {wall:.1f} | {mph:.0f} | {su:.2f}x | "
              f"{', '.join(f'{k} {v}' for k, v in sorted(st.items()))} |")
    bad = [r for r in rows if r[1] == 2 and r[5] < TARGET_SPEEDUP]
    if bad:
        print(f"\nspeed-up below {TARGET_SPEEDUP}x at 2 workers for: {', '.join(r[0] for r in bad)} "
              "(are 2 cores idle?)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
