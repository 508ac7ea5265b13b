"""Memory of the fused map over a 12-hop mission (issue 23, item 7), from the mission's own record.

    python benchmarks/bench_map_memory.py [--out runs/map-memory] [--json benchmarks/results/fused_map_memory.json]

Runs (or reads, when RUN/record.json exists) one oracle mission on valley-plateau stretched so that it takes
12 hops (a 130 m terrain, the goal 62 m away), with mapping.mode=fused, and prints the fused map's points and
bytes after each hop (the record's perception metrics map_points / map_bytes / map_hops: what the map holds
when the next hop is planned) against the documented bound (mapping.max_points x BYTES_PER_POINT).
"""

from __future__ import annotations

import argparse
import datetime
import json
import subprocess
import sys
from pathlib import Path

SETTINGS = ["mapping.mode=fused", "max_hops=12", "terrain.size_m=130", "goal.x_m=62", "goal.radius_m=1.0"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("runs/map-memory"))
    ap.add_argument("--json", type=Path, help="write the result file the results page renders")
    args = ap.parse_args()
    record_path = args.out / "record.json"
    if not record_path.is_file():
        cmd = [sys.executable, "-m", "hopsim.cli", "run", "valley-plateau", "--no-artifacts"]
        for s in SETTINGS:
            cmd += ["--set", s]
        subprocess.run([*cmd, "--out", str(args.out)], check=True)
    from hopsim.config import load_scenario
    from hopsim.mapping.fused import BYTES_PER_POINT

    rec = json.loads(record_path.read_text())
    cfg = load_scenario("valley-plateau", SETTINGS).mapping
    bound_mb = cfg.max_points * BYTES_PER_POINT / 1e6
    rows = []
    for hop in rec["hops"]:
        p = hop.get("perception") or {}
        if p.get("map_points") is None:
            continue
        rows.append([str(hop["index"]), f"{p['map_points']:,}", f"{p['map_bytes'] / 1e6:.1f}", str(p["map_hops"])])
    for r in rows:
        print(" | ".join(r))
    last, peak = rows[-1], max(rows, key=lambda r: float(r[2]))
    print(f"after hop {last[0]}: {last[2]} MB; peak {peak[2]} MB after hop {peak[0]}; bound {bound_mb:.0f} MB")
    if args.json:
        out = {
            "order": 8, "title": "Memory of the fused map over a 12-hop mission (oracle)",
            "summary": (f"{rec['n_hops']} hops, {rec['status']}: the map held {last[1]} points ({last[2]} MB) when the "
                        f"last hop was planned, at most {peak[2]} MB (after hop {peak[0]}); the window of "
                        f"{cfg.window_m:g} m around the rover drops what lies behind it, and mapping.max_points "
                        f"({cfg.max_points:,}) bounds it at {bound_mb:.0f} MB (tests/test_mapping.py checks the "
                        "bound)."),
            "command": f"python benchmarks/bench_map_memory.py --out {args.out} --json {args.json}",
            "seeds": "valley-plateau seed 0 (terrain 130 m, goal 62 m away, max_hops 12)",
            "code_version": rec["code_version"], "date": datetime.date.today().isoformat(),
            "machine": rec.get("machine", {}).get("cpu_model", "unknown"),
            "provenance": "measured with the command above (the mission's record)",
            "columns": ["after hop", "points", "MB", "flights in the map"], "rows": rows, "readme_rows": [],
            "notes": [f"Bytes: {BYTES_PER_POINT} per point (position, normal, colour in float64; hop, observation "
                      "count and σ) as hopsim.mapping.fused.FusedMap.nbytes counts them."],
        }
        args.json.write_text(json.dumps(out, indent=2, ensure_ascii=False) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
