"""SfM wrapper on pycolmap's synthetic dataset (exact ground truth, one thread, fixed seed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pycolmap

from hopsim.perception.config import SfmConfig
from hopsim.perception.metrics import _umeyama
from hopsim.perception.sfm import map_database


def _synthetic_db(tmp_path: Path, n_frames: int = 10) -> tuple[pycolmap.Reconstruction, Path]:
    pycolmap.set_random_seed(0)
    opt = pycolmap.SyntheticDatasetOptions()
    opt.num_rigs = 1
    opt.num_cameras_per_rig = 1
    opt.num_frames_per_rig = n_frames
    opt.num_points3D = 300
    opt.camera_model_id = pycolmap.CameraModelId.PINHOLE
    opt.camera_params = [500.0, 500.0, 320.0, 240.0]
    opt.camera_width, opt.camera_height = 640, 480
    opt.match_config = pycolmap.SyntheticDatasetMatchConfig.EXHAUSTIVE
    db_path = tmp_path / "database.db"
    db = pycolmap.Database.open(db_path)
    truth = pycolmap.synthesize_dataset(opt, db)
    db.close()
    return truth, db_path


def test_map_database_recovers_synthetic_poses(tmp_path: Path) -> None:
    truth, db_path = _synthetic_db(tmp_path)
    names = sorted(im.name for im in truth.images.values())
    cfg = SfmConfig(deterministic=True, seed=0)
    res = map_database(db_path, tmp_path, names, cfg, tmp_path / "sparse")
    assert res.ok, res.reason
    assert res.num_registered == len(names)
    assert res.mean_reproj_error_px < 0.01  # noise-free observations
    assert (tmp_path / "sparse" / "0" / "images.bin").exists()
    # Poses are looked up by name (registration order differs from name order).
    C_est = np.array([res.world_from_cam[n][:3, 3] for n in names])
    C_true = np.array([truth.find_image_with_name(n).projection_center() for n in names])
    s, R, t = _umeyama(C_est, C_true)
    rmse = np.sqrt(((s * C_est @ R.T + t - C_true) ** 2).sum(1).mean())
    extent = np.linalg.norm(np.ptp(C_true, axis=0))
    assert rmse < 1e-4 * extent
    # Rotations agree once the similarity is removed.
    for n in names:
        R_est = R @ res.world_from_cam[n][:3, :3]
        R_true = truth.find_image_with_name(n).cam_from_world().inverse().matrix()[:3, :3]
        angle = np.degrees(np.arccos(np.clip((np.trace(R_est.T @ R_true) - 1) / 2, -1, 1)))
        assert angle < 0.01


def test_map_database_is_deterministic(tmp_path: Path) -> None:
    truth, db_path = _synthetic_db(tmp_path, n_frames=6)
    names = sorted(im.name for im in truth.images.values())
    cfg = SfmConfig(deterministic=True, seed=3)
    a = map_database(db_path, tmp_path, names, cfg, tmp_path / "a")
    b = map_database(db_path, tmp_path, names, cfg, tmp_path / "b")
    assert a.ok and b.ok
    for n in names:
        np.testing.assert_allclose(a.world_from_cam[n], b.world_from_cam[n], atol=1e-12)


def test_provided_init_pairs_are_tried_once_per_relaxation(tmp_path: Path, monkeypatch) -> None:
    """COLMAP repeats a provided pair init_num_trials times per relaxation, each failing alike (seconds of a
    hop): our pairs get one trial; COLMAP's own choice (-1, -1) keeps its default, each trial another pair."""
    truth, db_path = _synthetic_db(tmp_path)
    names = sorted(im.name for im in truth.images.values())
    seen: list[tuple[tuple[int, int], int]] = []
    real = pycolmap.incremental_mapping

    def spy(db, images, out, options):
        seen.append(((options.init_image_id1, options.init_image_id2), options.init_num_trials))
        # Fail the provided pairs so that the fallback runs too.
        return real(db, images, out, options=options) if options.init_image_id1 == -1 else {}

    monkeypatch.setattr(pycolmap, "incremental_mapping", spy)
    res = map_database(db_path, tmp_path, names, SfmConfig(deterministic=True, seed=0), tmp_path / "sparse")
    assert res.ok and res.num_registered == len(names)
    provided = [trials for pair, trials in seen if pair != (-1, -1)]
    assert provided and all(t == 1 for t in provided)
    assert seen[-1] == ((-1, -1), pycolmap.IncrementalPipelineOptions().init_num_trials)
