"""Body camera parameters (owned by hopsim/render)."""

from __future__ import annotations

from hopsim.configbase import Section, param


class CameraConfig(Section):
    """The body-fixed wide-angle camera that renders during flight."""

    width: int = param(640, unit="px", doc="image width", ge=16, le=4096)
    height: int = param(480, unit="px", doc="image height", ge=16, le=4096)
    fovy_deg: float = param(100.0, unit="deg", doc="vertical field of view", gt=10, lt=170)
    depth_width: int = param(
        640, unit="px", ge=16, le=4096,
        doc="width of the rendered depth image (same field of view and aspect), which the oracle's map "
            "and the evaluation read; a width other than the image's renders depth with its own renderer "
            "(320 px: a pixel spans the map's 5 cm voxel at 5 m, and the oracle's render + read-back "
            "drops from 16 to 10 ms a frame), but the oracle's maps then differ from the recorded ones")
    frame_interval_s: float = param(0.15, unit="s", doc="time between frames during flight", gt=0.001)
    pitch_down_deg: float = param(30.0, unit="deg", doc="camera pitch below the body's forward axis", ge=0, le=90)
    motion_blur: float = param(0.0, unit="s", doc="exposure time simulated by frame averaging (0 = off)", ge=0)
    rolling_shutter_s: float = param(0.0, unit="s", doc="readout time from the first to last row (0 = off)", ge=0)
    noise_std: float = param(0.0, unit="DN", doc="std of additive Gaussian sensor noise in 0-255 units (0 = off)", ge=0)
