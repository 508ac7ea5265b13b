"""Soak: a batch of real one-hop missions, killed at random (the batch process or one of its mission
processes, SIGKILL) and resumed until it completes; then every mission must be in the store exactly
once, with a readable record.json that agrees with its row (issue 25, item 6).

    python benchmarks/soak_batch.py --out /tmp/runs/soak --seeds 0-49 --json benchmarks/results/soak.json

The grid is 5 scenarios x 2 planners x the seeds (500 missions at 0-49), oracle, ``max_hops=1``, no
artefacts, 2 workers. Kills come at uniform random times in ``--kill-every`` seconds (seeded by
``--seed``); a killed mission process is recorded ``crashed`` by the batch (as a dead worker is), and the
soak's last pass runs ``--retry-failed`` so that those run again. A resume after killing the batch
itself needs no flag: missions it interrupted were never stored.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from hopsim.version import code_version

ROOT = Path(__file__).resolve().parents[1]  # the checkout whose hopsim the batches run
SCENARIOS = ("flat-rocky", "rolling-hills", "valley-plateau", "crater-field", "mars-hirise")
PLANNERS = ("normal", "protrusion")


def _kids(pid: int) -> list[int]:
    try:
        return [int(k) for k in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _mission_pids(batch_pid: int) -> list[int]:
    """The batch's mission processes: the children of its forkserver (they share its command line)."""
    out = []
    for child in _kids(batch_pid):
        try:
            cmd = Path(f"/proc/{child}/cmdline").read_bytes()
        except OSError:
            continue
        if b"forkserver" in cmd:
            out += _kids(child)
    return out


def _command(args: argparse.Namespace, retry: bool) -> list[str]:
    cmd = [sys.executable, "-m", "hopsim.cli", "batch", *SCENARIOS, "--planners", ",".join(PLANNERS),
           "--seeds", args.seeds, "--workers", str(args.workers), "--set", "max_hops=1",
           "--no-artifacts", "--no-progress", "--out", str(args.out)]
    return [*cmd, "--retry-failed"] if retry else cmd


def _check(out: Path, n_expected: int) -> dict[str, object]:
    """Every mission once in the store, its record on disk readable and agreeing with the row."""
    con = sqlite3.connect(out / "results.sqlite")
    rows = con.execute("SELECT scenario, planner, seed, status FROM missions").fetchall()
    con.close()
    keys = [r[:3] for r in rows]
    bad = []
    for scen, planner, seed, status in rows:
        path = out / "missions" / scen / planner / f"seed_{seed}" / "record.json"
        try:
            rec = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            bad.append(f"{path}: {type(exc).__name__}")
            continue
        if (rec.get("scenario"), rec.get("planner"), rec.get("seed"), rec.get("status")) != (scen, planner, seed,
                                                                                                status):
            bad.append(f"{path}: record and store disagree")
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r[3]] = statuses.get(r[3], 0) + 1
    return {"missions_in_store": len(rows), "distinct": len(set(keys)), "expected": n_expected,
            "unreadable_or_disagreeing": bad[:20], "n_bad": len(bad), "statuses": statuses}


def page_entry(r: dict[str, Any]) -> dict[str, Any]:
    """The soak's result as a results-page file (scripts/results_page.py)."""
    ok = r["missions_in_store"] == r["distinct"] == r["expected"] and not r["n_bad"]
    statuses = ", ".join(f"{k} {v}" for k, v in sorted(r["statuses"].items()))
    return {
        "order": 6, "title": "Soak: a batch killed at random and resumed to completion",
        "summary": (f"{r['expected']} one-hop missions, {r['kills']['batch']} SIGKILLs of the batch and "
                    f"{r['kills']['mission']} of its mission processes over {r['passes']} passes: "
                    + ("every mission in the store exactly once with a readable record that agrees with it"
                       if ok else f"FAILED: {r['missions_in_store']} rows, {r['distinct']} distinct, "
                       f"{r['n_bad']} bad records") + "."),
        "command": "python " + r["command"], "seeds": r["grid"].split("--seeds ")[1].split()[0],
        "code_version": r["code_version"], "date": r["date"], "machine": r.get("machine", "AMD EPYC, 2 cores"),
        "provenance": "measured with the command above (the batch's own processes; kill times seeded)",
        "columns": ["figure", "value"],
        "rows": [["missions in the grid", str(r["expected"])], ["rows in the store", str(r["missions_in_store"])],
                 ["distinct missions", str(r["distinct"])], ["unreadable or disagreeing records", str(r["n_bad"])],
                 ["batch processes killed", str(r["kills"]["batch"])],
                 ["mission processes killed (recorded crashed, re-run by --retry-failed)", str(r["kills"]["mission"])],
                 ["passes (batch starts)", str(r["passes"])], ["wall time, s", f"{r['wall_s']:.0f}"],
                 ["statuses at the end", statuses]],
        "readme_rows": [],
        "notes": [f"Grid: {r['grid']}"],
        "raw": r,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("/tmp/runs/soak"))
    ap.add_argument("--seeds", default="0-49")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--kill-every", type=float, nargs=2, default=(3.0, 25.0), metavar=("MIN_S", "MAX_S"))
    ap.add_argument("--seed", type=int, default=0, help="seed of the kill schedule")
    ap.add_argument("--json", type=Path, default=None, help="the result file for the results page")
    ap.add_argument("--from-raw", type=Path, default=None, metavar="RAW",
                    help="write --json from a soak's printed result (no missions)")
    args = ap.parse_args()
    if args.from_raw:
        result = json.loads(args.from_raw.read_text())
        args.json.write_text(json.dumps(page_entry(result), indent=1, ensure_ascii=False) + "\n")
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    lo, hi = (int(x) for x in args.seeds.split("-"))
    n_expected = len(SCENARIOS) * len(PLANNERS) * (hi - lo + 1)
    rng = random.Random(args.seed)
    kills = {"batch": 0, "mission": 0}
    passes, t0 = 0, time.perf_counter()
    log = open(args.out.parent / f"{args.out.name}.soak.log", "a", encoding="utf-8")  # noqa: SIM115
    while True:  # one pass: a batch, killed at random moments, until it completes or is killed itself
        passes += 1
        proc = subprocess.Popen(_command(args, retry=False), stdout=log, stderr=log, cwd=ROOT)
        while True:
            try:
                proc.wait(rng.uniform(*args.kill_every))
                break
            except subprocess.TimeoutExpired:
                missions = _mission_pids(proc.pid)
                if missions and rng.random() < 0.7:
                    os.kill(rng.choice(missions), signal.SIGKILL)
                    kills["mission"] += 1
                    continue
                proc.send_signal(signal.SIGKILL)
                proc.wait()
                kills["batch"] += 1
                break
        if proc.returncode == 0:
            break
    final = subprocess.run(_command(args, retry=True), capture_output=True, text=True, cwd=ROOT)
    assert final.returncode == 0, final.stderr[-2000:]
    result = {"date": dt.date.today().isoformat(), "code_version": code_version(), "command": " ".join(sys.argv),
              "grid": " ".join(_command(args, False)), "passes": passes, "kills": kills,
              "wall_s": round(time.perf_counter() - t0, 1),
              "final_pass": final.stdout.strip().splitlines()[-1], **_check(args.out, n_expected)}
    print(json.dumps(result, indent=1))
    if args.json:
        args.json.write_text(json.dumps(page_entry(result), indent=1, ensure_ascii=False) + "\n")
    ok = (result["missions_in_store"] == result["distinct"] == n_expected and not result["n_bad"]
          and "crashed" not in result["statuses"])
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
