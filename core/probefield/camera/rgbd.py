"""What a camera capture is, on any robot: colour, metric depth, pose and intrinsics."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Intrinsics:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def matrix(self) -> NDArray[np.float64]:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def fovy_deg(self) -> float:
        return float(np.degrees(2 * np.arctan(self.height / (2 * self.fy))))

    def scaled(self, width: int, height: int) -> Intrinsics:
        sx, sy = width / self.width, height / self.height
        return Intrinsics(width, height, self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy)


@dataclass
class RGBDFrame:
    """One capture. `pose` is camera-to-world (OpenCV axes); depth 0 means invalid.

    `segmentation` (geom id per pixel, -1 for background) and `true_depth` (noise-free)
    exist only in simulation, for ground truth; nothing on the robot's side may use them.
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    pose: NDArray[np.float64]
    intrinsics: Intrinsics
    time: float
    segmentation: NDArray[np.int32] | None = None
    true_depth: NDArray[np.float32] | None = None


def back_project(
    depth: NDArray, pose: NDArray, intrinsics: tuple[float, float, float, float]
) -> NDArray[np.float64]:
    """World points (H, W, 3) of a z-depth image through pixel centres (u + 0.5, v + 0.5).

    `pose` is camera-to-world in OpenCV axes. Invalid depth (0) gives the camera centre.
    """
    fx, fy, cx, cy = intrinsics
    z = np.asarray(depth, dtype=np.float64)
    v, u = np.indices(z.shape, dtype=np.float64)
    cam = np.stack([(u + 0.5 - cx) / fx * z, (v + 0.5 - cy) / fy * z, z], axis=-1)
    pose = np.asarray(pose, dtype=np.float64)
    return cam @ pose[:3, :3].T + pose[:3, 3]
