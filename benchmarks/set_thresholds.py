"""Run the regression batch and record each seed's outcome as the reference in tests/regression/thresholds.yaml.

    python benchmarks/set_thresholds.py [--workers N] [--out RUN_DIR] [--dry-run]
    python benchmarks/set_thresholds.py --from-run RUN_DIR [RUN_DIR ...]   # no new missions

``--from-run`` takes the outcomes from existing run directories (e.g. a comparison that already ran the
batch's cells on the current code) instead of running the batch; every cell of the batch must be in one
of them, and the reference lists every code version they came from.

Re-record after a deliberate change of behaviour (the suite's rules: hopsim.testing.regression). The run
is resumable (same --out) but only for the same code version: results go to RUN_DIR/code-<version>.
Also prints the comparison and the paired "normal not significantly worse than protrusion" test on
the rugged scenarios (exact one-sided McNemar, not_worse_alpha).
"""

from __future__ import annotations

import argparse
import datetime as dt
from pathlib import Path

import yaml

from hopsim.batch.compare import compare_store, format_text
from hopsim.batch.stats import one_sided_worse_p
from hopsim.machine import machine_facts
from hopsim.testing.regression import (
    DEFAULT_FILE,
    load_definition,
    outcomes_from_run,
    reference_from,
    run_definition,
    run_dir_for,
)
from hopsim.version import code_version


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default="runs/regression-reference")
    ap.add_argument("--file", default=str(DEFAULT_FILE))
    ap.add_argument("--dry-run", action="store_true", help="print the reference, do not write the file")
    ap.add_argument("--from-run", nargs="+", default=None, help="record from these run directories instead")
    args = ap.parse_args()
    definition = load_definition(Path(args.file))
    if args.from_run:
        now, versions = {}, set()
        for run in args.from_run:
            o, v = outcomes_from_run(Path(run))
            for scenario, planners in o.items():
                for planner, seeds in planners.items():
                    now.setdefault(scenario, {}).setdefault(planner, {}).update(seeds)
            versions |= v
        outcomes = reference_from(now, definition)
        holes = [f"{s}/{p}" for s, ps in outcomes.items() for p, seeds in ps.items() if "missing" in seeds.values()]
        if holes:
            raise SystemExit(f"--from-run: no results for some seeds of {holes}")
        return _write(args, definition, outcomes, sorted(versions), [str(r) for r in args.from_run])
    version = code_version()
    out = run_definition(definition, run_dir_for(Path(args.out), version), workers=args.workers, progress=True)
    c = compare_store(out)
    print(format_text(c))
    alpha = float(definition.get("not_worse_alpha", 0.05))
    for pr in c.pairs:
        if pr.scenario in definition.get("rugged", []) and (pr.planner_a, pr.planner_b) == ("normal", "protrusion"):
            p = one_sided_worse_p(pr.result.a_only, pr.result.b_only)
            print(f"{pr.scenario}: normal only {pr.result.a_only}, protrusion only {pr.result.b_only}, "
                  f"one-sided p = {p:.3f} -> {'ok' if p >= alpha else 'NORMAL IS SIGNIFICANTLY WORSE'}")
    now, versions = outcomes_from_run(out)
    if versions != {version}:
        raise SystemExit(f"{out}: records of code versions {sorted(versions)}, expected only {version}")
    return _write(args, definition, reference_from(now, definition), [version], [str(out)])


def _write(args: argparse.Namespace, definition: dict, outcomes: dict, versions: list[str], runs: list[str]) -> int:
    if args.dry_run:
        print(yaml.safe_dump({"outcomes": outcomes}, sort_keys=False))
        return 0
    definition.pop("min_success_rate", None)  # the Wilson thresholds this replaced
    definition["reference"] = {"date": dt.date.today().isoformat(), "code_versions": versions,
                               "run_dirs": runs, "machine": machine_facts(), "outcomes": outcomes}
    text = Path(args.file).read_text()
    header = "".join(line for line in text.splitlines(keepends=True) if line.startswith("#"))
    Path(args.file).write_text(header + yaml.safe_dump(definition, sort_keys=False))
    print(f"wrote {args.file} (code versions {versions})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
