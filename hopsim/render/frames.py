"""Frames rendered during one flight, with intrinsics (COLMAP PINHOLE) and true poses.

Camera convention for poses: OpenCV/COLMAP camera frame (x right, y down, z forward).
``world_from_cam`` maps camera-frame points to world. True poses are for evaluation only.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hopsim.atomic import write_image


@dataclass(frozen=True)
class PinholeIntrinsics:
    """COLMAP PINHOLE camera: fx fy cx cy in pixels."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @staticmethod
    def from_fovy(width: int, height: int, fovy_deg: float) -> PinholeIntrinsics:
        """MuJoCo's camera: square pixels, vertical field of view ``fovy_deg``, centred principal point."""
        f = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2)
        return PinholeIntrinsics(width, height, f, f, width / 2, height / 2)

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def colmap_params(self) -> list[float]:
        return [self.fx, self.fy, self.cx, self.cy]


@dataclass
class Frame:
    """One rendered image, stamped with the sim time at which the pose was read (after mj_forward)."""

    index: int
    time_s: float  # s, sim time since launch release
    image: np.ndarray  # (H, W, 3) uint8
    world_from_cam: np.ndarray  # (4, 4) true pose (evaluation only)
    depth: np.ndarray | None = None  # (H, W) float32 metric depth along the optical axis, m

    @property
    def name(self) -> str:
        return f"frame_{self.index:04d}.png"


@dataclass
class FlightInertial:
    """What the rover's IMU tells of one flight, for checking a reconstruction against (never the truth).

    ``up_in_camera``: per frame name, world "up" in that camera's frame as the IMU knows it: the
    accelerometer's tilt at rest before the push (with its error) carried to the frame by the gyro.
    ``liftoff_speed_mps``: |CoG velocity| when the push ended, from integrating the accelerometer;
    ``liftoff_time_s``: when the specific force fell to zero (s after release).
    ``liftoff_dir_in_camera``: per frame name, the direction of the lift-off velocity (the push's
    integral) in that camera's frame, carried there by the gyro like ``up_in_camera``;
    ``liftoff_dir_world``: the same direction in the rover's own world frame (its sensed attitude and
    yaw estimate), the frame a reconstruction is anchored in.
    """

    up_in_camera: dict[str, np.ndarray] = field(default_factory=dict)  # name -> (3,) unit
    liftoff_time_s: float = float("nan")
    liftoff_speed_mps: float = float("nan")
    liftoff_dir_in_camera: dict[str, np.ndarray] = field(default_factory=dict)  # name -> (3,) unit
    liftoff_dir_world: np.ndarray | None = None  # (3,) unit


@dataclass
class FrameSet:
    """All frames of one flight plus what is needed to reconstruct from them."""

    intrinsics: PinholeIntrinsics
    frames: list[Frame] = field(default_factory=list)
    cog_from_cam: np.ndarray = field(default_factory=lambda: np.eye(4))  # camera pose in the body (CoG) frame
    inertial: FlightInertial | None = None  # the IMU's view of the flight (None: not sensed)
    depth_intrinsics: PinholeIntrinsics | None = None  # of Frame.depth; None: the image's
    has_rgb: bool = True  # False: a depth-only camera rendered these frames; their images are black

    @property
    def depth_matrix(self) -> np.ndarray:
        """3x3 camera matrix of the depth images (they may be rendered smaller than the image)."""
        return (self.depth_intrinsics or self.intrinsics).matrix

    def save(self, directory: Path, *, save_depth: bool = False) -> None:
        """Write PNGs and ``frames.json`` (intrinsics, times, true poses) to ``directory``."""
        import cv2

        directory.mkdir(parents=True, exist_ok=True)
        for fr in self.frames:
            write_image(directory / fr.name, cv2.cvtColor(fr.image, cv2.COLOR_RGB2BGR))
            if save_depth and fr.depth is not None:
                np.save(directory / fr.name.replace(".png", "_depth.npy"), fr.depth)
        meta = {
            "camera_model": "PINHOLE",
            "intrinsics": self.intrinsics.__dict__,
            "depth_intrinsics": (self.depth_intrinsics or self.intrinsics).__dict__,
            "cog_from_cam": self.cog_from_cam.tolist(),
            "frames": [
                {"name": f.name, "index": f.index, "time_s": f.time_s, "world_from_cam_true": f.world_from_cam.tolist()}
                for f in self.frames
            ],
        }
        (directory / "frames.json").write_text(json.dumps(meta, indent=1))

    @staticmethod
    def load(directory: Path) -> FrameSet:
        import cv2

        meta = json.loads((directory / "frames.json").read_text())
        intr = PinholeIntrinsics(**meta["intrinsics"])
        frames = []
        for f in meta["frames"]:
            img = cv2.cvtColor(cv2.imread(str(directory / f["name"])), cv2.COLOR_BGR2RGB)
            dpath = directory / f["name"].replace(".png", "_depth.npy")
            depth = np.load(dpath) if dpath.exists() else None
            frames.append(Frame(f["index"], f["time_s"], img, np.array(f["world_from_cam_true"]), depth))
        depth_intr = PinholeIntrinsics(**meta.get("depth_intrinsics", meta["intrinsics"]))
        return FrameSet(intr, frames, np.array(meta["cog_from_cam"]), depth_intrinsics=depth_intr)
