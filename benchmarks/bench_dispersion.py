"""The landing-model coverage table: `hopsim dispersion` on a flat plane and every shipped scenario,
at the default confidence and at the paper's 1 σ (p = 0.3935), and a markdown table of the results.

    python benchmarks/bench_dispersion.py [--hops 200] [--workers 2] [--out runs/dispersion]

Each cell is one `hopsim dispersion` command (printed), run in its own process; cells already done
(their dispersion.json exists) are read, not re-run.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

FLAT = ["--set", "terrain.generator=incline", "--set", "terrain.incline.slope_deg=0",
        "--set", "terrain.rocks.density=0"]
CELLS = {"flat plane": ("flat-rocky", FLAT), "flat-rocky": ("flat-rocky", []),
         "rolling-hills": ("rolling-hills", []), "valley-plateau": ("valley-plateau", []),
         "crater-field": ("crater-field", [])}
CONFIDENCES = (0.9, 0.3935)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hops", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="runs/dispersion")
    args = ap.parse_args()
    jobs = []
    for label, (scenario, sets) in CELLS.items():
        for p in CONFIDENCES:
            out = Path(args.out) / f"{label.replace(' ', '_')}-p{p:g}"
            cmd = [sys.executable, "-m", "hopsim.cli", "dispersion", scenario, "--hops", str(args.hops),
                   *sets, "--set", f"planner.ellipse.confidence={p}", "--out", str(out)]
            jobs.append((label, p, out, cmd))

    def run(job: tuple) -> None:
        _, _, out, cmd = job
        if not (out / "dispersion.json").exists():
            print(" ".join(cmd[2:]), flush=True)
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)

    with ThreadPoolExecutor(args.workers) as pool:
        list(pool.map(run, jobs))
    print("| terrain | p | hops | touchdown coverage | 1-σ coverage | rest coverage | bias along / across (m) | "
          "spread along / across (σ) | rest − touchdown p50 / p90 (m) | failed launches |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for label, p, out, _ in jobs:
        s = json.loads((out / "dispersion.json").read_text())["summary"]
        one = s["touchdown_coverage_by_level"]["0.3935"]
        b = s["rest_minus_touchdown_m"]
        print(f"| {label} | {p:g} | {s['n_hops']} | {s['touchdown_coverage']:.3f} | {one:.3f} | "
              f"{s['rest_coverage']:.3f} | {s['bias_along_m']:+.3f} / {s['bias_across_m']:+.3f} | "
              f"{s['std_along_over_sigma']:.2f} / {s['std_across_over_sigma']:.2f} | {b['p50']:.2f} / {b['p90']:.2f} | "
              f"{s['failed_launches']} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
