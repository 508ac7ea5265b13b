"""Run the regression batch and write its success-rate thresholds into tests/regression/thresholds.yaml.

    python benchmarks/set_thresholds.py [--workers N] [--out RUN_DIR] [--dry-run]

Threshold = lower bound of the 95 % Wilson interval of the measured rate, floored to 0.05. The run is
resumable (same --out). Also reports the paired "normal not significantly worse than protrusion" test on
the rugged scenarios (exact one-sided McNemar, not_worse_alpha).
"""

from __future__ import annotations

import argparse
import datetime as dt
from pathlib import Path

import yaml

from hopsim.batch.compare import compare_store, format_text
from hopsim.batch.regression import DEFAULT_FILE, load_definition, run_definition, thresholds_from
from hopsim.batch.stats import one_sided_worse_p


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default="runs/regression-thresholds")
    ap.add_argument("--file", default=str(DEFAULT_FILE))
    ap.add_argument("--dry-run", action="store_true", help="print the thresholds, do not write the file")
    args = ap.parse_args()
    definition = load_definition(Path(args.file))
    out = run_definition(definition, Path(args.out), workers=args.workers, progress=True)
    c = compare_store(out)
    print(format_text(c))
    mins, ref = thresholds_from(c)
    alpha = float(definition.get("not_worse_alpha", 0.05))
    for pr in c.pairs:
        if pr.scenario in definition.get("rugged", []) and (pr.planner_a, pr.planner_b) == ("normal", "protrusion"):
            p = one_sided_worse_p(pr.result.a_only, pr.result.b_only)
            print(f"{pr.scenario}: normal only {pr.result.a_only}, protrusion only {pr.result.b_only}, "
                  f"one-sided p = {p:.3f} -> {'ok' if p >= alpha else 'NORMAL IS SIGNIFICANTLY WORSE'}")
    print(yaml.safe_dump({"min_success_rate": mins}, sort_keys=False))
    if args.dry_run:
        return 0
    definition["min_success_rate"] = mins
    definition["reference"] = {"date": dt.date.today().isoformat(), "run_dir": str(out), "rates": ref}
    text = Path(args.file).read_text()
    header = "".join(line for line in text.splitlines(keepends=True) if line.startswith("#"))
    Path(args.file).write_text(header + yaml.safe_dump(definition, sort_keys=False))
    print(f"wrote {args.file}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
