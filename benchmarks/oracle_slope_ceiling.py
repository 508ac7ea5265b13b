"""Slope-class agreement of the oracle's exact cloud: the ceiling the camera allows vision.

    .venv/bin/python benchmarks/oracle_slope_ceiling.py [valley-plateau:1 flat-rocky:0 ...]

Flies oracle missions and judges every hop's cloud as vision's is judged (``slope_agreement_near``:
the fraction of points within d_max of the camera track whose slope class, steeper than α or not,
matches the truth's), against the bare ground (``ground_normal``, the truth before 2026-12-16) and
against the surface the camera sees, rocks included (``surface_normal``, the truth now).
"""

from __future__ import annotations

import hopsim  # noqa: F401  # before numpy: it pins numpy's SIMD dispatch (hopsim/dispatch.py)

# isort: split

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("missions", nargs="*", default=["valley-plateau:1", "flat-rocky:0"], help="SCENARIO:SEED")
    args = ap.parse_args()
    from scipy.spatial import cKDTree

    import hopsim.mission.loop as loop
    import hopsim.mission.perceive as perceive
    from hopsim.config import load_scenario
    from hopsim.render.gl import select_gl_backend
    from hopsim.terrain.groundtruth import ground_normal, surface_normal

    select_gl_backend()
    state: dict = {}
    rows: list[tuple[str, int, float, float]] = []
    build, oracle = loop.build_mission_world, perceive.perceive_oracle

    def keep_terrain(cfg, **kw):
        state["mw"] = build(cfg, **kw)
        return state["mw"]

    def judged_oracle(frames, start_true, estimate, rest_true, cfg, **kw):
        res = oracle(frames, start_true, estimate, rest_true, cfg, **kw)
        if res.status == "ok":
            scfg = state["cfg"]
            # back to the true frame: undo the anchoring on the estimate and the yaw error
            truth = oracle(frames, start_true, start_true, rest_true, cfg)
            pts, nrm = truth.cloud.points, truth.cloud.normals
            track = np.array([f.world_from_cam[:3, 3] for f in frames.frames])[:, :2]
            near = cKDTree(np.linspace(track[0], track[-1], 50)).query(pts[:, :2])[0] <= scfg.planner.d_max_m
            alpha = scfg.planner.max_slope_deg
            est_steep = np.degrees(np.arccos(np.clip(nrm[near, 2], -1, 1))) > alpha
            out = []
            for fn in (ground_normal, surface_normal):
                n_true = fn(state["mw"].terrain, pts[near, 0], pts[near, 1], cfg.normal_radius_m)
                out.append(float(((np.degrees(np.arccos(np.clip(n_true[:, 2], -1, 1))) > alpha) == est_steep).mean()))
            rows.append((state["name"], sum(r[0] == state["name"] for r in rows), out[0], out[1]))
        return res

    loop.build_mission_world, perceive.perceive_oracle = keep_terrain, judged_oracle
    with tempfile.TemporaryDirectory() as tmp:
        for item in args.missions:
            scenario, _, seed = item.partition(":")
            state["cfg"] = cfg = load_scenario(scenario, [f"seed={int(seed or 0)}"])
            state["name"] = f"{scenario}:{seed}"
            loop.run_mission(cfg, Path(tmp) / item.replace(":", "_"), save_artifacts=False)
    print("| mission | hop | agreement vs bare ground | vs surface (rocks included) |")
    print("|---|---|---|---|")
    for name, i, g, s in rows:
        print(f"| {name} | {i} | {100 * g:.1f} % | {100 * s:.1f} % |")
    g_all, s_all = np.array([r[2] for r in rows]), np.array([r[3] for r in rows])
    print(f"| median of {len(rows)} hops | | {100 * np.median(g_all):.1f} % | {100 * np.median(s_all):.1f} % |")


if __name__ == "__main__":
    main()
