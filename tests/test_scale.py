"""Parabola scale fit on synthetic trajectories with known g, lever arm and body rotation."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from hopsim.perception.config import ScaleConfig
from hopsim.perception.scale import fit_trajectory, predict_landing

G = 1.62


def _flight(n: int = 17, spin_dps=(5.0, -8.0, 4.0), lever=(0.12, 0.0, 0.1), heading=0.3, noise=0.0, seed=0,
            vel_heading=None):
    """True world poses of a body camera, then mapped into an arbitrary SfM frame (similarity).

    ``vel_heading`` (default: ``heading``) is the launch velocity's azimuth: a tilted launch axis
    swings it off the body's heading.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.15 + 0.02
    p0 = np.array([1.0, -2.0, 0.5])
    vh = heading if vel_heading is None else vel_heading
    v0 = 3.0 * np.array([np.cos(0.8) * np.cos(vh), np.cos(0.8) * np.sin(vh), np.sin(0.8)])
    cog_from_cam = np.eye(4)
    cog_from_cam[:3, :3] = Rotation.from_euler("xyz", [-100, 5, -90], degrees=True).as_matrix()
    cog_from_cam[:3, 3] = lever
    world = []
    for ti in t:
        T = np.eye(4)
        T[:3, :3] = (Rotation.from_euler("z", heading) * Rotation.from_rotvec(np.deg2rad(spin_dps) * ti)).as_matrix()
        T[:3, 3] = p0 + v0 * ti + 0.5 * np.array([0, 0, -G]) * ti**2
        world.append(T @ cog_from_cam)
    world = np.array(world)
    # SfM frame: world = s_true * R_s @ sfm + t_s  =>  sfm = R_s^T (world - t_s) / s_true
    s_true = 0.37
    R_s = Rotation.from_euler("xyz", [40, -25, 110], degrees=True).as_matrix()
    t_s = np.array([3.0, 1.0, -2.0])
    sfm = world.copy()
    sfm[:, :3, :3] = R_s.T @ world[:, :3, :3]
    sfm[:, :3, 3] = (world[:, :3, 3] - t_s) @ R_s / s_true
    sfm[:, :3, 3] += noise * rng.standard_normal((n, 3))
    return t, world, sfm, cog_from_cam, p0, v0, s_true


def test_exact_parabola_with_lever_and_rotation() -> None:
    t, world, sfm, cog_from_cam, p0, v0, s_true = _flight()
    fit = fit_trajectory(t, sfm, cog_from_cam, G, 0.3, p0, ScaleConfig())
    assert fit.ok, fit.reason
    assert abs(fit.scale_m_per_unit / s_true - 1) < 1e-8
    np.testing.assert_allclose(fit.v0_world, v0, atol=1e-7)
    # Poses map back onto the truth (anchored at the true launch, heading from the launch velocity).
    for Ts, Tw in zip(sfm, world, strict=True):
        np.testing.assert_allclose(fit.pose_to_world(Ts), Tw, atol=1e-7)


def test_heading_from_the_body_axis_not_the_tilted_velocity() -> None:
    # The launch axis is tilted 4 deg sideways: the velocity azimuth is off the body heading by that.
    t, world, sfm, cog_from_cam, p0, v0, _ = _flight(vel_heading=0.3 + np.deg2rad(4.0), spin_dps=(1.0, 2.0, 1.0))
    body = fit_trajectory(t, sfm, cog_from_cam, G, 0.3, p0, ScaleConfig(), heading_pose_sfm=sfm[0])
    vel = fit_trajectory(t, sfm, cog_from_cam, G, 0.3, p0, ScaleConfig())
    az = lambda v: np.degrees(np.arctan2(v[1], v[0]))  # noqa: E731
    assert abs(az(body.v0_world) - az(v0)) < 0.05  # only the spin over the first 0.02 s
    assert abs(az(vel.v0_world) - az(v0)) > 3.9  # the velocity reference carries the tilt into the yaw
    np.testing.assert_allclose(body.pose_to_world(sfm[-1])[:3, 3], world[-1][:3, 3], atol=0.01)
    legacy = ScaleConfig(heading_reference="velocity")
    assert np.allclose(fit_trajectory(t, sfm, cog_from_cam, G, 0.3, p0, legacy, sfm[0]).v0_world, vel.v0_world)


def test_ignoring_the_lever_biases_the_fit() -> None:
    t, _world, sfm, cog_from_cam, p0, _, s_true = _flight(lever=(0.4, 0.0, 0.3), spin_dps=(0, 40.0, 0))
    no_lever = cog_from_cam.copy()
    no_lever[:3, 3] = 0
    good = fit_trajectory(t, sfm, cog_from_cam, G, 0.3, p0, ScaleConfig())
    bad = fit_trajectory(t, sfm, no_lever, G, 0.3, p0, ScaleConfig())
    assert abs(good.scale_m_per_unit / s_true - 1) < 1e-8
    # Without the lever the CoG path is not a parabola: biased scale, or flagged as degenerate.
    assert not bad.ok or abs(bad.scale_m_per_unit / s_true - 1) > 1e-3


def test_noisy_fit_tolerance() -> None:
    t, _world, sfm, cog_from_cam, p0, v0, s_true = _flight(noise=0.003)  # ~1 mm in metres
    fit = fit_trajectory(t, sfm, cog_from_cam, G, 0.3, p0, ScaleConfig())
    assert fit.ok
    assert abs(fit.scale_m_per_unit / s_true - 1) < 0.01
    g_world = fit.R_world_from_sfm @ fit.gravity_dir_sfm
    # gravity maps to -z by construction; arctan2(sine, cosine) stays exact near 0, where arccos(1 - 1 ulp)
    # is already 1.2e-6 deg
    assert np.degrees(np.arctan2(np.hypot(g_world[0], g_world[1]), -g_world[2])) < 1e-6
    assert np.linalg.norm(fit.v0_world - v0) < 0.05


def test_degenerate_fits_are_detected() -> None:
    t, _world, sfm, cog_from_cam, p0, _, _ = _flight(n=4)
    assert not fit_trajectory(t, sfm, cog_from_cam, G, 0.0, p0, ScaleConfig()).ok
    # A straight line at constant velocity: no curvature, no scale.
    t = np.arange(12) * 0.15
    line = np.tile(np.eye(4), (12, 1, 1))
    line[:, :3, 3] = np.outer(t, [1.0, 0.5, 0.2]) + 1e-4 * np.random.default_rng(1).standard_normal((12, 3))
    res = fit_trajectory(t, line, np.eye(4), G, 0.0, np.zeros(3), ScaleConfig())
    assert not res.ok and "degenerate" in res.reason


def test_landing_on_flat_ground() -> None:
    t, _world, sfm, cog_from_cam, p0, v0, _ = _flight()
    fit = fit_trajectory(t, sfm, cog_from_cam, G, 0.3, p0, ScaleConfig())
    ground = p0[2] - 0.25
    point, t_land, method = predict_landing(fit, lambda x, y: ground, t[-1], G, 0.15)
    assert method == "ground"
    t_true = 2 * v0[2] / G  # back at launch height
    assert abs(t_land - t_true) < 0.01
    np.testing.assert_allclose(point[:2], (p0 + v0 * t_true)[:2], atol=0.02)
    _, _, method = predict_landing(fit, lambda x, y: float("nan"), t[-1], G, 0.15)
    assert method == "last_frame"


def _frameset(t: np.ndarray, cog_from_cam: np.ndarray):
    from hopsim.render.frames import Frame, FrameSet, PinholeIntrinsics

    img = np.zeros((4, 4, 3), np.uint8)
    frames = [Frame(i, float(ti), img, np.eye(4)) for i, ti in enumerate(t)]
    return FrameSet(PinholeIntrinsics.from_fovy(4, 4, 1.0), frames, cog_from_cam)


def test_a_frame_off_the_fitted_flight_is_dropped_and_the_fit_kept_exact() -> None:
    from hopsim.perception.vision import fit_flight

    # No spin: the heading reference (the earliest kept frame's body axis) is the same in every frame.
    t, _, sfm, cog_from_cam, p0, v0, s_true = _flight(spin_dps=(0.0, 0.0, 0.0))
    t = t - t[0]  # frame 0 at release (t = 0): outside the fit window, constrained by nothing else
    p0 = p0 + v0 * 0.02 + 0.5 * np.array([0, 0, -G]) * 0.02**2  # the CoG and velocity at the new t = 0
    v0 = v0 + np.array([0, 0, -G]) * 0.02
    frames = _frameset(t, cog_from_cam)
    poses = {fr.name: T for fr, T in zip(frames.frames, sfm, strict=True)}
    vc = ScaleConfig()
    fit, offsets, kept = fit_flight(frames, poses, p0, 0.3, vc, G)
    assert fit.ok and len(kept) == len(poses) and max(offsets.values()) < 1e-6
    np.testing.assert_allclose(fit.v0_world, v0, atol=1e-7)

    bad = dict(poses)
    bad["frame_0000.png"] = poses["frame_0000.png"].copy()
    bad["frame_0000.png"][:3, 3] += np.array([0.3, 0.0, 0.0]) / s_true  # 0.3 m off, in SfM units
    fit, offsets, kept = fit_flight(frames, bad, p0, 0.3, vc, G)
    assert "frame_0000.png" not in kept and len(kept) == len(poses) - 1
    assert 0.25 < offsets["frame_0000.png"] < 0.35
    assert fit.ok and abs(fit.scale_m_per_unit / s_true - 1) < 1e-8
    np.testing.assert_allclose(fit.v0_world, v0, atol=1e-7)
