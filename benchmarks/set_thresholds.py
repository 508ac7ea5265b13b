"""Run the regression batch and record each seed's outcome as the reference in tests/regression/thresholds.yaml.

    python benchmarks/set_thresholds.py [--workers N] [--out RUN_DIR] [--dry-run]

Re-record after a deliberate change of behaviour (the suite's rules: hopsim.batch.regression). The run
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
from hopsim.batch.regression import (
    DEFAULT_FILE,
    load_definition,
    outcomes_from_run,
    reference_from,
    run_definition,
    run_dir_for,
)
from hopsim.batch.stats import one_sided_worse_p
from hopsim.version import code_version


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default="runs/regression-reference")
    ap.add_argument("--file", default=str(DEFAULT_FILE))
    ap.add_argument("--dry-run", action="store_true", help="print the reference, do not write the file")
    args = ap.parse_args()
    definition = load_definition(Path(args.file))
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
    outcomes = reference_from(now, definition)
    if args.dry_run:
        print(yaml.safe_dump({"outcomes": outcomes}, sort_keys=False))
        return 0
    definition.pop("min_success_rate", None)  # the Wilson thresholds this replaced
    definition["reference"] = {"date": dt.date.today().isoformat(), "code_version": version,
                               "run_dir": str(out), "outcomes": outcomes}
    text = Path(args.file).read_text()
    header = "".join(line for line in text.splitlines(keepends=True) if line.startswith("#"))
    Path(args.file).write_text(header + yaml.safe_dump(definition, sort_keys=False))
    print(f"wrote {args.file} (code version {version})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
