"""argparse wiring of ``batch``, ``export``, ``compare``, ``report`` and ``video`` (called from hopsim.cli).

Each ``func`` takes the parsed namespace, calls the plain typed function and returns an exit code;
user mistakes surface as :class:`~hopsim.errors.UserError`, which the CLI prints on one line (exit 2).
Choices are validated by the functions, not by argparse, so every error message has the same form.
"""

from __future__ import annotations

import argparse
from typing import Any

from hopsim.batch.spec import DEFAULT_TIMEOUT_S
from hopsim.errors import UserError, check_out_dir, check_out_file
from hopsim.status import EXECUTORS, LOCAL_EXECUTOR, ORACLE, PERCEPTION_MODES

DISK_FULL_EXIT = 74  # EX_IOERR (sysexits.h): the batch stopped because a write found the disk full


def _batch(args: argparse.Namespace) -> int:
    import shlex
    import sys

    from hopsim.batch.runner import BatchDiskFullError, BatchInterrupted, run_batch

    try:
        summary = run_batch(args.scenarios, args.planners, args.seeds, perception=args.perception,
                            workers=args.workers, executor=args.executor, timeout_s=args.timeout, out=args.out,
                            overrides=args.overrides or [], address=args.address, retry_failed=args.retry_failed,
                            save_artifacts=not args.no_artifacts, progress=not args.no_progress)
    except BatchInterrupted as stop:
        resume = "hopsim " + shlex.join(sys.argv[1:]) if sys.argv[1:2] == ["batch"] else "the same hopsim batch command"
        print(f"hopsim batch: {stop.line()}; resume: {resume}", file=sys.stderr)
        return 143 if stop.signal_name == "SIGTERM" else 130
    except BatchDiskFullError as full:
        print(f"hopsim batch: {full.line()}", file=sys.stderr)
        return DISK_FULL_EXIT
    print(summary.line())
    return 0


def _export(args: argparse.Namespace) -> int:
    from hopsim.batch.export import export_run

    if args.out:
        check_out_dir(args.out)
    for path in export_run(args.run_dir, args.format, args.out):
        print(path)
    return 0


def _compare(args: argparse.Namespace) -> int:
    from hopsim.batch.compare import compare_command

    if args.out:
        check_out_dir(args.out)
    compare_command(args.run_dirs, labels=args.labels, out=args.out)
    return 0


def _report(args: argparse.Namespace) -> int:
    from hopsim.report.html import write_report

    if args.sample_seeds < 0:
        raise UserError(f"report: --sample-seeds: must be >= 0, got {args.sample_seeds}")
    if args.out:
        check_out_file(args.out)
    print(write_report(args.run_dir, args.out, n_sample_seeds=args.sample_seeds))
    return 0


def _video(args: argparse.Namespace) -> int:
    from hopsim.report.video import make_video

    if args.out:
        check_out_file(args.out)
    print(make_video(args.mission_dir, args.out, fps=args.fps, width=args.width, height=args.height,
                     speed=args.speed))
    return 0


def add_batch_parsers(subparsers: Any) -> None:
    """Add the five subcommands to ``parser.add_subparsers()``'s result; each sets ``func``."""
    p = subparsers.add_parser("batch", help="run scenario × planner × seed missions (resumable)",
                              description="Run the grid SCENARIO... × --planners × --seeds, each mission in its "
                              "own process; re-running the same command resumes.")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="shipped scenario name or YAML path")
    p.add_argument("--planners", default="normal,protrusion", help="comma-separated planner names")
    p.add_argument("--seeds", default="0-9", help="seeds: N, A-B (inclusive) or a comma list of those")
    p.add_argument("--perception", default=ORACLE, help=" | ".join(PERCEPTION_MODES))
    p.add_argument("--workers", type=int, default=1, help="missions run in parallel (Ray: missions in flight)")
    p.add_argument("--executor", default=LOCAL_EXECUTOR, help=" | ".join(EXECUTORS))
    p.add_argument("--address", default=None, help="Ray cluster address (default: start a local Ray)")
    p.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, metavar="S",
                   help="wall-time limit of one mission, s (killed and recorded as timeout)")
    p.add_argument("--out", default=None, metavar="RUN_DIR", help="run directory (default: derived from arguments)")
    p.add_argument("--set", dest="overrides", action="append", metavar="KEY=VALUE",
                   help="scenario override applied to every mission (repeatable)")
    p.add_argument("--retry-failed", action="store_true", help="on resume, re-run crashed/timed-out missions")
    p.add_argument("--no-artifacts", action="store_true",
                   help="records only (no per-hop frames or figures, no plan scores)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_batch)

    p = subparsers.add_parser("export", help="export a run's missions and hops tables")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a batch run directory or one mission's (hopsim run --out)")
    p.add_argument("--format", default="csv", help="csv | parquet")
    p.add_argument("--out", default=None, help="output directory (default RUN_DIR/export)")
    p.set_defaults(func=_export)

    p = subparsers.add_parser(
        "compare", help="success rates, failure modes and McNemar tests of a run, or of two runs paired by seed",
        usage="%(prog)s [-h] RUN_DIR | RUN_A RUN_B [--labels A,B] [--out DIR]",
        description="RUN_DIR: compare its planners, paired by (scenario, seed); files comparison.md/.csv in "
        "RUN_DIR. RUN_A RUN_B: compare the two runs as two arms per (scenario, planner) both have, paired by "
        "seed (seeds of one run only are left out of the pairing); files comparison_runs.md/.csv in RUN_B.")
    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="one run directory, or two to compare")
    p.add_argument("--labels", default=None, metavar="A,B",
                   help="names of the two runs (default: the directory names, or A,B when they are equal)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="directory for the comparison files (default: RUN_DIR, or RUN_B for two runs)")
    p.set_defaults(func=_compare)

    p = subparsers.add_parser("report", help="self-contained HTML page of a batch run or of one mission")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a batch run directory or one mission's (hopsim run --out)")
    p.add_argument("--out", default=None, help="HTML path (default RUN_DIR/report.html)")
    p.add_argument("--sample-seeds", type=int, default=3, help="seeds per scenario with trajectory plots")
    p.set_defaults(func=_report)

    p = subparsers.add_parser("video", help="MP4 of a mission from a chase camera")
    p.add_argument("mission_dir", metavar="MISSION_DIR")
    p.add_argument("--out", default=None, help="MP4 path (default MISSION_DIR/mission.mp4)")
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--speed", type=float, default=1.0, help="playback speed (2 = twice real time)")
    p.set_defaults(func=_video)
