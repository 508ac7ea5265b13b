"""Position correction: align the new hop's dense cloud to the previous hop's (paper, Sec. II-C).

The launch position of a hop is assumed to be the previous landing point; bouncing makes that wrong.
Both clouds see the area around the landing point, but only partly overlap, and plain ICP on partial
overlap tends to lock onto a local minimum. So: align a section of both clouds around the overlap
first, then repeatedly drop the points of the new cloud with no counterpart in the old one (the
non-overlapping part), widen the section and shrink the correspondence distance, and realign.
The unknown is a translation only (gravity and heading come from the parabola fit), so the solver is a
translation-only point-to-plane ICP (3 unknowns, a 3x3 normal-equation solve per iteration, nearest
neighbours from a KD-tree). Open3D's 6-DoF point-to-plane ICP was tried as the engine first: on the
partial overlap of two hops it traded a small rotation against the translation and left 6-8 cm of
error where translation-only ICP leaves < 1 cm (same clouds). A bad alignment is flagged, not applied.

In the mission loop two more things mattered. (1) Where to align: the section is centred on the
ground both clouds cover near the new launch point (:func:`overlap_center`); a fixed point ahead
along the new heading fell outside the previous cloud whenever the rover turned. (2) On gently
rolling ground the geometry hardly fixes x, y, so ICP starts from a colour alignment -- masked NCC of
the two clouds' orthophotos (:func:`coarse_xy`) -- and a weak prior holds x, y there unless the
slopes in the overlap say otherwise. (The large in-loop errors first blamed on ICP were a yaw error
of each cloud, now fixed in hopsim/perception/scale.py: ICP had been aligning correctly to a
previous cloud that was itself rotated by up to 4.7 deg.) (3) A failed turn (88 deg off, seen once in
a 12-hop rolling-hills mission) rotates the new cloud about its launch point; when the colour match at
the commanded yaw fails, the yaw is searched (:func:`_yaw_search`) and applied about the launch point.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hopsim.numerics import dot, gram, inv3, matmul, norm, solve, symmetric_eigh, transform_points
from hopsim.perception.cloud import PointCloud
from hopsim.perception.config import IcpConfig


@dataclass
class IcpResult:
    """The translation to add to the new hop's positions (and cloud); ``applied`` False = rejected."""

    applied: bool
    reason: str
    translation: np.ndarray  # (3,) m; zero when not applied
    fitness: float  # fraction of the new section's points with a counterpart
    rmse_m: float  # inlier RMSE
    iterations: int
    num_points: int  # new-cloud points used in the last round
    coarse_ncc: float = float("nan")  # peak NCC of the colour (orthophoto) alignment; NaN = not run
    yaw_rad: float = 0.0  # turn about the caller's pivot, applied before the translation
    # How well the data support the correction against dead reckoning (no correction): see _support
    support: dict[str, float] = field(default_factory=dict)


def overlap_center(
    prev_cloud: PointCloud,
    new_cloud: PointCloud,
    launch: np.ndarray,
    heading_rad: float,
    cfg: IcpConfig,
    *,
    cell_m: float = 0.5,
    radius_m: float = 8.0,
) -> np.ndarray:
    """Where to align: the centroid of the ground both clouds hold, near the new launch point.

    A fixed point ``lead_m`` ahead along the new heading missed the previous cloud whenever the
    heading turned by more than the camera's half field of view (the previous hop saw the ground
    ahead of *its* heading). The cells both clouds cover, within ``radius_m`` of the launch point (the
    new cloud is most accurate there, the old one covers it on its descent), are the overlap.
    Falls back to the fixed lead point when they share fewer than 8 cells.
    """
    launch = np.asarray(launch, float)[:2]
    lead = launch + cfg.lead_m * np.array([np.cos(heading_rad), np.sin(heading_rad)])

    def cells(pc: PointCloud) -> set[tuple[int, int]]:
        near = np.linalg.norm(pc.points[:, :2] - launch, axis=1) <= radius_m
        ij, counts = np.unique(np.floor(pc.points[near, :2] / cell_m).astype(np.int64), axis=0, return_counts=True)
        return {(int(a), int(b)) for a, b in ij[counts >= 3]}

    common = cells(prev_cloud) & cells(new_cloud)
    if len(common) < 8:
        return lead
    return (np.array(sorted(common), float) + 0.5).mean(0) * cell_m


def _ortho(points: np.ndarray, grey: np.ndarray, lo: np.ndarray, n: int, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean grey value per ``cell`` of an n x n grid from ``lo`` (orthophoto), and the filled mask."""
    ij = np.floor((points[:, :2] - lo) / cell).astype(np.int64)
    ok = np.all((ij >= 0) & (ij < n), axis=1)
    flat = ij[ok, 1] * n + ij[ok, 0]
    cnt = np.bincount(flat, minlength=n * n).reshape(n, n)
    tot = np.bincount(flat, grey[ok], minlength=n * n).reshape(n, n)
    img = np.where(cnt > 0, tot / np.maximum(cnt, 1), 0.0)
    return img, cnt > 0


def coarse_xy(
    prev_cloud: PointCloud,
    new_cloud: PointCloud,
    center_xy: np.ndarray,
    half_m: float,
    max_shift_m: float,
    cell_m: float = 0.05,
) -> tuple[np.ndarray, float]:
    """Horizontal offset (new -> prev) from the clouds' colours: masked NCC of their orthophotos.

    On gently rolling ground the geometry barely constrains a horizontal offset (point-to-plane ICP
    locks in wherever it starts), but the regolith texture does: both clouds carry the surface colour,
    and a top-down image of each, high-passed (the headlight's shading varies between hops, the
    texture does not), correlates sharply. Masked normalised cross-correlation (Padfield 2012) over
    all shifts within ``max_shift_m``; returns (offset (2,), peak NCC).
    """
    from scipy.ndimage import gaussian_filter
    from scipy.signal import fftconvolve

    n = int(np.ceil(2 * half_m / cell_m))
    lo = np.asarray(center_xy, float)[:2] - half_m

    def prep(pc: PointCloud) -> tuple[np.ndarray, np.ndarray]:
        img, mask = _ortho(pc.points, pc.colors.mean(1), lo, n, cell_m)
        m = mask.astype(float)
        # High-pass within the mask: normalised local mean (sigma 0.3 m) subtracted.
        w = gaussian_filter(m, 6) + 1e-9
        hp = np.where(mask, img - gaussian_filter(img * m, 6) / w, 0.0)
        return gaussian_filter(hp, 0.7) * m, m

    f1, m1 = prep(prev_cloud)
    f2, m2 = prep(new_cloud)
    if m1.sum() < 400 or m2.sum() < 400:
        return np.zeros(2), 0.0

    def corr(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # sum_x a(x + s) b(x) for all shifts s
        return fftconvolve(a, b[::-1, ::-1], mode="full")

    overlap = np.maximum(corr(m1, m2), 0)
    s1, s2 = corr(f1, m2), corr(m1, f2)
    num = corr(f1, f2) - s1 * s2 / np.maximum(overlap, 1)
    v1 = corr(f1 * f1, m2) - s1**2 / np.maximum(overlap, 1)
    v2 = corr(m1, f2 * f2) - s2**2 / np.maximum(overlap, 1)
    ncc = num / np.sqrt(np.maximum(v1 * v2, 1e-12))
    k = int(np.ceil(max_shift_m / cell_m))
    c = n - 1  # zero shift in the 'full' output
    win = ncc[c - k : c + k + 1, c - k : c + k + 1]
    valid = overlap[c - k : c + k + 1, c - k : c + k + 1] >= 0.3 * min(m1.sum(), m2.sum())
    win = np.where(valid, win, -1.0)
    i, j = np.unravel_index(int(np.argmax(win)), win.shape)
    peak = float(win[i, j])

    def sub(a: float, b: float, cc: float) -> float:  # parabolic sub-cell refinement
        d = a - 2 * cc + b
        return float(np.clip(0.5 * (a - b) / d, -0.5, 0.5)) if d < 0 else 0.0

    di = sub(win[i - 1, j], win[i + 1, j], peak) if 0 < i < 2 * k else 0.0
    dj = sub(win[i, j - 1], win[i, j + 1], peak) if 0 < j < 2 * k else 0.0
    # Rows are y, columns x; shift s means prev(x + s) ~ new(x): new moves by +s onto prev.
    return np.array([(j + dj - k) * cell_m, (i + di - k) * cell_m]), peak


def rotated_about(pc: PointCloud, yaw_rad: float, pivot: np.ndarray) -> PointCloud:
    """The cloud turned by ``yaw_rad`` about the vertical through ``pivot`` (normals turned too)."""
    R = yaw_matrix(yaw_rad)
    piv = np.asarray(pivot, float)
    return PointCloud(transform_points(pc.points - piv, R, piv), transform_points(pc.normals, R), pc.colors)


def yaw_matrix(yaw_rad: float) -> np.ndarray:
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _yaw_search(
    prev_cloud: PointCloud, new_cloud: PointCloud, pivot: np.ndarray, cfg: IcpConfig
) -> tuple[float, np.ndarray, float]:
    """Best (yaw, xy, NCC peak) of the colour alignment over all yaws about ``pivot`` (the launch point).

    The commanded heading fixes each cloud's yaw; a failed turn (an 88 deg turn error was seen on
    rolling-hills) rotates the whole cloud about the launch point, which no translation can undo.
    A coarse sweep, then a 1 deg refinement around the best; ~60 orthophoto correlations (~5-10 s),
    so it runs only when the alignment at the commanded yaw fails.
    """
    half = cfg.section_m

    def score(yaw_deg: float) -> tuple[float, np.ndarray]:
        xy, peak = coarse_xy(prev_cloud, rotated_about(new_cloud, np.deg2rad(yaw_deg), pivot), pivot, half,
                             cfg.max_correction_m)
        return peak, xy

    step = cfg.yaw_step_deg
    results = {float(y): score(float(y)) for y in np.arange(-180.0, 180.0, step)}
    best = max(results, key=lambda y: results[y][0])
    for y in np.arange(best - step + 1.0, best + step, 1.0):
        if float(y) not in results:
            results[float(y)] = score(float(y))
    best = max(results, key=lambda y: results[y][0])
    return float(np.deg2rad(best)), results[best][1], results[best][0]


def correct_position(
    prev_cloud: PointCloud,
    new_cloud: PointCloud,
    center_xy: np.ndarray | None = None,
    cfg: IcpConfig | None = None,
    *,
    rounds: int = 4,
    iterations: int = 10,
    pivot: np.ndarray | None = None,
) -> IcpResult:
    """Estimate the translation that moves ``new_cloud`` onto ``prev_cloud`` (both world frame, m).

    ``center_xy`` is where both hops see the ground (ahead of the new hop's launch point, which is the
    previous hop's landing estimate); without it, the centre of the overlap of the bounding boxes.
    With ``pivot`` (the new launch point) and the colour alignment failing at the commanded yaw, the
    yaw is searched too; the result then holds ``yaw_rad``: turn the new cloud by it about ``pivot``
    first, then translate. Steps: colour start, ICP rounds, verdict (fitness, RMSE, size, support).
    """
    cfg = cfg or IcpConfig()
    zero = np.zeros(3)
    if len(prev_cloud) < 50 or len(new_cloud) < 50:
        return IcpResult(False, "too few points to align", zero, 0.0, float("nan"), 0, 0)
    if center_xy is None:
        lo = np.maximum(prev_cloud.points[:, :2].min(0), new_cloud.points[:, :2].min(0))
        hi = np.minimum(prev_cloud.points[:, :2].max(0), new_cloud.points[:, :2].max(0))
        if np.any(hi <= lo):
            return IcpResult(False, "the clouds do not overlap", zero, 0.0, float("nan"), 0, 0)
        center_xy = 0.5 * (lo + hi)
    start = _colour_start(prev_cloud, new_cloud, np.asarray(center_xy, float)[:2], cfg, pivot)
    fit = _icp_rounds(prev_cloud, start, cfg, rounds, iterations)
    if fit.failure:
        return IcpResult(False, fit.failure, zero, 0.0, fit.rmse, fit.n_iter, 0)
    support = _support(fit.tree, fit.Q, fit.N, fit.P, fit.t, fit.dist, fit.n_iter)
    reason = _verdict(fit, support, cfg)
    if reason:
        return IcpResult(False, reason, zero, fit.fitness, fit.rmse, fit.n_iter, fit.n_used, support=support)
    return IcpResult(True, "", fit.t, fit.fitness, fit.rmse, fit.n_iter, fit.n_used, start.coarse_peak, start.yaw,
                     support)


@dataclass
class _Start:
    """Where ICP starts: the colour alignment's shift (and yaw), and how strongly it holds x, y."""

    new_cloud: PointCloud  # turned by ``yaw`` about the pivot when the yaw search won
    center_xy: np.ndarray
    t: np.ndarray
    prior: np.ndarray  # per-axis weight (fraction of the point count) pulling t towards the start
    coarse_peak: float = float("nan")
    yaw: float = 0.0


def _colour_start(prev_cloud: PointCloud, new_cloud: PointCloud, center_xy: np.ndarray, cfg: IcpConfig,
                  pivot: np.ndarray | None) -> _Start:
    from scipy.spatial import cKDTree

    start = _Start(new_cloud, center_xy, np.zeros(3), np.zeros(3))
    if not cfg.coarse_xy:
        return start
    xy, start.coarse_peak = coarse_xy(prev_cloud, new_cloud, center_xy, cfg.section_m, cfg.max_correction_m)
    if pivot is not None and cfg.yaw_search and start.coarse_peak < cfg.yaw_search_below_ncc:
        y_best, xy_best, peak_best = _yaw_search(prev_cloud, new_cloud, np.asarray(pivot, float), cfg)
        # Only a clearly better match turns the cloud (the NCC of a wrong yaw is ~0.1-0.25).
        if peak_best >= cfg.yaw_search_below_ncc and peak_best > start.coarse_peak + 0.2:
            start.yaw, xy, start.coarse_peak = y_best, xy_best, peak_best
            start.new_cloud = rotated_about(new_cloud, start.yaw, np.asarray(pivot, float))
            start.center_xy = np.asarray(pivot, float)[:2]
    if start.coarse_peak >= cfg.coarse_min_ncc:
        # Height offset at that shift: median vertical gap between horizontally coincident points.
        new = start.new_cloud
        d2, i2 = cKDTree(prev_cloud.points[:, :2]).query(new.points[:, :2] + xy, distance_upper_bound=0.1)
        hit = np.isfinite(d2)
        if hit.sum() >= 50:
            dz = float(np.median(prev_cloud.points[i2[hit], 2] - new.points[hit, 2]))
            start.t = np.array([xy[0], xy[1], dz])
            start.prior[:2] = cfg.xy_prior
    return start


@dataclass
class _Fit:
    """The state after the ICP rounds (the last round's section, for the support figures)."""

    t: np.ndarray
    failure: str = ""
    fitness: float = 0.0
    rmse: float = float("nan")
    n_used: int = 0
    n_iter: int = 0
    dist: float = 0.0
    tree: object = None
    Q: np.ndarray | None = None
    N: np.ndarray | None = None
    P: np.ndarray | None = None


def _icp_rounds(prev_cloud: PointCloud, start: _Start, cfg: IcpConfig, rounds: int, iterations: int) -> _Fit:
    """Translation-only point-to-plane ICP on a section that grows while the distance shrinks."""
    from scipy.spatial import cKDTree

    new_cloud, center_xy, prior = start.new_cloud, start.center_xy, start.prior
    fit = _Fit(start.t.copy(), dist=cfg.max_dist_m)
    t_prior = start.t.copy()
    half = cfg.section_m
    keep_new = np.ones(len(new_cloud), bool)
    for r in range(rounds):
        # The section: a square around the overlap centre, growing each round.
        sect_prev = np.all(np.abs(prev_cloud.points[:, :2] - center_xy) <= half, axis=1)
        sect_new = keep_new & np.all(np.abs(new_cloud.points[:, :2] + fit.t[:2] - center_xy) <= half, axis=1)
        if sect_prev.sum() < 50 or sect_new.sum() < 50:
            fit.failure = f"section {2 * half:.1f} m has too few points"
            return fit
        Q, N = prev_cloud.points[sect_prev], prev_cloud.normals[sect_prev]
        P = new_cloud.points[sect_new]
        tree = cKDTree(Q)
        for _ in range(iterations):
            d, idx = tree.query(P + fit.t, distance_upper_bound=fit.dist)
            ok = np.isfinite(d)
            if ok.sum() < 30:
                fit.failure = "no correspondences within the section"
                return fit
            n = N[idx[ok]]
            res = np.einsum("ij,ij->i", n, Q[idx[ok]] - P[ok] - fit.t)  # point-to-plane residuals
            # The colour fix holds x, y where the ground is too smooth to move them (A's x, y entries are
            # the squared slopes); steep, rocky overlap still refines them geometrically.
            W = np.diag(prior * ok.sum())
            A = gram(n) + W
            eig = symmetric_eigh(A)[0]  # A is symmetric positive definite: cond = largest / smallest eigenvalue
            if not eig[0] > 0 or eig[-1] / eig[0] > 1e6:
                fit.failure = "flat overlap: the offset is unobservable"
                return fit
            step = solve(A, gram(n, res[:, None])[:, 0] + matmul(W, t_prior - fit.t))
            fit.t = fit.t + step
            fit.n_iter += 1
            if norm(step) < 1e-5:
                break
        d, idx = tree.query(P + fit.t, distance_upper_bound=fit.dist)
        ok = np.isfinite(d)
        fit.fitness = float(ok.mean())
        fit.rmse = float(np.sqrt(np.mean(np.einsum("ij,ij->i", N[idx[ok]], Q[idx[ok]] - P[ok] - fit.t) ** 2)))
        fit.n_used = int(ok.sum())
        fit.tree, fit.Q, fit.N, fit.P = tree, Q, N, P
        # Eliminate the non-overlapping part: new points with no old point within the current distance.
        keep_new[np.nonzero(sect_new)[0][~ok]] = False
        if r < rounds - 1:
            fit.dist = max(fit.dist * 0.5, cfg.min_dist_m)
            half *= cfg.section_growth
    return fit


def _verdict(fit: _Fit, support: dict[str, float], cfg: IcpConfig) -> str:
    """Why the alignment is rejected ('' = applied): poor overlap or fit, too large, or not better
    supported than dead reckoning."""
    if fit.fitness < cfg.min_fitness:
        return f"fitness {fit.fitness:.2f} < {cfg.min_fitness}"
    if fit.rmse > cfg.max_rmse_m:
        return f"rmse {fit.rmse:.3f} m > {cfg.max_rmse_m}"
    if norm(fit.t) > cfg.max_correction_m:
        return f"correction {norm(fit.t):.2f} m > {cfg.max_correction_m}"
    if support["cost_ratio"] > cfg.max_cost_ratio:
        return f"no better than dead reckoning (cost ratio {support['cost_ratio']:.2f} > {cfg.max_cost_ratio})"
    return ""


SUPPORT_NOISE_M = 0.01  # m: the dense cloud's surface noise (median distance to the truth 1.3-2.2 cm)


def _support(tree, Q: np.ndarray, N: np.ndarray, P: np.ndarray, t: np.ndarray, dist: float,
             n_iter: int) -> dict[str, float]:
    """The alignment's support against dead reckoning, on the last round's section.

    ``cost`` is the truncated point-to-plane cost (residuals capped at the correspondence distance,
    unmatched points count the cap): the evidence each hypothesis leaves unexplained. ``cost_ratio`` =
    cost(ICP) / cost(no correction), each plus the square of ``SUPPORT_NOISE_M``; ``sigma_*_m`` = the
    per-axis standard errors of the translation from the normal equations (large where the overlap's
    geometry does not fix an axis).
    """
    def cost(shift: np.ndarray) -> tuple[float, float]:
        d, idx = tree.query(P + shift, distance_upper_bound=dist)
        ok = np.isfinite(d)
        r = np.zeros(len(P))
        r[ok] = np.einsum("ij,ij->i", N[idx[ok]], Q[idx[ok]] - P[ok] - shift)
        capped = np.where(ok, np.minimum(r**2, dist**2), dist**2)
        return float(capped.mean()), float(ok.mean())

    c_icp, _ = cost(t)
    c_dr, fit_dr = cost(np.zeros(3))
    d, idx = tree.query(P + t, distance_upper_bound=dist)
    ok = np.isfinite(d)
    n = N[idx[ok]]
    res = np.einsum("ij,ij->i", n, Q[idx[ok]] - P[ok] - t)
    sigma = np.full(3, np.inf)
    if ok.sum() > 3:
        cov = inv3(gram(n)) * float(dot(res, res)) / max(int(ok.sum()) - 3, 1)
        if np.isfinite(cov).all():  # a singular design leaves the offset unconstrained (sigma inf)
            sigma = np.sqrt(np.clip(np.diag(cov), 0, None))
    floor = SUPPORT_NOISE_M**2  # below the cloud's noise two hypotheses explain the data equally well
    return {"cost_ratio": (c_icp + floor) / (c_dr + floor), "dr_fitness": fit_dr,
            "sigma_x_m": float(sigma[0]), "sigma_y_m": float(sigma[1]), "sigma_z_m": float(sigma[2]),
            "correction_m": norm(t)}
