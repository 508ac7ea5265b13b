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
from typing import Any

import numpy as np

from hopsim.perception.config import SfmConfig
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


def _options(cfg: SfmConfig, relaxed: bool):  # -> tuple of pycolmap options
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
    # The explicit mid-flight pair is 4-6 frames apart: 16 deg (default) is more than it always has.
    mapping.mapper.init_min_tri_angle = 8.0
    if relaxed:
        mapping.mapper.init_min_tri_angle = 4.0  # forward/downward motion: small angles early in a hop
        mapping.mapper.init_min_num_inliers = 50
        mapping.mapper.abs_pose_min_num_inliers = 15
        mapping.min_model_size = 3
    return extraction, matching, pairing, verification, mapping


def _image_ids(db_path: Path) -> dict[str, int]:
    import pycolmap

    db = pycolmap.Database.open(db_path)
    try:
        return {im.name: int(im.image_id) for im in db.read_all_images()}
    finally:
        db.close()


def _init_pairs(db_path: Path, names: list[str], relaxed: bool) -> list[tuple[int, int]]:
    """Initial image pairs to try, in order; (-1, -1) lets COLMAP choose.

    Seeding the model mid-flight, a few frames apart, puts the first baseline where it is wide and mostly
    sideways to the view. Letting COLMAP pick sometimes chose the first frames (short baseline, near-planar
    ground) and converged to a warped model (1.1-1.3 px error, 30 % spread of the scale along the path) that
    only the parabola fit caught. One mid pair is not always enough: on a rolling-hills hop (16 frames)
    pairs (6, 10) and (5, 11) failed and COLMAP's own choice was warped, while (7, 11) gave 0.35 px and a
    good fit. So several pairs around the middle are tried (each costs ~1 s), in both the first try and
    the relaxed retry, before COLMAP chooses.
    """
    if len(names) < 5:
        return [(-1, -1)]
    ids = _image_ids(db_path)
    mid = len(names) // 2
    pairs: list[tuple[int, int]] = []
    for shift in (0, 1, -1, 2, -2):
        for gap in (4, 6) if not relaxed else (4, 6, 3):
            i1, i2 = mid + shift - gap // 2, mid + shift + (gap - gap // 2)
            if 0 <= i1 < i2 < len(names) and names[i1] in ids and names[i2] in ids:
                pair = (ids[names[i1]], ids[names[i2]])
                if pair not in pairs:
                    pairs.append(pair)
    return [*pairs[:MAX_INIT_PAIRS], (-1, -1)]


PROVIDED_PAIR_TRIALS = 1  # COLMAP's init trials for a pair we provide (see map_database)
MAX_INIT_PAIRS = 8  # bounds the mapping time of a hard hop (~1 s per failed try)
MAX_MEAN_REPROJ_PX = 0.7  # good hop models have 0.25-0.35 px; warped ones 1.1-1.3 px


def run_sfm(
    image_dir: Path,
    names: list[str],
    intrinsics: PinholeIntrinsics,
    cfg: SfmConfig,
    work_dir: Path,
    *,
    relaxed: bool = False,
) -> SfmResult:
    """Reconstruct camera poses and sparse points from the images ``names`` in ``image_dir``."""
    import pycolmap

    t0 = time.perf_counter()
    pycolmap.logging.minloglevel = 1  # warnings and up: COLMAP's per-image INFO lines flood the mission log
    work_dir.mkdir(parents=True, exist_ok=True)
    db_path = work_dir / "database.db"
    sparse_dir = work_dir / "sparse"
    db_path.unlink(missing_ok=True)
    shutil.rmtree(sparse_dir, ignore_errors=True)
    sparse_dir.mkdir(parents=True)
    if cfg.deterministic:
        pycolmap.set_random_seed(cfg.seed)
    extraction, matching, pairing, verification, _ = _options(cfg, relaxed)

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
    result = map_database(db_path, image_dir, names, cfg, sparse_dir, relaxed=relaxed)
    result.seconds = time.perf_counter() - t0
    return result


def map_database(
    db_path: Path, image_dir: Path, names: list[str], cfg: SfmConfig, sparse_dir: Path, *, relaxed: bool = False
) -> SfmResult:
    """Incremental mapping of a matched COLMAP database; the model is written to ``sparse_dir/0``."""
    import pycolmap

    t0 = time.perf_counter()
    sparse_dir.mkdir(parents=True, exist_ok=True)
    if cfg.deterministic:
        pycolmap.set_random_seed(cfg.seed)
    mapping = _options(cfg, relaxed)[-1]
    rec = None
    best_key = (-1, 0.0)
    default_trials = mapping.init_num_trials
    for attempt in _init_pairs(db_path, names, relaxed):
        mapping.init_image_id1, mapping.init_image_id2 = attempt
        # COLMAP retries a *provided* pair init_num_trials (200) times at each of its 4 threshold
        # relaxations; every retry of the same pair failed the same way (~4 ms each: 0.6-2.3 s of a
        # 15-20 image hop's mapping). One trial per relaxation: mapping x0.34 on 17 benchmark hops, the
        # same models to the last bit. COLMAP's own choice (-1, -1) keeps its trials (each another pair).
        mapping.init_num_trials = default_trials if attempt == (-1, -1) else PROVIDED_PAIR_TRIALS
        out = sparse_dir / f"try_{attempt[0]}_{attempt[1]}"
        shutil.rmtree(out, ignore_errors=True)  # left by a failed earlier mapping of this database
        out.mkdir()
        models = pycolmap.incremental_mapping(db_path, image_dir, out, options=mapping)
        if not models:
            continue
        # The model with the most registered images (there is one unless mapping split the sequence).
        cand = max(models.values(), key=lambda m: m.num_reg_images())
        err = float(cand.compute_mean_reprojection_error())
        enough = cand.num_reg_images() >= 0.6 * len(names)
        # Fallback order when no try passes: enough images first, then the lower reprojection error.
        key = (int(enough), -err)
        if key > best_key:
            rec, best_key = cand, key
        if enough and err <= MAX_MEAN_REPROJ_PX:
            break
    seconds = time.perf_counter() - t0
    if rec is None:
        return SfmResult(False, "incremental mapping produced no model", len(names), seconds=seconds)
    model_dir = sparse_dir / "0"
    model_dir.mkdir(parents=True, exist_ok=True)
    rec.write(model_dir)
    for tried in sparse_dir.glob("try_*"):
        shutil.rmtree(tried, ignore_errors=True)
    rec.export_PLY(sparse_dir / "points3D.ply")

    return _sfm_result(rec, names, model_dir, seconds)


def _sfm_result(rec: Any, names: list[str], model_dir: Path, seconds: float) -> SfmResult:
    """The mapped model's camera poses (by image name), sparse points and colours."""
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
