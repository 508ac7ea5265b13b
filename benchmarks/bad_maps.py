"""Bad-map table of vision runs: what the checks rejected, what they let through, what ICP did.

    .venv/bin/python benchmarks/bad_maps.py RUN_DIR [RUN_DIR ...] [--json OUT]

Per perceived hop (record.json of every mission in the run directories; the truth-based metrics are
evaluation-only fields the pipeline never reads):
- accepted bad maps: accepted reconstructions whose map is mis-levelled by > 3 deg (``levelling_error_deg``:
  the cameras' estimated against true "up") or mis-scaled by > 2 % (``scale_error_pct``: the scale of the
  best similarity of the camera centres); the count with that similarity's tilt (``gravity_error_deg``,
  ill-conditioned on short flat arcs; hopsim/perception/metrics.py) in place of the levelling error is
  listed beside;
- rejected: hops ended by a failed check (``bad map: ...``), by check name;
- ICP worse: hops where the applied correction made the launch-position error worse by > 5 cm,
  out of the hops where ICP ran (a previous cloud existed);
- annulus coverage: vision's cover of the next hop's annulus over the oracle's on the same frames.
"""

from __future__ import annotations

import hopsim  # noqa: F401  # before numpy: it pins numpy's SIMD dispatch (hopsim/dispatch.py)

# isort: split

import argparse
import glob
import json
from collections import Counter
from pathlib import Path

import numpy as np

from hopsim.machine import machine_facts

GRAVITY_BAD_DEG = 3.0
SCALE_BAD_PCT = 2.0
ICP_WORSE_M = 0.05


def hop_rows(run_dirs: list[Path]) -> list[dict]:
    rows = []
    for run in run_dirs:
        for f in sorted(glob.glob(str(run / "**" / "record.json"), recursive=True)):
            rec = json.loads(Path(f).read_text())
            if rec.get("perception") != "vision":
                continue
            prev_offset = None
            for h in rec.get("hops", []):
                p = h.get("perception") or {}
                if p.get("status") in ("ok", "failed"):
                    rows.append({"mission": f"{rec['scenario']}/{rec['planner']}/{rec['seed']}", **p,
                                 **_map_frame_change(h, p, prev_offset)})
                prev_offset = p.get("cloud_frame_offset")
    return rows


def _map_frame_change(hop: dict, p: dict, prev_offset: list | None) -> dict:
    """ICP's change of the launch error measured in the previous map's frame (map = truth + offset), the
    frame ICP aligns to: a correction that is right for that map is "worse" against the truth by the
    map's own offset, which ICP cannot see."""
    if prev_offset is None or "icp_correction" not in p or hop.get("launch_estimate") is None:
        return {}
    before = np.asarray(hop["launch_estimate"], float) - (np.asarray(hop["start_true"], float) + prev_offset)
    after = before + np.asarray(p["icp_correction"], float)
    return {"icp_map_frame_change_m": float(np.linalg.norm(after) - np.linalg.norm(before))}


def table(rows: list[dict]) -> dict:
    ok = [r for r in rows if r["status"] == "ok"]
    failed = [r for r in rows if r["status"] == "failed"]
    rejected = [r for r in failed if str(r.get("reason", "")).startswith("bad map")]
    names = Counter(part.split()[0] for r in rejected for part in r["reason"][len("bad map: "):].split("; "))
    retried_ok = [r for r in ok if any(str(r.get(k, "")).startswith("bad map")
                                       for k in ("first_try_reason", "remap_reason", "full_reason"))]
    bad = [r for r in ok if (r.get("levelling_error_deg", 0) > GRAVITY_BAD_DEG
                             or r.get("scale_error_pct", 0) > SCALE_BAD_PCT)]
    bad_by_centres = [r for r in ok if (r.get("gravity_error_deg", 0) > GRAVITY_BAD_DEG
                                        or r.get("scale_error_pct", 0) > SCALE_BAD_PCT)]
    icp_ran = [r for r in ok if r.get("icp_applied") is not None]
    worse = [r for r in icp_ran if r.get("launch_error_after_icp_m", 0) - r.get("launch_error_before_icp_m", 0)
             > ICP_WORSE_M]
    in_map = [r for r in icp_ran if "icp_map_frame_change_m" in r]
    worse_in_map = [r for r in in_map if r["icp_map_frame_change_m"] > ICP_WORSE_M]
    cov = [r["annulus_coverage_ratio"] for r in ok if np.isfinite(r.get("annulus_coverage_ratio", np.nan))]

    def med(key: str) -> float:
        vals = [r[key] for r in ok if isinstance(r.get(key), float) and np.isfinite(r[key])]
        return float(np.median(vals)) if vals else float("nan")

    return {
        "perceived_hops": len(rows), "accepted": len(ok), "failed": len(failed),
        "rejected_by_checks": len(rejected), "rejected_by_check": dict(names),
        "accepted_after_a_rejected_try": len(retried_ok),
        "other_failures": dict(Counter(str(r.get("reason", ""))[:80] for r in failed if r not in rejected)),
        "accepted_bad_maps": len(bad), "accepted_bad_missions": [r["mission"] for r in bad],
        "accepted_bad_by_camera_centres": len(bad_by_centres),
        "accepted_bad_by_camera_centres_missions": [r["mission"] for r in bad_by_centres],
        "accepted_heading_error_over_5deg": sum(r.get("heading_error_deg", 0) > 5 for r in ok),
        "max_levelling_error_accepted_deg": max((r.get("levelling_error_deg", 0) for r in ok), default=float("nan")),

        # the same maps judged by what planning reads: the surface and the camera poses
        "accepted_dense_median_over_5cm": sum(r.get("dense_median_m_near", 0) > 0.05 for r in ok),
        "accepted_camera_rotation_over_3deg": sum(r.get("camera_rot_error_deg", 0) > 3 for r in ok),
        "accepted_camera_rmse_over_10cm": sum(r.get("camera_rmse_m", 0) > 0.10 for r in ok),
        "max_gravity_error_accepted_deg": max((r.get("gravity_error_deg", 0) for r in ok), default=float("nan")),
        "max_scale_error_accepted_pct": max((r.get("scale_error_pct", 0) for r in ok), default=float("nan")),
        "icp_ran": len(icp_ran), "icp_applied": sum(bool(r.get("icp_applied")) for r in icp_ran),
        "icp_worse_by_5cm": len(worse), "icp_worse_fraction": len(worse) / len(icp_ran) if icp_ran else float("nan"),
        "icp_worse_by_5cm_in_previous_map_frame": len(worse_in_map),
        "icp_worse_fraction_in_previous_map_frame": len(worse_in_map) / len(in_map) if in_map else float("nan"),
        "median_launch_error_before_icp_m": float(np.median([r["launch_error_before_icp_m"] for r in icp_ran]))
        if icp_ran else float("nan"),
        "median_launch_error_after_icp_m": float(np.median([r["launch_error_after_icp_m"] for r in icp_ran]))
        if icp_ran else float("nan"),
        "median_annulus_coverage_ratio": float(np.median(cov)) if cov else float("nan"),
        "median_annulus_coverage_vision": med("annulus_coverage"),
        "median_annulus_coverage_oracle": med("annulus_coverage_oracle"),
        "median_scale_error_pct": med("scale_error_pct"), "median_gravity_error_deg": med("gravity_error_deg"),
        "median_dense_median_m_near": med("dense_median_m_near"),
        "median_slope_agreement_near": med("slope_agreement_near"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    t = table(hop_rows(args.runs))
    for k, v in t.items():
        print(f"{k:36s} {v:.4g}" if isinstance(v, float) else f"{k:36s} {v}")
    if args.json:
        args.json.write_text(json.dumps({"machine": machine_facts(), "table": t}, indent=1))


if __name__ == "__main__":
    main()
