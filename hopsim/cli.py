"""Command-line entry point: thin wrappers around the stage and pipeline functions.

User mistakes (UserError, argparse usage errors of every subcommand) are printed as one line on
stderr, ``hopsim: error: <where>: <what>``, with exit code 2; an unexpected exception exits 1 with one
line pointing at a log file that holds the traceback. Nothing here imports MuJoCo before the
off-screen GL backend has been chosen.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import traceback
from pathlib import Path
from typing import NoReturn

import numpy as np

from hopsim.errors import UserError, check_out_dir
from hopsim.status import OK, PERCEPTION_MODES


class OneLineParser(argparse.ArgumentParser):
    """argparse whose usage errors are UserErrors (one line, exit 2) instead of a usage block.

    ``add_subparsers`` builds subparsers with the parent's class, so every subcommand inherits it.
    """

    def error(self, message: str) -> NoReturn:
        where = self.prog.removeprefix("hopsim").strip() or "hopsim"
        if message.startswith("argument "):  # "argument --seed: invalid int value: 'abc'"
            message = message.removeprefix("argument ")
        raise UserError(f"{where}: {message}")


def _check_planner(name: str) -> None:
    from hopsim.planning.factory import planner_factory

    planner_factory(name)  # fail fast on an unknown planner, before any simulation


def _floats(text: str, n: int, what: str) -> np.ndarray:
    try:
        vals = [float(x) for x in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) != n:
        raise UserError(f"{what}: expected {n} comma-separated numbers, got {text!r}")
    return np.array(vals)


def _scenario_overrides(args: argparse.Namespace) -> list[str]:
    sets = list(args.set or [])
    if getattr(args, "planner", None) is not None:  # '' is an unknown planner, not "the default"
        sets.append(f"planner.name={json.dumps(args.planner)}")  # JSON is YAML: an empty name stays empty
    if getattr(args, "seed", None) is not None:
        sets.append(f"seed={args.seed}")
    if getattr(args, "perception", None) is not None:
        sets.append(f"perception.mode={json.dumps(args.perception)}")
    return sets


def cmd_run(args: argparse.Namespace) -> int:
    from hopsim.config import load_scenario
    from hopsim.render.gl import select_gl_backend

    cfg = load_scenario(args.scenario, _scenario_overrides(args))
    _check_planner(cfg.planner.name)
    default_out = Path("runs") / f"{cfg.name}-{cfg.planner.name}-{cfg.perception.mode}-seed{cfg.seed}"
    out = check_out_dir(args.out if args.out else default_out)
    select_gl_backend()
    from hopsim.mission.loop import run_mission

    print(f"hopsim: {cfg.name} | planner {cfg.planner.name} | perception {cfg.perception.mode} | seed {cfg.seed}")
    record = run_mission(cfg, out, save_artifacts=not args.no_artifacts, progress=print)
    print(f"status: {record['status']} after {record['n_hops']} hops, "
          f"{record['final_distance_to_goal']:.2f} m from the goal, {record['wall_time_s']:.1f} s")
    figures = "" if args.no_artifacts else f", {out}/trajectory.png, {out}/hop_XX/"
    print(f"outputs: {out}/record.json{figures}")
    from hopsim.report.mission_page import write_mission_page

    print(f"mission page: {write_mission_page(out)}")
    return 0


def cmd_plan(args: argparse.Namespace) -> int:
    from hopsim.cli_plan import run_plan
    from hopsim.config import load_scenario

    cfg = load_scenario(args.scenario, _scenario_overrides(args))
    position = _floats(args.position, 3, "--position")
    goal = _floats(args.goal, 2, "--goal")
    if not (np.isfinite(position).all() and np.isfinite(goal).all()):
        raise UserError("plan: --position and --goal must be finite numbers")
    _check_planner(cfg.planner.name)
    if not Path(args.cloud).is_file():
        raise UserError(f"{args.cloud}: no such file")
    out = check_out_dir(args.out)
    result = run_plan(Path(args.cloud), position, goal, cfg, out)
    print(f"status: {result['status']}", end="")
    if result["status"] == OK:
        print(f" | target {np.round(result['target'], 2).tolist()} | {result['distance_m']:.2f} m, "
              f"deviation {result['deviation_deg']:.1f} deg, speed {result['launch_speed']:.3f} m/s", end="")
    print(f"\noutputs: {args.out}/plan.json")
    return 0


def cmd_dispersion(args: argparse.Namespace) -> int:
    from hopsim.batch.dispersion import no_noise_overrides, run_dispersion
    from hopsim.config import load_scenario

    if args.hops < 1:
        raise UserError(f"--hops: must be >= 1, got {args.hops}")
    sets = _scenario_overrides(args) + (no_noise_overrides() if args.no_noise else [])
    cfg = load_scenario(args.scenario, sets)
    _check_planner(cfg.planner.name)
    out = check_out_dir(args.out if args.out else
                        Path("runs") / f"dispersion-{cfg.name}-{cfg.planner.name}-seed{cfg.seed}")
    print(f"hopsim dispersion: {cfg.name} | planner {cfg.planner.name} | {args.hops} hops | seed {cfg.seed}"
          f"{' | no noise' if args.no_noise else ''}")
    s = run_dispersion(cfg, args.hops, out, progress=print)["summary"]
    if s["n_hops"]:
        by = s["touchdown_coverage_by_level"]
        print(f"touchdown coverage {s['touchdown_coverage']:.3f} at confidence {s['nominal_coverage']:g} "
              f"(1-sigma: {by['0.3935']:.3f} vs 0.394); rest coverage {s['rest_coverage']:.3f}; "
              f"bias along {s['bias_along_m']:+.3f} m, across {s['bias_across_m']:+.3f} m; "
              f"rest - touchdown p50/p90 {s['rest_minus_touchdown_m']['p50']:.2f}/"
              f"{s['rest_minus_touchdown_m']['p90']:.2f} m; failed launches {s['failed_launches']}")
        f = s["failures"]
        print(f"failed hops {f['n_failed']} of {s['n_hops']} flown ({100 * f['per_hop_risk']:.1f} %)"
              + "".join(f"; {n} {cause}" for cause, n in f["causes"].items()))
        if s.get("predicted_failures") is not None:
            print(f"the planner's risk model predicted {s['predicted_failures']:.1f} failed hops "
                  f"({100 * s['predicted_failures'] / s['n_hops']:.2f} % per hop)")
    short = "; stopped short: too many starts refused" if s["hops_executed"] < s["requested_hops"] else ""
    print(f"{s['starts']} starts, {sum(s['refused'].values())} refused ({100 * (s['refused_fraction'] or 0):.1f} %); "
          f"{s['hops_executed']} of {s['requested_hops']} requested hops executed, {s['n_hops']} launched{short}")
    print(f"outputs: {out}/dispersion.json, {out}/dispersion.png")
    return 0


def cmd_config(args: argparse.Namespace) -> int:
    """The resolved scenario as YAML: what a run with these arguments would use."""
    from hopsim.config import dump_scenario, load_scenario

    cfg = load_scenario(args.scenario, _scenario_overrides(args))
    _check_planner(cfg.planner.name)
    sys.stdout.write(dump_scenario(cfg))
    return 0


def version_text() -> str:
    """``hopsim --version``: the package version and the code version every record carries."""
    from importlib.metadata import PackageNotFoundError, version

    from hopsim.version import code_version

    try:
        package = version("hopsim")
    except PackageNotFoundError:  # a checkout on sys.path without the installed metadata
        package = "unknown"
    return f"hopsim {package} (code version {code_version()})"


class _VersionAction(argparse.Action):
    """``--version``, computed only when asked (the code version hashes the source and data folders)."""

    def __init__(self, option_strings: list[str], dest: str, **kwargs: object) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, help=kwargs.get("help"))

    def __call__(self, parser: argparse.ArgumentParser, *_: object) -> NoReturn:
        print(version_text())
        parser.exit()


def cmd_scenarios(args: argparse.Namespace) -> int:
    from hopsim.config import SCENARIO_DIR, load_scenario

    for path in sorted(SCENARIO_DIR.glob("*.yaml")):
        cfg = load_scenario(str(path))
        print(f"{path.stem:16s} {cfg.description}")
    return 0


def cmd_terrain_import(args: argparse.Namespace) -> int:
    from hopsim.paths import data_dir
    from hopsim.terrain.dem import SUFFIX, save_grid
    from hopsim.terrain.demio import import_raster

    src = Path(args.file)
    name = args.name or src.stem
    out = Path(args.out) if args.out else data_dir("terrains") / f"{name}{SUFFIX}"
    if out.suffix != SUFFIX:
        raise UserError(f"--out: must end in {SUFFIX}, got {out}")
    if out.exists() and not args.force:
        raise UserError(f"{out}: exists; pass --force to replace it")
    grid, filled = import_raster(
        src, cell_m=args.cell_m, z_scale=args.z_scale, z_offset=args.z_offset, crop=args.crop,
        resample_m=args.resample_m, nodata=args.nodata, max_hole_cells=args.max_hole_cells, name=name,
        source=args.source or str(src.name), attribution=args.attribution or "", vertical_datum=args.datum or "",
    )
    save_grid(grid, out)
    ex, ey = grid.extent_m
    print(f"wrote {out}: {grid.rows} rows x {grid.cols} columns, cell {grid.cell_m:g} m, extent {ex:g} x {ey:g} m, "
          f"heights {float(grid.heights.min()):.2f}..{float(grid.heights.max()):.2f} m"
          f"{f', {filled} no-data cells filled' if filled else ''}")
    return 0


def cmd_terrain_info(args: argparse.Namespace) -> int:
    from hopsim.terrain.dem import grid_info, load_grid, resolve_grid_path

    path = resolve_grid_path(args.grid, what=args.grid)
    print(json.dumps(grid_info(load_grid(path), path)))
    return 0


def _add_terrain_parsers(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("terrain", help="import and inspect real elevation grids (terrains/)")
    tsub = p.add_subparsers(dest="terrain_command", required=True)
    q = tsub.add_parser("import", help="import a .npy, 8/16-bit PNG or GeoTIFF height grid as terrains/NAME.npz")
    q.add_argument("file", help="heights: .npy (m), .png (grey levels, needs --z-scale) or .tif/.tiff")
    q.add_argument("--cell-m", type=float, help="grid spacing, m (optional for a GeoTIFF with ModelPixelScale)")
    q.add_argument("--z-scale", type=float, help="metres per stored unit (per grey step for a PNG); default 1")
    q.add_argument("--z-offset", type=float, default=0.0, help="added to every height after scaling, m")
    q.add_argument("--crop", help="R0:R1,C0:C1: keep these rows and columns of the file (half-open)")
    q.add_argument("--resample-m", type=float, help="resample to this cell size, m (anti-aliased when coarser)")
    q.add_argument("--nodata", type=float, help="stored value that marks a hole (NaN always does)")
    q.add_argument("--max-hole-cells", type=int, default=25, help="fill holes up to this size; refuse larger")
    q.add_argument("--name", help="grid name (default: the file's stem)")
    q.add_argument("--source", help="where the data came from (stored with the grid)")
    q.add_argument("--attribution", help="licence / credit line (stored with the grid)")
    q.add_argument("--datum", help="what height 0 means before --z-offset (stored with the grid)")
    q.add_argument("--out", help="output .npz (default: terrains/NAME.npz)")
    q.add_argument("--force", action="store_true", help="replace an existing output file")
    q.set_defaults(func=cmd_terrain_import)
    q = tsub.add_parser("info", help="print a grid's size, extent, heights and slopes as one JSON object")
    q.add_argument("grid", help="grid name in terrains/ or path to a .npz")
    q.set_defaults(func=cmd_terrain_info)


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="hopsim", description="Closed-loop hopping-rover simulator")
    parser.add_argument("--version", action=_VersionAction,
                        help="print the package version and the code version, then exit")
    sub = parser.add_subparsers(dest="command", required=True)

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("--set", action="append", metavar="KEY=VALUE",
                       help="override a config field, e.g. planner.d_max_m=6")

    p = sub.add_parser("run", help="run one mission")
    p.add_argument("scenario", help="scenario name (see `hopsim scenarios`) or path to a YAML file")
    p.add_argument("--planner", help="planner name (normal, protrusion, blind)")
    p.add_argument("--seed", type=int, help="mission seed")
    p.add_argument("--perception", choices=PERCEPTION_MODES, help="perception mode")
    p.add_argument("--out", help="output directory (default: runs/<scenario>-<planner>-<perception>-seed<N>)")
    p.add_argument("--no-artifacts", action="store_true",
                   help="write only record.json and config.yaml (no figures, no plan scores)")
    common(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("plan", help="run a planner on a point cloud (PLY with normals, z up)")
    p.add_argument("cloud", help="PLY point cloud with normals")
    p.add_argument("--position", required=True, help="rover ground position X,Y,Z (m)")
    p.add_argument("--goal", required=True, help="goal X,Y (m)")
    p.add_argument("--planner", help="planner name")
    p.add_argument("--scenario", default="valley-plateau", help="scenario supplying rover/noise/planner parameters")
    p.add_argument("--out", required=True, help="output directory")
    common(p)
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("dispersion", help="Monte Carlo check of the landing model: touchdowns vs the planned ellipse")
    p.add_argument("scenario", help="scenario name or path to a YAML file")
    p.add_argument("--hops", type=int, default=200, help="number of planned hops (default 200)")
    p.add_argument("--planner", help="planner name")
    p.add_argument("--seed", type=int, help="seed (terrain and the hops' positions and noise)")
    p.add_argument("--no-noise", action="store_true", help="set every injected sigma to zero (shows the bias)")
    p.add_argument("--out", help="output directory (default: runs/dispersion-<scenario>-<planner>-seed<N>)")
    common(p)
    p.set_defaults(func=cmd_dispersion)

    p = sub.add_parser("scenarios", help="list the shipped scenarios")
    p.set_defaults(func=cmd_scenarios)

    p = sub.add_parser("config", help="print the resolved scenario as YAML (what a run would use)")
    p.add_argument("scenario", help="scenario name or path to a YAML file")
    p.add_argument("--planner", help="planner name")
    p.add_argument("--seed", type=int, help="mission seed")
    p.add_argument("--perception", choices=PERCEPTION_MODES, help="perception mode")
    common(p)
    p.set_defaults(func=cmd_config)
    _add_terrain_parsers(sub)

    from hopsim.cli_batch import add_batch_parsers  # a broken batch module must fail loudly

    add_batch_parsers(sub)
    return parser


def _internal_error(exc: BaseException) -> int:
    """A bug, not a user mistake: the traceback goes to a log file, stderr gets one line, exit 1."""
    try:
        with tempfile.NamedTemporaryFile("w", prefix="hopsim-crash-", suffix=".log", delete=False) as f:
            traceback.print_exception(exc, file=f)
            where = f.name
    except OSError:
        where = "(no log file could be written)"
    what = " ".join(str(exc).split())[:200]
    print(f"hopsim: internal error: {type(exc).__name__}: {what}; traceback in {where}", file=sys.stderr)
    return 1


def main(argv: list[str] | None = None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"hopsim: error: {' '.join(str(exc).splitlines())}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help / --version
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    except KeyboardInterrupt:
        print("hopsim: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # the last line of defence: never a traceback dump, never exit 0
        return _internal_error(exc)


if __name__ == "__main__":
    sys.exit(main())
