"""Normal-estimation levers judged on the same dense clouds: the mission benchmark's hops, every lever
on every hop's cloud (the points the pipeline thinned and gave the normal stage), against the truth.

    .venv/bin/python benchmarks/bench_normal_levers.py --out runs/normal-levers            # fly + judge
    .venv/bin/python benchmarks/bench_normal_levers.py --out runs/normal-levers --judge-only

Flies the missions of benchmarks/bench_vision.py (--missions) with the current code, saving each perceived
hop's cloud, its registered cameras' true centres and the true surface normals (``surface_normal`` at
perception.normal_radius_m, as the mission's metrics judge) under --out/clouds. Then recomputes the normals
under each lever and reports, over the points within d_max of the track (the metrics' "near" region):
slope-class agreement at alpha, steep read as flat (the dangerous error, fraction of the points), and
steep recall (fraction of the truly steep points read as steep). Medians over hops.
"""

from __future__ import annotations

import hopsim  # noqa: F401  # before numpy: it pins numpy's SIMD dispatch (hopsim/dispatch.py)

# isort: split

import argparse
import glob
import os
import sys
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

# name -> (near radius, near max_nn, far range, far radius, far max_nn); far range None: one radius
LEVERS: dict[str, tuple[float, int, float | None, float, int]] = {
    "0.15 m everywhere (before)": (0.15, 60, None, 0.15, 60),
    "0.20 m everywhere": (0.20, 100, None, 0.20, 100),
    "0.25 m everywhere": (0.25, 150, None, 0.25, 150),
    "0.15 m, 0.20 m beyond 3 m (default)": (0.15, 60, 3.0, 0.20, 100),
    "0.15 m, 0.25 m beyond 2 m": (0.15, 60, 2.0, 0.25, 100),
    "0.15 m, 0.25 m beyond 3 m": (0.15, 60, 3.0, 0.25, 100),
    "0.15 m, 0.30 m beyond 3 m": (0.15, 60, 3.0, 0.30, 150),
}


def capture(missions: list[str], max_hops: int, out: Path) -> None:
    """Fly the missions, saving every perceived hop's cloud and its truth to out/clouds."""
    sys.path.insert(0, str(Path(__file__).parent))
    from bench_vision_missions import run_missions

    import hopsim.perception.metrics as metrics
    from hopsim.perception.vision import load_estimated_poses

    real = metrics.vision_metrics
    clouds = out / "clouds"
    clouds.mkdir(parents=True, exist_ok=True)
    count = [0]

    def spy(res, frames, work_dir, height, *, ground_normal=None, true_launch=None, **kw):
        m = real(res, frames, work_dir, height, ground_normal=ground_normal, true_launch=true_launch, **kw)
        if res.status == "ok" and ground_normal is not None and true_launch is not None:
            # As vision_metrics does: undo the ICP correction and the launch-estimate error.
            P = res.cloud.points - (np.asarray(res.launch_corrected) - np.asarray(true_launch, float))
            est = load_estimated_poses(work_dir)
            cams = np.array([f.world_from_cam[:3, 3] for f in frames.frames if f.name in est])
            np.savez(clouds / f"hop_{count[0]:03d}.npz", points=P, normals=res.cloud.normals,
                     normals_true=ground_normal(P[:, 0], P[:, 1]), cams_true=cams, d_max_m=kw.get("d_max_m", 7.0),
                     alpha_deg=kw.get("alpha_deg", 20.0), agreement=m.get("slope_agreement_near", np.nan))
            count[0] += 1
        return m

    metrics.vision_metrics = spy
    try:
        run_missions(missions, max_hops, out / "missions", False, [])
    finally:
        metrics.vision_metrics = real


def judge(out: Path) -> None:
    from scipy.spatial import cKDTree

    from hopsim.perception.dense import _kdtree_normals

    rows: dict[str, list[tuple[float, float, float]]] = {k: [] for k in LEVERS}
    files = sorted(glob.glob(str(out / "clouds" / "hop_*.npz")))
    if not files:
        raise SystemExit(f"no clouds under {out / 'clouds'}: run without --judge-only first")
    for f in files:
        d = np.load(f)
        P, NT, cams = d["points"], d["normals_true"], d["cams_true"]
        alpha, d_max = float(d["alpha_deg"]), float(d["d_max_m"])
        seg = np.linspace(cams[0, :2], cams[-1, :2], 50)  # the metrics' track, as vision_metrics builds it
        near = cKDTree(seg).query(P[:, :2])[0] <= d_max
        # The pipeline measures the range from its own (estimated) camera centres; in this frame they
        # sit where the true ones do to the map's accuracy (cm), so the true ones stand in here.
        rng = cKDTree(cams).query(P)[0]
        steep_true = np.degrees(np.arccos(np.clip(NT[:, 2], -1, 1))) > alpha
        cache: dict[tuple[float, int], np.ndarray] = {}
        for name, (r0, nn0, far_m, r1, nn1) in LEVERS.items():
            N = cache.setdefault((r0, nn0), _kdtree_normals(P, r0, nn0))
            if far_m is not None:
                N = np.where((rng > far_m)[:, None], cache.setdefault((r1, nn1), _kdtree_normals(P, r1, nn1)), N)
            steep = np.degrees(np.arccos(np.clip(np.abs(N[:, 2]), -1, 1))) > alpha
            n = max(int(near.sum()), 1)
            agree = float(((steep == steep_true) & near).sum()) / n
            false_flat = float((steep_true & ~steep & near).sum()) / n
            recall = float((steep_true & steep & near).sum()) / max(int((steep_true & near).sum()), 1)
            rows[name].append((agree, false_flat, recall))
    print(f"{len(files)} hops' clouds ({out / 'clouds'}); medians over hops, points within d_max of the track")
    print(f"{'lever':38s} {'agreement':>10s} {'steep read flat':>16s} {'steep recall':>13s}")
    for name, vals in rows.items():
        a, ff, rc = (np.median([v[i] for v in vals]) for i in range(3))
        print(f"{name:38s} {100 * a:9.2f}% {100 * ff:15.2f}% {100 * rc:12.1f}%")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", nargs="*", default=["valley-plateau:0", "rolling-hills:0", "rolling-hills:1"])
    ap.add_argument("--max-hops", type=int, default=10)
    ap.add_argument("--out", type=Path, default=Path("runs/normal-levers"))
    ap.add_argument("--judge-only", action="store_true", help="judge the clouds already under --out")
    args = ap.parse_args()
    if not args.judge_only:
        capture(args.missions, args.max_hops, args.out)
    judge(args.out)


if __name__ == "__main__":
    main()
