"""The keyframes the loop queries and scores: a capture, its joint pose and its truth.

Selection and evaluation work at a reduced width (160 px by default, as the field
benchmark): a view keeps its native capture for training and labels, and gives
downsampled depth, colour and ground truth plus matching intrinsics on demand.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from probefield.camera.rgbd import RGBDFrame, back_project


@dataclass
class ScanView:
    """One scan view: where the arm was (`q`), what it saw, and its keyframe in the field."""

    q: NDArray[np.float64]
    frame: RGBDFrame
    keyframe: int
    truth: dict[str, NDArray] | None = None
    #: Fraction of the capture that saw the arm itself (removed by the self-filter): a
    #: view mostly of the arm is a poor one to choose targets in and to score on.
    robot_fraction: float = 0.0

    def step(self, width: int) -> int:
        """The pixel stride that brings the capture to about `width` columns."""
        return max(1, round(self.frame.intrinsics.width / width))

    def small_intrinsics(self, width: int) -> tuple[float, float, float, float]:
        k, s = self.frame.intrinsics, 1.0 / self.step(width)
        return (k.fx * s, k.fy * s, k.cx * s, k.cy * s)

    def small_shape(self, width: int) -> tuple[int, int]:
        step = self.step(width)
        return self.frame.depth[::step, ::step].shape  # type: ignore[return-value]

    def small(self, image: NDArray, width: int) -> NDArray:
        step = self.step(width)
        return image[::step, ::step]

    def selection_pixel(self, point: NDArray, width: int, visible: bool = True
                        ) -> tuple[int, int] | None:
        """(row, col) at selection resolution where a world point shows in this capture;
        None outside it, or (`visible`) where the capture's depth says it is hidden."""
        hit = visible_pixel(point, self.frame) if visible else project(point, self.frame)
        if hit is None:
            return None
        step = self.step(width)
        return int(hit[1] / step), int(hit[0] / step)

    def native_pixel(self, row: int, col: int, width: int) -> tuple[float, float]:
        """(u, v) in native continuous pixel coordinates of a selection pixel's centre."""
        step = self.step(width)
        return (col + 0.5) * step, (row + 0.5) * step


def project(point: NDArray, frame: RGBDFrame) -> tuple[float, float, float] | None:
    """(u, v, z) of a world point in a frame's native continuous pixel coordinates."""
    pose = frame.pose
    cam = pose[:3, :3].T @ (np.asarray(point, float) - pose[:3, 3])
    if cam[2] <= 1e-6:
        return None
    k = frame.intrinsics
    u, v = k.fx * cam[0] / cam[2] + k.cx, k.fy * cam[1] / cam[2] + k.cy
    if not (0 <= u < k.width and 0 <= v < k.height):
        return None
    return float(u), float(v), float(cam[2])


def visible_pixel(point: NDArray, frame: RGBDFrame, tolerance_m: float = 0.015,
                  relative: float = 0.03) -> tuple[float, float] | None:
    """Where a world point shows in a frame, or None when it is outside or occluded there.

    The measured depth at the projected pixel must agree with the point's depth, so a
    label is never put on whatever stands in front of its point.
    """
    hit = project(point, frame)
    if hit is None:
        return None
    u, v, z = hit
    measured = float(frame.depth[int(v), int(u)])
    if measured <= 0 or abs(measured - z) > max(tolerance_m, relative * z):
        return None
    return u, v


def measured_point(frame: RGBDFrame, u: float, v: float) -> NDArray[np.float64] | None:
    """The world point a capture measured at native pixel (u, v), or None without depth."""
    col, row = int(u), int(v)
    if not (0 <= row < frame.depth.shape[0] and 0 <= col < frame.depth.shape[1]):
        return None
    if frame.depth[row, col] <= 0:
        return None
    k = frame.intrinsics  # the one pixel as an image of its own: its centre moves to 0
    return back_project(frame.depth[row : row + 1, col : col + 1], frame.pose,
                        (k.fx, k.fy, k.cx - col, k.cy - row))[0, 0]
