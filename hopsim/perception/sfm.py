"""Structure from Motion on one hop's frames with pycolmap (CPU): SIFT, sequential matching, incremental mapping.

The camera is a PINHOLE with the known intrinsics held fixed: letting COLMAP refine the focal length on
a short, mostly-translating sequence gave a 45 % scale error. The model stays in ``work_dir/sparse/0``
(COLMAP binary, readable by COLMAP; ``sparse/points3D.ply`` for Open3D).
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hopsim.perception.config import VisionConfig
from hopsim.render.frames import PinholeIntrinsics


@dataclass
class SfmResult:
    """Camera poses and sparse points in the (arbitrary-scale) SfM frame."""

    ok: bool
    reason: str
    num_images: int
    world_from_cam: dict[str, np.ndarray] = field(default_factory=dict)  # image name -> (4, 4), SfM units
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (N, 3) SfM units
    colors: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (N, 3) in [0, 1]
    mean_reproj_error_px: float = float("nan")
    model_dir: Path | None = None
    seconds: float = 0.0

    @property
    def num_registered(self) -> int:
        return len(self.world_from_cam)


def _options(cfg: VisionConfig, relaxed: bool):  # -> tuple of pycolmap options
    import pycolmap

    threads = 1 if cfg.deterministic else cfg.num_threads
    seed = cfg.seed if cfg.deterministic else -1

    extraction = pycolmap.FeatureExtractionOptions()
    extraction.num_threads = threads
    extraction.sift.max_num_features = cfg.sift_max_features * (2 if relaxed else 1)
    # Relaxed retry: upsample once (first_octave=-1) for more, finer features.
    extraction.sift.first_octave = -1 if relaxed else cfg.sift_first_octave

    matching = pycolmap.FeatureMatchingOptions()
    matching.num_threads = threads
    pairing = pycolmap.SequentialPairingOptions()
    pairing.overlap = cfg.match_overlap * (2 if relaxed else 1)
    pairing.quadratic_overlap = False  # the flight is short: plain i..i+overlap covers it
    pairing.num_threads = threads
    verification = pycolmap.TwoViewGeometryOptions()
    verification.ransac.random_seed = seed

    mapping = pycolmap.IncrementalPipelineOptions()
    mapping.num_threads = threads
    mapping.random_seed = seed
    mapping.multiple_models = False
    mapping.extract_colors = True
    # Known intrinsics, held fixed everywhere (BA and absolute-pose refinement).
    mapping.ba_refine_focal_length = False
    mapping.ba_refine_principal_point = False
    mapping.ba_refine_extra_params = False
    mapping.mapper.abs_pose_refine_focal_length = False
    mapping.mapper.abs_pose_refine_extra_params = False
    mapping.mapper.num_threads = threads
    mapping.mapper.random_seed = seed
    mapping.triangulation.random_seed = seed
    if relaxed:
        # Forward/downward motion gives small baselines at the start of a hop.
        mapping.mapper.init_min_tri_angle = 4.0
        mapping.mapper.init_min_num_inliers = 50
        mapping.mapper.abs_pose_min_num_inliers = 15
        mapping.min_model_size = 3
    return extraction, matching, pairing, verification, mapping


def run_sfm(
    image_dir: Path,
    names: list[str],
    intrinsics: PinholeIntrinsics,
    cfg: VisionConfig,
    work_dir: Path,
    *,
    relaxed: bool = False,
) -> SfmResult:
    """Reconstruct camera poses and sparse points from the images ``names`` in ``image_dir``."""
    import pycolmap

    t0 = time.perf_counter()
    work_dir.mkdir(parents=True, exist_ok=True)
    db_path = work_dir / "database.db"
    sparse_dir = work_dir / "sparse"
    db_path.unlink(missing_ok=True)
    shutil.rmtree(sparse_dir, ignore_errors=True)
    sparse_dir.mkdir(parents=True)
    if cfg.deterministic:
        pycolmap.set_random_seed(cfg.seed)
    extraction, matching, pairing, verification, mapping = _options(cfg, relaxed)

    reader = pycolmap.ImageReaderOptions()
    reader.camera_model = "PINHOLE"
    reader.camera_params = ",".join(f"{v:.10g}" for v in intrinsics.colmap_params())
    pycolmap.extract_features(
        db_path,
        image_dir,
        image_names=names,
        camera_mode=pycolmap.CameraMode.SINGLE,
        reader_options=reader,
        extraction_options=extraction,
        device=pycolmap.Device.cpu,
    )
    pycolmap.match_sequential(
        db_path,
        matching_options=matching,
        pairing_options=pairing,
        verification_options=verification,
        device=pycolmap.Device.cpu,
    )
    models = pycolmap.incremental_mapping(db_path, image_dir, sparse_dir, options=mapping)
    seconds = time.perf_counter() - t0
    if not models:
        return SfmResult(False, "incremental mapping produced no model", len(names), seconds=seconds)
    # Keep the model with the most registered images (there is one unless mapping split the sequence).
    key, rec = max(models.items(), key=lambda kv: kv[1].num_reg_images())
    model_dir = sparse_dir / str(key)
    model_dir.mkdir(parents=True, exist_ok=True)
    rec.write(model_dir)
    rec.export_PLY(sparse_dir / "points3D.ply")

    poses: dict[str, np.ndarray] = {}
    # Multi-threaded mapping registers images out of order: always look them up by name.
    for img in rec.images.values():
        if not img.has_pose:
            continue
        T = np.eye(4)
        T[:3, :4] = img.cam_from_world().inverse().matrix()
        poses[img.name] = T
    pts = np.array([p.xyz for p in rec.points3D.values()]).reshape(-1, 3)
    cols = np.array([p.color for p in rec.points3D.values()], float).reshape(-1, 3) / 255.0
    return SfmResult(
        ok=True,
        reason="",
        num_images=len(names),
        world_from_cam=poses,
        points=pts,
        colors=cols,
        mean_reproj_error_px=float(rec.compute_mean_reprojection_error()),
        model_dir=model_dir,
        seconds=seconds,
    )
