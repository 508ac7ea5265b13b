"""Metric scale, gravity and launch velocity from the ballistic flight (paper, Sec. II-B).

In flight only gravity acts, so the centre of gravity follows x(t) = a + b t + c t^2 in the SfM frame;
the known |g| then fixes the scale: s = |g| / (2 |c|) metres per SfM unit, and c / |c| is the gravity
direction. The camera is not at the CoG: with R_i the camera rotation from SfM and the lever arm t_bc
(camera position in the body frame, metres), CoG_i = C_i - R_i R_bc^T t_bc / s. The lever term depends
on the scale, so camera centres, lever and parabola are fitted jointly with the constraint |c| = g / (2 s).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from hopsim.numerics import dot, gram, inv3, lstsq, matmul, norm, transform_points
from hopsim.perception.config import ScaleConfig


@dataclass
class ScaleResult:
    """The SfM -> metric world similarity and the fitted ballistic state (world frame, metres)."""

    ok: bool
    reason: str
    scale_m_per_unit: float = float("nan")
    gravity_dir_sfm: np.ndarray | None = None  # (3,) unit, SfM frame
    R_world_from_sfm: np.ndarray | None = None  # (3, 3)
    origin_sfm: np.ndarray | None = None  # (3,) CoG at t = 0 in the SfM frame
    launch_world: np.ndarray | None = None  # (3,) where origin_sfm maps to (the caller's launch estimate)
    v0_world: np.ndarray | None = None  # (3,) launch velocity, m/s
    rms_residual_m: float = float("nan")
    curvature_snr: float = float("nan")

    def points_to_world(self, pts_sfm: np.ndarray) -> np.ndarray:
        assert self.R_world_from_sfm is not None and self.origin_sfm is not None and self.launch_world is not None
        moved = transform_points(np.asarray(pts_sfm) - self.origin_sfm, self.R_world_from_sfm)
        return self.scale_m_per_unit * moved + self.launch_world

    def pose_to_world(self, world_from_cam_sfm: np.ndarray) -> np.ndarray:
        assert self.R_world_from_sfm is not None
        T = np.eye(4)
        T[:3, :3] = matmul(self.R_world_from_sfm, world_from_cam_sfm[:3, :3])
        T[:3, 3] = self.points_to_world(world_from_cam_sfm[:3, 3][None])[0]
        return T

    def cog_world(self, t: np.ndarray, gravity_mps2: float) -> np.ndarray:
        """CoG position on the fitted parabola at times ``t`` (s), (N, 3)."""
        assert self.launch_world is not None and self.v0_world is not None
        t = np.atleast_1d(np.asarray(t, float))[:, None]
        return self.launch_world + self.v0_world * t + 0.5 * np.array([0.0, 0.0, -gravity_mps2]) * t**2


def _world_rotation(g_dir: np.ndarray, b: np.ndarray, heading_rad: float) -> np.ndarray | None:
    """Rotation SfM -> world: gravity to -z, the horizontal part of ``b`` to the commanded heading.

    ``b`` is the reference direction in the SfM frame: the body's forward axis at release (see
    :func:`fit_trajectory`) or the launch velocity.
    """
    up = -g_dir
    b_h = b - dot(b, up) * up
    if norm(b_h) < 1e-3 * norm(b):
        return None  # vertical reference: heading unobservable
    u = b_h / norm(b_h)
    v = np.cross(up, u)
    ch, sh = np.cos(heading_rad), np.sin(heading_rad)
    ex = ch * u - sh * v
    ey = sh * u + ch * v
    return np.stack([ex, ey, up])


def fit_trajectory(
    times_s: np.ndarray,
    world_from_cam_sfm: np.ndarray,
    cog_from_cam: np.ndarray,
    gravity_mps2: float,
    heading_rad: float,
    launch_estimate: np.ndarray,
    cfg: ScaleConfig,
    heading_pose_sfm: np.ndarray | None = None,
) -> ScaleResult:
    """Fit the CoG parabola to the registered camera poses (``world_from_cam_sfm``: (N, 4, 4)).

    The world yaw is fixed by ``heading_rad``, the commanded heading, which is the azimuth of the
    body's forward axis (the rover turned its body to it). With ``heading_pose_sfm`` (the SfM camera
    pose of the earliest frame, ideally the one at release) that axis is taken from the camera;
    without it, from the launch velocity. The body axis is the better reference: the launch
    direction's injected tilt swings the velocity azimuth by up to ~4 deg off the body heading (the
    spring axis tilts, the body does not), which put 0.35 m of lateral error on a 4.5 m hop, while the
    body axis is off only by the turn error (< 0.5 deg) and the slow in-flight spin.
    """
    t = np.asarray(times_s, float)
    T = np.asarray(world_from_cam_sfm, float)
    n = len(t)
    if n < 5:
        return ScaleResult(False, f"degenerate fit: only {n} registered frames (need >= 5)")
    C = T[:, :3, 3]
    # w_i: the lever arm rotated into the SfM frame, still in metres (divided by s below).
    R_bc = cog_from_cam[:3, :3]
    w = np.einsum("nij,j->ni", T[:, :3, :3], matmul(R_bc.T, cog_from_cam[:3, 3]))
    A = np.stack([np.ones(n), t, t**2], axis=1)
    extent = norm(C.max(0) - C.min(0))
    if extent <= 0:
        return ScaleResult(False, "degenerate fit: the camera did not move")

    fit = _constrained_fit(A, C, w, gravity_mps2, extent, cfg)
    if isinstance(fit, ScaleResult):
        return fit
    coef, s, snr, rms = fit
    return _oriented(coef, s, snr, rms, R_bc, heading_pose_sfm, heading_rad, launch_estimate, cfg)


def _constrained_fit(A: np.ndarray, C: np.ndarray, w: np.ndarray, gravity_mps2: float, extent: float,
                     cfg: ScaleConfig) -> tuple[np.ndarray, float, float, float] | ScaleResult:
    """The 9-parameter parabola fit with the lever arm scaled by the curvature: (coef (3, 3), scale m per
    SfM unit, curvature SNR, rms residual in SfM units), or the failed result saying why."""
    n = len(A)
    try:  # initial guess without the lever
        coef0 = lstsq(A, C)
    except np.linalg.LinAlgError:
        return ScaleResult(False, "degenerate fit: singular time design (repeated time stamps?)")

    def residual(p: np.ndarray) -> np.ndarray:
        coef = p.reshape(3, 3)
        k = 2 * norm(coef[2]) / gravity_mps2  # 1 / s, SfM units per metre
        return (C - matmul(A, coef) - k * w).ravel()

    sol = least_squares(residual, coef0.ravel(), method="lm", xtol=1e-12, ftol=1e-12)
    coef = sol.x.reshape(3, 3)
    res = sol.fun.reshape(n, 3)
    rms = float(np.sqrt((res**2).sum(1).mean()))
    dof = max(3 * n - 9, 1)
    sigma2 = float((res**2).sum()) / dof
    # Curvature uncertainty from the (linear) design: var(c_k) = sigma^2 [(A^T A)^-1]_22 per axis.
    var_c = sigma2 * inv3(gram(A))[2, 2]  # inf/NaN when the design is singular
    if not np.isfinite(var_c):
        return ScaleResult(False, "degenerate fit: singular time design (repeated time stamps?)")
    cnorm = norm(coef[2])
    snr = cnorm / np.sqrt(3 * var_c) if var_c > 0 else float("inf")
    if cnorm <= 0 or snr < cfg.min_curvature_snr:
        return ScaleResult(
            False,
            f"degenerate fit: curvature SNR {snr:.1f} < {cfg.min_curvature_snr}",
            curvature_snr=snr,
            rms_residual_m=rms,
        )
    s = gravity_mps2 / (2 * cnorm)
    if rms / extent > cfg.max_fit_residual_frac:
        return ScaleResult(
            False,
            f"degenerate fit: residual {rms / extent:.3f} of the extent (not a parabola)",
            curvature_snr=snr,
            rms_residual_m=rms * s,
        )
    return coef, s, snr, rms


def _oriented(coef: np.ndarray, s: float, snr: float, rms: float, R_bc: np.ndarray,
              heading_pose_sfm: np.ndarray | None, heading_rad: float, launch_estimate: np.ndarray,
              cfg: ScaleConfig) -> ScaleResult:
    """The fitted flight turned into the world: gravity to -z, the heading reference to ``heading_rad``."""
    a, b, c = coef
    g_dir = c / norm(c)
    ref = b
    if heading_pose_sfm is not None and cfg.heading_reference == "body":
        ref = matmul(matmul(np.asarray(heading_pose_sfm, float)[:3, :3], R_bc.T), np.array([1.0, 0.0, 0.0]))
    R = _world_rotation(g_dir, ref, heading_rad)
    if R is None and ref is not b:
        R = _world_rotation(g_dir, b, heading_rad)  # body axis vertical (cannot happen on a hop): velocity
    if R is None:
        return ScaleResult(False, "degenerate fit: no horizontal launch velocity to fix the heading")
    return ScaleResult(
        ok=True,
        reason="",
        scale_m_per_unit=s,
        gravity_dir_sfm=g_dir,
        R_world_from_sfm=R,
        origin_sfm=a,
        launch_world=np.asarray(launch_estimate, float).copy(),
        v0_world=s * matmul(R, b),
        rms_residual_m=rms * s,
        curvature_snr=snr,
    )


def predict_landing(
    fit: ScaleResult,
    ground_height: Callable[[float, float], float],
    t_last_s: float,
    gravity_mps2: float,
    frame_interval_s: float,
) -> tuple[np.ndarray, float, str]:
    """Where the CoG comes down: the parabola meets the ground (from the cloud) at the launch clearance.

    ``ground_height(x, y)`` returns NaN where the cloud has no data. Returns (CoG point, time s, method).
    Fallback when the ground under the descent is unknown: the parabola half a frame after the last frame.
    """
    assert fit.launch_world is not None
    g0 = ground_height(float(fit.launch_world[0]), float(fit.launch_world[1]))
    ts = np.arange(t_last_s, t_last_s + 5.0, 0.005)
    path = fit.cog_world(ts, gravity_mps2)
    if np.isfinite(g0):
        clearance = fit.launch_world[2] - g0
        gz = np.array([ground_height(float(p[0]), float(p[1])) for p in path])
        known = np.isfinite(gz)
        hit = np.nonzero(known & (path[:, 2] - np.where(known, gz, 0.0) <= clearance))[0]
        if len(hit) and (hit[0] == 0 or known[: hit[0]].mean() > 0.5):
            return path[hit[0]], float(ts[hit[0]]), "ground"
    t_land = t_last_s + 0.5 * frame_interval_s
    return fit.cog_world(t_land, gravity_mps2)[0], t_land, "last_frame"
