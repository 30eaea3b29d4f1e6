"""The wrist camera on the real arm: a small protocol and its RealSense implementation.

The backend only needs colour, metric depth aligned to colour, and the intrinsics of the
aligned image; posing the frame is the backend's job (it reads the arm state at capture), so
any camera that can produce these three plugs in, and tests use a fake one.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from probefield.camera.rgbd import Intrinsics
from probefield.robot.franka.config import CameraConfig
from probefield_sdk import SensorFault

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CameraImage:
    """One unposed capture: colour, z-depth in metres (0 = invalid), intrinsics, host time."""

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    intrinsics: Intrinsics
    time: float


@runtime_checkable
class Camera(Protocol):
    def capture(self) -> CameraImage:
        """One colour + aligned depth frame."""
        ...

    def close(self) -> None:
        """Release the device."""
        ...


def _import_realsense() -> Any:
    try:
        import pyrealsense2 as rs
    except ImportError as error:
        raise ImportError(
            "the RealSense camera needs pyrealsense2: pip install 'probefield[franka]' "
            "(or pip install pyrealsense2)"
        ) from error
    return rs


class RealSenseCamera:
    """A RealSense D4xx streaming colour and depth, depth aligned to the colour sensor.

    Alignment to colour makes one intrinsics matrix valid for both images, which is what
    `RGBDFrame` assumes. Intrinsics come from the device (factory calibration), not config.
    RealSense puts pixel centres at integer coordinates while `back_project` samples at
    u + 0.5, so the principal point is shifted by half a pixel here.
    """

    def __init__(self, config: CameraConfig) -> None:
        rs = _import_realsense()
        self._rs = rs
        self.config = config
        self._pipeline = rs.pipeline()
        stream = rs.config()
        if config.serial is not None:
            stream.enable_device(config.serial)
        stream.enable_stream(rs.stream.color, config.width, config.height, rs.format.rgb8,
                             config.fps)
        stream.enable_stream(rs.stream.depth, config.width, config.height, rs.format.z16,
                             config.fps)
        try:
            profile = self._pipeline.start(stream)
        except RuntimeError as error:
            raise SensorFault(f"cannot start RealSense {config.serial or '(any)'}: {error}",
                              reason="camera_unavailable") from error
        self.depth_scale = float(profile.get_device().first_depth_sensor().get_depth_scale())
        self._align = rs.align(rs.stream.color)
        color = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
        self.intrinsics = Intrinsics(int(color.width), int(color.height), float(color.fx),
                                     float(color.fy), float(color.ppx) + 0.5,
                                     float(color.ppy) + 0.5)
        for _ in range(config.warmup_frames):
            self._pipeline.wait_for_frames(config.timeout_ms)
        log.info("RealSense %s started: %dx%d@%d, depth scale %.6f m/unit",
                 config.serial or "(any)", config.width, config.height, config.fps,
                 self.depth_scale)

    def capture(self) -> CameraImage:
        try:
            frames = self._pipeline.wait_for_frames(self.config.timeout_ms)
        except RuntimeError as error:
            raise SensorFault(f"RealSense frame timeout: {error}", reason="timeout") from error
        stamp = time.time()
        aligned = self._align.process(frames)
        depth_frame, color_frame = aligned.get_depth_frame(), aligned.get_color_frame()
        if not depth_frame or not color_frame:
            raise SensorFault("RealSense returned an incomplete frameset", reason="timeout")
        depth = np.asanyarray(depth_frame.get_data()).astype(np.float32) * self.depth_scale
        rgb = np.array(np.asanyarray(color_frame.get_data()), dtype=np.uint8, copy=True)
        return CameraImage(rgb, depth, self.intrinsics, stamp)

    def close(self) -> None:
        try:
            self._pipeline.stop()
        except RuntimeError:  # already stopped
            log.debug("RealSense pipeline was not running")
