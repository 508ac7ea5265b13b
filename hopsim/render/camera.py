"""Off-screen rendering from the rover's body camera (RGB and metric depth)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hopsim.render.config import CameraConfig
from hopsim.render.frames import Frame, FrameSet, PinholeIntrinsics
from hopsim.robot.constants import CAMERA

# MuJoCo cameras look along their local -z with +y up; OpenCV/COLMAP cameras look along +z with +y down.
_CV_FROM_MJ = np.diag([1.0, -1.0, -1.0])


def camera_pose_world(model: mujoco.MjModel, data: mujoco.MjData, camera: str = CAMERA) -> np.ndarray:
    """4x4 world_from_cam of a named camera in the OpenCV convention (valid after mj_forward)."""
    cid = model.camera(camera).id
    T = np.eye(4)
    T[:3, :3] = data.cam_xmat[cid].reshape(3, 3) @ _CV_FROM_MJ
    T[:3, 3] = data.cam_xpos[cid]
    return T


@dataclass
class BodyCamera:
    """Renders the named body camera into :class:`Frame` objects; one GL context, reused."""

    model: mujoco.MjModel
    cfg: CameraConfig
    with_depth: bool = False
    camera: str = CAMERA

    def __post_init__(self) -> None:
        self.renderer = mujoco.Renderer(self.model, self.cfg.height, self.cfg.width)
        self.intrinsics = PinholeIntrinsics.from_fovy(self.cfg.width, self.cfg.height,
                                                      float(self.model.camera(self.camera).fovy[0]))

    def capture(self, data: mujoco.MjData, index: int, time_s: float, rng: np.random.Generator | None = None) -> Frame:
        """Render the current state (call after mj_forward) into a Frame stamped with ``time_s``."""
        self.renderer.update_scene(data, camera=self.camera)
        image = self.renderer.render().copy()
        if self.cfg.noise_std > 0 and rng is not None:
            noisy = image.astype(np.float32) + rng.normal(0.0, self.cfg.noise_std, image.shape)
            image = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
        depth = None
        if self.with_depth:
            self.renderer.enable_depth_rendering()
            self.renderer.update_scene(data, camera=self.camera)
            depth = self.renderer.render().astype(np.float32)
            self.renderer.disable_depth_rendering()
        return Frame(index, time_s, image, camera_pose_world(self.model, data, self.camera), depth)

    def new_frameset(self, cog_from_cam: np.ndarray) -> FrameSet:
        return FrameSet(self.intrinsics, [], cog_from_cam)

    def close(self) -> None:
        self.renderer.close()
