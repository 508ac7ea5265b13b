"""A self-contained rendered test flight for the vision stage (tests and the benchmark).

It builds a small MuJoCo scene -- a height field with a high-contrast multi-scale noise texture --
and renders a body camera whose centre of gravity follows an exact parabola while the body spins
slowly, so that SfM, scale, dense and ICP can be checked against exact ground truth (poses and the
depth buffer) without depending on the mission loop's renderer.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter, map_coordinates
from scipy.spatial.transform import Rotation

from hopsim.render.frames import Frame, FrameSet, PinholeIntrinsics

# MuJoCo camera frame (x right, y up, looking along -z) -> OpenCV camera frame (x right, y down, z forward).
_MJ_FROM_CV = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class SyntheticTerrain:
    """A square height grid centred on the origin: ``heights[i, j]`` at x = xs[j], y = ys[i]."""

    heights: np.ndarray  # (n, n) m
    size_m: float  # m

    @property
    def coords(self) -> np.ndarray:
        return np.linspace(-self.size_m / 2, self.size_m / 2, self.heights.shape[0])

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear ground height at (x, y), m (MuJoCo triangulates the grid; the difference is sub-mm here)."""
        n = self.heights.shape[0]
        f = (n - 1) / self.size_m
        cols = (np.asarray(x, float) + self.size_m / 2) * f
        rows = (np.asarray(y, float) + self.size_m / 2) * f
        return map_coordinates(self.heights, [rows.ravel(), cols.ravel()], order=1, mode="nearest").reshape(np.shape(x))

    def normal(self, x: np.ndarray, y: np.ndarray, footprint_m: float = 0.5) -> np.ndarray:
        """Unit up-normal of the plane through the heights over a ``footprint_m`` cross, (..., 3)."""
        d = footprint_m / 2
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        gx = (self.height(x + d, y) - self.height(x - d, y)) / (2 * d)
        gy = (self.height(x, y + d) - self.height(x, y - d)) / (2 * d)
        n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)


def make_terrain(seed: int, size_m: float = 40.0, n: int = 201, relief_m: float = 1.2) -> SyntheticTerrain:
    """Smooth rolling terrain with a few steeper mounds (so slope classes at 20 deg are non-trivial)."""
    rng = np.random.default_rng(seed)
    h = gaussian_filter(rng.standard_normal((n, n)), 12) * 1.0
    h = h / (np.abs(h).max() + 1e-9) * relief_m
    h += gaussian_filter(rng.standard_normal((n, n)), 3) * 0.6 * relief_m
    xs = np.linspace(-size_m / 2, size_m / 2, n)
    X, Y = np.meshgrid(xs, xs)
    for _ in range(6):  # mounds with ~25-35 deg flanks
        cx, cy = rng.uniform(-3, 12), rng.uniform(-6, 6)
        r = rng.uniform(0.8, 1.6)
        h += rng.uniform(0.5, 0.9) * r * np.exp(-((X - cx) ** 2 + (Y - cy) ** 2) / (2 * r**2))
    return SyntheticTerrain(h - h.min(), size_m)


def _noise_texture(seed: int, size: int = 4096) -> np.ndarray:
    """High-contrast multi-scale (octave) noise: features at every distance the camera sees the ground from."""
    import cv2

    rng = np.random.default_rng(seed + 1)
    img = np.zeros((size, size), np.float32)
    for k in range(8):  # octaves of value noise, upsampled (cheap even at 4096^2)
        n = max(size >> k, 4)
        layer = cv2.resize(rng.standard_normal((n, n)).astype(np.float32), (size, size), interpolation=cv2.INTER_CUBIC)
        img += layer * (0.6 if k == 0 else 1.0)
    img = (img - img.mean()) / img.std()
    grey = np.clip(128 + 50 * img, 0, 255)
    tint = np.array([0.85, 0.93, 1.0])  # BGR: a slightly warm regolith, still high-contrast
    return np.clip(grey[..., None] * tint, 0, 255).astype(np.uint8)


def _scene_xml(terrain: SyntheticTerrain, tex_path: Path, width: int, height: int, fovy: float) -> str:
    n = terrain.heights.shape[0]
    half = terrain.size_m / 2
    ztop = float(terrain.heights.max()) + 1e-3
    return f"""
<mujoco>
  <visual>
    <quality shadowsize="0"/>
    <map znear="0.0002" zfar="200"/>
    <global offwidth="{width}" offheight="{height}"/>
    <headlight ambient="0.55 0.55 0.55" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
  </visual>
  <asset>
    <texture name="noise" type="2d" file="{tex_path}"/>
    <material name="ground" texture="noise" texrepeat="1 1" texuniform="false" specular="0" shininess="0"/>
    <hfield name="terrain" nrow="{n}" ncol="{n}" size="{half} {half} {ztop} 0.1"/>
  </asset>
  <worldbody>
    <geom type="hfield" hfield="terrain" material="ground"/>
    <camera name="body_cam" pos="0 0 2" fovy="{fovy}"/>
  </worldbody>
</mujoco>"""


@dataclass(frozen=True)
class FlightSpec:
    """One synthetic hop: CoG parabola, slow body spin, camera lever arm and pitch."""

    start_xy: tuple[float, float] = (0.0, 0.0)
    heading_rad: float = 0.0
    speed_mps: float = 3.0
    launch_angle_deg: float = 45.0
    gravity_mps2: float = 1.62
    cog_height_m: float = 0.25  # above the ground at launch
    frame_interval_s: float = 0.15
    spin_dps: tuple[float, float, float] = (3.0, 6.0, 2.0)  # body angular rate (roll, pitch, yaw), deg/s
    lever_m: tuple[float, float, float] = (0.12, 0.0, 0.10)  # camera centre in the body frame
    pitch_down_deg: float = 35.0
    fovy_deg: float = 100.0
    width: int = 640
    height: int = 480
    max_frames: int = 0  # 0 = all frames until landing


def _cog_from_cam(spec: FlightSpec) -> np.ndarray:
    """Camera looking along body +x, pitched down, as an OpenCV frame expressed in the body frame."""
    # OpenCV axes in a level forward-looking body: z_cv = +x_body, x_cv = -y_body, y_cv = -z_body.
    R_level = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    R_pitch = Rotation.from_euler("y", spec.pitch_down_deg, degrees=True).as_matrix()
    T = np.eye(4)
    T[:3, :3] = R_pitch @ R_level
    T[:3, 3] = spec.lever_m
    return T


def _ballistic_times(terrain: SyntheticTerrain,
                     spec: FlightSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """(launch CoG, launch velocity, gravity vector, frame times, flight time) of the flight's parabola;
    it ends when the CoG comes back down to ``cog_height_m`` above the ground under it."""
    x0, y0 = spec.start_xy
    p0 = np.array([x0, y0, float(terrain.height(np.array(x0), np.array(y0))) + spec.cog_height_m])
    th = np.deg2rad(spec.launch_angle_deg)
    v0 = spec.speed_mps * np.array(
        [np.cos(th) * np.cos(spec.heading_rad), np.cos(th) * np.sin(spec.heading_rad), np.sin(th)]
    )
    g = np.array([0.0, 0.0, -spec.gravity_mps2])
    ts = np.arange(0.0, 20.0, 0.005)
    traj = p0 + np.outer(ts, v0) + 0.5 * np.outer(ts**2, g)
    clearance = traj[:, 2] - terrain.height(traj[:, 0], traj[:, 1]) - spec.cog_height_m
    down = np.nonzero((clearance < 0) & (ts > 0.2))[0]
    t_end = float(ts[down[0]]) if len(down) else float(ts[-1])
    times = np.arange(0.0, t_end, spec.frame_interval_s)
    if spec.max_frames:
        times = times[: spec.max_frames]
    return p0, v0, g, times, t_end


def render_flight(
    terrain: SyntheticTerrain, spec: FlightSpec, *, seed: int = 0, with_depth: bool = True
) -> tuple[FrameSet, np.ndarray, float]:
    """Render one flight. Returns (frames, true launch CoG position (3,), flight time s)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    from hopsim import mjlog

    mjlog.install()

    p0, v0, g, times, t_end = _ballistic_times(terrain, spec)
    cog_from_cam = _cog_from_cam(spec)
    R0 = Rotation.from_euler("z", spec.heading_rad)
    omega = np.deg2rad(np.array(spec.spin_dps))
    intr = PinholeIntrinsics.from_fovy(spec.width, spec.height, spec.fovy_deg)
    with tempfile.TemporaryDirectory() as tmp:
        tex_path = Path(tmp) / "noise.png"
        import cv2

        cv2.imwrite(str(tex_path), _noise_texture(seed))
        model = mujoco.MjModel.from_xml_string(_scene_xml(terrain, tex_path, spec.width, spec.height, spec.fovy_deg))
    z = terrain.heights
    model.hfield_data[:] = (z / (z.max() + 1e-3)).ravel().astype(np.float32)
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, spec.height, spec.width)
    frames: list[Frame] = []
    try:  # closed explicitly: a GL context left to __del__ at exit prints "Exception ignored"
        for i, t in enumerate(times):
            world_from_cog = np.eye(4)
            world_from_cog[:3, :3] = (R0 * Rotation.from_rotvec(omega * t)).as_matrix()
            world_from_cog[:3, 3] = p0 + v0 * t + 0.5 * g * t**2
            world_from_cam = world_from_cog @ cog_from_cam
            model.cam_pos[0] = world_from_cam[:3, 3]
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, (world_from_cam[:3, :3] @ _MJ_FROM_CV).ravel())
            model.cam_quat[0] = quat
            mujoco.mj_forward(model, data)
            renderer.disable_depth_rendering()
            renderer.update_scene(data, camera=0)
            rgb = renderer.render().copy()
            depth = None
            if with_depth:
                renderer.enable_depth_rendering()
                renderer.update_scene(data, camera=0)
                depth = renderer.render().astype(np.float32).copy()
                depth[depth > 150] = 0.0  # sky
            frames.append(Frame(i, float(t), rgb, world_from_cam, depth))
    finally:
        renderer.close()
    return FrameSet(intr, frames, cog_from_cam), p0, t_end
