"""Dense reconstruction on the CPU: multi-view plane sweep + TSDF fusion + PCA normals.

COLMAP's patch-match stereo needs CUDA, and rectified two-view stereo does not suit a hop: in the
descending half the epipole lies inside the image. So each registered frame gets a depth map from a
fronto-parallel plane sweep (planes uniform in inverse depth over the range the sparse points give;
7x7 ZNCC against neighbours i+-1, i+-2; the best two views averaged so one occluded or out-of-view
neighbour does not veto a pixel; sub-plane parabola refinement), a cross-view consistency filter, and
Open3D's tensor VoxelBlockGrid TSDF (the legacy ScalableTSDFVolume returned almost no points).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from hopsim.numerics import inv3, matmul, rigid_inverse, transform_points
from hopsim.perception.cloud import PointCloud
from hopsim.perception.config import DenseConfig, PerceptionConfig
from hopsim.perception.normals import estimate_normals, voxel_downsample
from hopsim.render.frames import PinholeIntrinsics


@dataclass
class DenseResult:
    ok: bool
    reason: str
    cloud: PointCloud = field(default_factory=PointCloud.empty)
    depth_maps: dict[str, np.ndarray] = field(default_factory=dict)  # name -> (h, w) m, 0 = no depth
    intrinsics: PinholeIntrinsics | None = None  # of the depth maps
    timing_s: dict[str, float] = field(default_factory=dict)


def scaled_intrinsics(intr: PinholeIntrinsics, width: int) -> PinholeIntrinsics:
    """Intrinsics of the image resized to ``width`` (pixel-centre convention: c scales with the size)."""
    f = width / intr.width
    h = round(intr.height * f)
    fy = h / intr.height
    return PinholeIntrinsics(width, h, intr.fx * f, intr.fy * fy, intr.cx * f, intr.cy * fy)


def _box(img: np.ndarray, k: int) -> np.ndarray:
    return cv2.boxFilter(img, cv2.CV_32F, (k, k), borderType=cv2.BORDER_REFLECT)


def neighbour_offsets(step: int) -> tuple[int, ...]:
    """Source views of frame i: i +- step, i +- 2 step (a wider baseline halves the depth noise at range)."""
    return (-2 * step, -step, step, 2 * step)


@dataclass(frozen=True)
class PlaneFamily:
    """Sweep planes n . X = d in the reference camera's frame, one unit normal ``n`` and offsets ``d`` (m)."""

    normal_cam: np.ndarray  # (3,) unit; n . ray > 0 for the rays that can meet the planes
    offsets_m: np.ndarray  # (P,) plane offsets, uniform in 1 / d


def _fronto_family(depth_range: tuple[float, float], planes: int) -> PlaneFamily:
    """Planes at constant depth (n = optical axis, d = depth), uniform in inverse depth over ``depth_range``."""
    inv_d = np.linspace(1.0 / depth_range[0], 1.0 / depth_range[1], planes)
    return PlaneFamily(np.array([0.0, 0.0, 1.0]), 1.0 / inv_d)


def _pixel_rays(K: np.ndarray, w: int, h: int) -> np.ndarray:
    """(h, w, 3) rays through the pixel centres (i + 0.5, K's convention), scaled to z = 1."""
    u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    return matmul(np.stack([u, v, np.ones_like(u)], -1), inv3(K).T)


def sweep_depth(
    ref: np.ndarray,
    srcs: list[np.ndarray],
    K: np.ndarray,
    ref_cam_from_world: np.ndarray,
    src_cam_from_world: list[np.ndarray],
    depth_range: tuple[float, float],
    cfg: DenseConfig,
    families: list[PlaneFamily] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Plane-sweep depth map of ``ref`` (grey float32). Returns (depth m, 0 = invalid; best score).

    ``families`` default to fronto-parallel planes (n = optical axis, d = depth) over ``depth_range``;
    with several, each pixel keeps the family whose best plane scores highest.
    """
    if families is None:
        families = [_fronto_family(depth_range, cfg.planes)]
    h, w = ref.shape
    Kinv = inv3(K)
    rays = _pixel_rays(K, w, h)  # z = 1: depth = d / (n . ray)
    depth = np.zeros((h, w), np.float32)
    score = np.full((h, w), -1.0, np.float32)
    for fam in families:
        cos = matmul(rays, fam.normal_cam)
        d, s = _sweep_family(ref, srcs, K, Kinv, ref_cam_from_world, src_cam_from_world, fam, cfg)
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.where((d > 0) & (cos > 1e-3), d / cos, 0.0).astype(np.float32)
        better = (z > 0) & (s > score)
        depth[better] = z[better]
        score = np.maximum(score, np.where(z > 0, s, -1.0)).astype(np.float32)
    return depth, score


def _view_zncc(ref: np.ndarray, src: np.ndarray, H: np.ndarray, mu_r: np.ndarray, var_r: np.ndarray, k: int,
               ones: np.ndarray, window: np.ndarray) -> np.ndarray:
    """ZNCC of ``ref`` against ``src`` warped by the plane's homography (-1 where the window leaves ``src``).

    warped(x) = src(H x). Out-of-image pixels are flagged by a warped mask (NaN borders would poison
    boxFilter's running sums along the whole row); a window counts only if all of it is inside (erosion
    of the mask: the same as its box mean being 1, at a fraction of the cost)."""
    h, w = ref.shape
    warped = cv2.warpPerspective(src, H, (w, h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP)
    inside = cv2.warpPerspective(ones, H, (w, h), flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP)
    outside = cv2.erode(inside, window, borderType=cv2.BORDER_REFLECT) == 0
    mu_s = _box(warped, k)
    var_s = _box(warped * warped, k)
    var_s -= mu_s * mu_s
    cov = _box(ref * warped, k)
    cov -= mu_r * mu_s
    var_s *= var_r
    np.maximum(var_s, 1e-6, out=var_s)
    np.sqrt(var_s, out=var_s)
    cov /= var_s  # the ZNCC
    cov[outside] = -1.0
    return cov


def _refined_offsets(scores: np.ndarray, inv_d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(plane offset m per pixel, refined by a parabola through the best plane's neighbours; its score;
    whether the best plane is an inner one of the sweep)."""
    h, w = scores.shape[1:]
    best = scores.argmax(0)
    rows, cols = np.indices((h, w))
    s0 = scores[best, rows, cols]
    inner = (best > 0) & (best < len(inv_d) - 1)
    bm, bp = np.clip(best - 1, 0, None), np.clip(best + 1, None, len(inv_d) - 1)
    sm, sp = scores[bm, rows, cols], scores[bp, rows, cols]
    denom = sm - 2 * s0 + sp
    off = np.where(inner & (denom < -1e-6), 0.5 * (sm - sp) / np.where(denom < -1e-6, denom, -1.0), 0.0)
    q = np.interp(best + np.clip(off, -0.5, 0.5), np.arange(len(inv_d)), inv_d)
    return (1.0 / q).astype(np.float32), s0, inner


def _sweep_family(
    ref: np.ndarray,
    srcs: list[np.ndarray],
    K: np.ndarray,
    Kinv: np.ndarray,
    ref_cam_from_world: np.ndarray,
    src_cam_from_world: list[np.ndarray],
    family: PlaneFamily,
    cfg: DenseConfig,
) -> tuple[np.ndarray, np.ndarray]:
    """Best plane offset per pixel (m, 0 = invalid) and its best-two-views ZNCC, for one plane family."""
    k = cfg.zncc_window
    h, w = ref.shape
    inv_d = 1.0 / family.offsets_m
    mu_r = _box(ref, k)
    var_r = np.maximum(_box(ref * ref, k) - mu_r**2, 0)
    rel = [matmul(S, rigid_inverse(ref_cam_from_world)) for S in src_cam_from_world]  # src_from_ref
    n = family.normal_cam
    to_centre = np.array([[1.0, 0, 0.5], [0, 1, 0.5], [0, 0, 1]])  # OpenCV pixel index -> K's coordinates
    to_int = inv3(to_centre)
    ones = np.ones((h, w), np.uint8)
    window = np.ones((k, k), np.uint8)
    scores = np.empty((len(inv_d), h, w), np.float32)
    for p, q in enumerate(inv_d):
        # The best two views' scores, kept as a running top-2 (a sort over the views cost half the
        # sweep); -1 stands for a missing view.
        best1 = np.full((h, w), -1.0, np.float32)
        best2 = np.full((h, w), -1.0, np.float32)
        for src, T in zip(srcs, rel, strict=True):
            # Points on the plane n . X = d map by X_src = (R + t n^T / d) X_ref. K puts pixel centres at
            # i + 0.5, OpenCV's warp at i: conjugate by the half-pixel shift (without it the depths came
            # out 0.5 % short with depth planes and 1.2 % with ground planes, on a rendered flat plane).
            H = matmul(matmul(matmul(matmul(to_int, K), T[:3, :3] + np.outer(T[:3, 3], n) * q), Kinv), to_centre)
            cov = _view_zncc(ref, src, H, mu_r, var_r, k, ones, window)
            np.maximum(best2, np.minimum(best1, cov), out=best2)
            np.maximum(best1, cov, out=best1)
        # Best two views averaged: robust to one occluded / out-of-view neighbour.
        scores[p] = 0.5 * (best1 + best2)
    offset, s0, inner = _refined_offsets(scores, inv_d)
    texture = np.sqrt(var_r) >= cfg.min_texture_std / 255.0
    good = inner & (s0 >= cfg.min_zncc) & texture
    offset[~good] = 0.0
    return offset, s0


def consistency_filter(
    depths: list[np.ndarray], K: np.ndarray, cam_from_world: list[np.ndarray], rel_tol: float, min_agree: int = 1,
    per_side: int = 2, computed: list[int] | None = None,
) -> list[np.ndarray]:
    """Keep a pixel only if at least ``min_agree`` neighbouring depth maps see the same 3-D point.

    The neighbours of a map are the ``per_side`` nearest frames on each side among ``computed`` (the frames
    a depth map was computed for; default all): with ``stride`` > 1 the frames between carry none,
    so fixed offsets would find nothing to agree with.
    """
    h, w = depths[0].shape
    rays = _pixel_rays(K, w, h)
    computed = list(range(len(depths))) if computed is None else computed
    out = []
    for i, D in enumerate(depths):
        valid = D > 0
        if i not in computed or not valid.any():
            out.append(D)
            continue
        k = computed.index(i)
        neighbours = computed[max(0, k - per_side):k] + computed[k + 1:k + 1 + per_side]
        X = rays[valid] * D[valid, None]
        world_from_cam_i = rigid_inverse(cam_from_world[i])
        world = transform_points(X, world_from_cam_i[:3, :3], world_from_cam_i[:3, 3])
        agree = np.zeros(len(X), int)
        for j in neighbours:
            Y = transform_points(world, cam_from_world[j][:3, :3], cam_from_world[j][:3, 3])
            z = Y[:, 2]
            with np.errstate(divide="ignore", invalid="ignore"):
                px = transform_points(Y, K)
                uj = np.floor(px[:, 0] / z).astype(np.int64)
                vj = np.floor(px[:, 1] / z).astype(np.int64)
            inside = (z > 0) & (uj >= 0) & (uj < w) & (vj >= 0) & (vj < h)
            dj = np.zeros(len(X), np.float32)
            dj[inside] = depths[j][vj[inside], uj[inside]]
            agree += (dj > 0) & (np.abs(dj - z) < rel_tol * z)
        keep = np.zeros_like(valid)
        keep[valid] = agree >= min_agree
        out.append(np.where(keep, D, 0.0).astype(np.float32))
    return out


def fuse_tsdf(
    depths: list[np.ndarray],
    colors: list[np.ndarray],
    K: np.ndarray,
    cam_from_world: list[np.ndarray],
    cfg: DenseConfig,
    depth_max: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate depth maps into a VoxelBlockGrid TSDF and extract surface points and colours."""
    import open3d as o3d
    import open3d.core as o3c

    vbg = o3d.t.geometry.VoxelBlockGrid(
        attr_names=("tsdf", "weight", "color"),
        attr_dtypes=(o3c.float32, o3c.float32, o3c.float32),
        attr_channels=((1), (1), (3)),
        voxel_size=cfg.tsdf_voxel_m,
        block_resolution=8,
        block_count=20000,  # initial capacity: the CPU hash map grows when needed
        device=o3c.Device("CPU:0"),
    )
    Kt = o3c.Tensor(K, o3c.float64)
    integrated = 0
    for D, C, T in zip(depths, colors, cam_from_world, strict=True):
        if not (D > 0).any():
            continue  # Open3D aborts on a frame that touches no block
        depth = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(D[..., None], np.float32)))
        color = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(C, np.float32)))
        ext = o3c.Tensor(T, o3c.float64)
        coords = vbg.compute_unique_block_coordinates(depth, Kt, ext, 1.0, depth_max, cfg.tsdf_trunc_voxels)
        if len(coords) == 0:
            continue  # every depth beyond depth_max: the hash map would stay empty, and extraction aborts
        vbg.integrate(coords, depth, color, Kt, ext, 1.0, depth_max, cfg.tsdf_trunc_voxels)
        integrated += 1
    if integrated == 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    pcd = vbg.extract_point_cloud(cfg.tsdf_min_weight)
    if "positions" not in pcd.point or len(pcd.point.positions) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    pts = pcd.point.positions.numpy().astype(np.float64)
    cols = pcd.point.colors.numpy().astype(np.float64) if "colors" in pcd.point else np.full_like(pts, 0.5)
    # The CPU hash map hands the surface points out in a thread-dependent order: the same seed gave
    # three different missions (the order reaches the voxel averages and RANSAC). Sort them.
    order = np.lexsort((pts[:, 2], pts[:, 1], pts[:, 0]))
    return pts[order], np.clip(cols[order], 0, 1)


def _kdtree_normals(points: np.ndarray, radius_m: float, max_nn: int) -> np.ndarray:
    """Open3D's PCA normals over a hybrid radius / max_nn neighbourhood, oriented up (+z)."""
    import open3d as o3d

    pcd = o3d.geometry.PointCloud()
    pcd.points = o3d.utility.Vector3dVector(points)
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius_m, max_nn=max_nn))
    nrm = np.asarray(pcd.normals).copy()
    nrm[nrm[:, 2] < 0] *= -1  # the world frame is gravity-aligned: up = +z
    return nrm


def cloud_with_normals(points: np.ndarray, colors: np.ndarray, voxel_m: float, radius_m: float,
                       max_nn: int, estimator: str = "kdtree", *, camera_centres: np.ndarray | None = None,
                       far_range_m: float = float("inf"), far_radius_m: float | None = None,
                       far_max_nn: int | None = None) -> PointCloud:
    """Thin to ``voxel_m``, PCA normals over ``radius_m`` (the rover's footprint), oriented up (+z).

    ``estimator``: "kdtree" (Open3D, ``max_nn``) or "grid" (the oracle's, hopsim.perception.normals).
    With ``camera_centres`` (the registered cameras' estimated centres), a point farther than
    ``far_range_m`` from all of them gets its normal over ``far_radius_m`` (``far_max_nn``) instead:
    stereo depth noise grows with the square of the range, so a far normal needs more points for the
    same accuracy (kdtree only).
    """
    # hopsim's voxel thinning, not Open3D's: its output is ordered by voxel key (Open3D's follows a hash map)
    points, colors = voxel_downsample(points, colors, voxel_m)
    if len(points) < 3:
        return PointCloud.empty()
    if estimator == "grid":
        return PointCloud(points, estimate_normals(points, radius_m), colors)
    # max_nn bounds the cost: a 0.15 m ball on ground sampled every 5 cm holds ~30 points.
    nrm = _kdtree_normals(points, radius_m, max_nn)
    if camera_centres is not None and len(camera_centres) and np.isfinite(far_range_m) and far_radius_m:
        from scipy.spatial import cKDTree

        rng = cKDTree(np.asarray(camera_centres, float)).query(points)[0]
        far = rng > far_range_m
        # The far normals' neighbourhoods: every point within far_radius_m of the far region.
        support = np.flatnonzero(rng > far_range_m - far_radius_m)
        if far.any() and len(support) >= 3:
            sub = _kdtree_normals(points[support], far_radius_m, far_max_nn or max_nn)
            nrm[support[far[support]]] = sub[far[support]]
    return PointCloud(points, nrm, colors)


def plane_families(
    vc: DenseConfig, cam_from_world: np.ndarray, seen_cam: np.ndarray, depth_range: tuple[float, float]
) -> list[PlaneFamily]:
    """The sweep's plane families for one reference camera (``vc.sweep``).

    "fronto": planes at constant depth. "ground": horizontal planes (the world frame is gravity-aligned),
    at camera heights over the range the sparse points this camera sees give (robust percentiles, padded
    as the depths are). A fronto-parallel window on ground seen at a grazing angle spans a depth range;
    its match is biased to a staircase, which reads flat ground as steep (README, slope agreement).
    """
    families = []
    if vc.sweep in ("fronto", "both"):
        families.append(_fronto_family(depth_range, vc.planes))
    if vc.sweep in ("ground", "both"):
        down_cam = matmul(cam_from_world[:3, :3], np.array([0.0, 0.0, -1.0]))
        heights = matmul(seen_cam, down_cam)  # camera height above each sparse point
        heights = heights[heights > 0]
        if len(heights) >= 10:
            lo = max(float(np.percentile(heights, 1)) * 0.7, 0.05)
            hi = max(float(np.percentile(heights, 99)) * 1.3, lo * 1.5)
            inv_h = np.linspace(1.0 / lo, 1.0 / hi, vc.planes)
            families.append(PlaneFamily(down_cam, 1.0 / inv_h))
    if not families:  # "ground" with the camera below most of what it sees: fall back to depth planes
        families.append(_fronto_family(depth_range, vc.planes))
    return families


def reconstruct_dense(
    images: list[np.ndarray],
    names: list[str],
    intrinsics: PinholeIntrinsics,
    world_from_cam: list[np.ndarray],
    sparse_points: np.ndarray,
    cfg: PerceptionConfig,
) -> DenseResult:
    """Depth maps for the registered frames (time order), fused into a metric world cloud with normals."""
    vc = cfg.vision.dense
    t0 = time.perf_counter()
    n = len(images)
    if n < 3:
        return DenseResult(False, f"dense: {n} registered frames, need >= 3")
    di = scaled_intrinsics(intrinsics, min(vc.width, intrinsics.width))
    K = di.matrix
    size = (di.width, di.height)
    rgb = [cv2.resize(im, size, interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0 for im in images]
    grey = [cv2.cvtColor(c, cv2.COLOR_RGB2GRAY) for c in rgb]
    cfw = [rigid_inverse(T) for T in world_from_cam]
    offsets = neighbour_offsets(vc.baseline_step)
    computed = [i for i in range(n) if i % vc.stride == 0 or i == n - 1]  # frames that get a depth map
    depths: list[np.ndarray] = []
    for i in range(n):
        if i not in computed:
            depths.append(np.zeros(grey[i].shape, np.float32))
            continue
        # Depth range from the sparse points in front of this camera (robust percentiles, padded).
        Y = transform_points(sparse_points, cfw[i][:3, :3], cfw[i][:3, 3])
        Y = Y[Y[:, 2] > 1e-3]
        px = transform_points(Y, K)
        inside = (px[:, 0] >= 0) & (px[:, 0] < di.width * px[:, 2])
        inside &= (px[:, 1] >= 0) & (px[:, 1] < di.height * px[:, 2])
        z = Y[inside, 2]  # only points this camera sees bound its depth range
        if len(z) < 10:
            depths.append(np.zeros(grey[i].shape, np.float32))
            continue
        lo = max(float(np.percentile(z, 1)) * 0.7, 0.05)
        hi = min(float(np.percentile(z, 99)) * 1.3, cfg.max_range_m)
        families = plane_families(vc, cfw[i], Y[inside], (lo, hi))
        nb = [i + o for o in offsets if 0 <= i + o < n]
        d, _ = sweep_depth(grey[i], [grey[j] for j in nb], K, cfw[i], [cfw[j] for j in nb], (lo, hi), vc, families)
        depths.append(d)
    t1 = time.perf_counter()
    depths = consistency_filter(depths, K, cfw, vc.consistency_rel, vc.consistency_min_agree, computed=computed)
    pts, cols = fuse_tsdf(depths, rgb, K, cfw, vc, cfg.max_range_m)
    t2 = time.perf_counter()
    cloud = cloud_with_normals(pts, cols, cfg.voxel_m, cfg.normal_radius_m, vc.normal_max_nn, vc.normal_estimator,
                               camera_centres=np.array([T[:3, 3] for T in world_from_cam]),
                               far_range_m=vc.normal_far_range_m, far_radius_m=vc.normal_far_radius_m,
                               far_max_nn=vc.normal_far_max_nn)
    t3 = time.perf_counter()
    timing = {"depth_maps": t1 - t0, "fusion": t2 - t1, "normals": t3 - t2}
    if len(cloud) == 0:
        return DenseResult(False, "dense: TSDF fusion returned no points", timing_s=timing)
    return DenseResult(True, "", cloud, dict(zip(names, depths, strict=True)), di, timing)
