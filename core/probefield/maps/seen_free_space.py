"""Space a fresh capture sees through: empty, whatever the field still remembers there.

After a push the field keeps the object where it was for a while (its weights remember the
old keyframe), and the mesh extracted from it does too. The capture taken right after the
push sees past that place, to the table or whatever is behind: space a camera ray crossed
to reach a measured surface is empty. On push-heavy-box the stale box held every pose in
front of the moved box's new face, and the run stopped after its first push with every
candidate refused as colliding with the mesh. The field's mesh is extracted with such
space left empty (`field.geometry.extract_mesh(seen_free=...)`).

Only space the capture sees in front of what it measured, by more than `MARGIN_M`, is
empty. What it did not see (outside the image, a depth hole, behind a measured surface)
keeps what the field says, so an obstacle is never dropped for want of evidence. The
measured depth is the least over a small window of pixels, so that a flying pixel beyond an
object's edge, or the edge itself, does not empty the object's own rim.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import minimum_filter

from probefield.camera.rgbd import RGBDFrame

#: How far in front of the measured depth (m) a point must lie to count as seen through:
#: above the depth noise at half a metre and the hand-eye error; every stale voxel within
#: it of the table stays, so it is kept under the height a push's tool passes at.
MARGIN_M = 0.01
#: Window (px at the capture's width of 640) over which the least depth is taken.
WINDOW_PX_AT_640 = 5


def seen_through(frame: RGBDFrame, margin_m: float = MARGIN_M
                 ) -> Callable[[NDArray], NDArray[np.bool_]]:
    """A test of world points (n, 3): True where `frame` sees past the point."""
    depth = np.asarray(frame.depth, dtype=float)
    height, width = depth.shape
    window = max(1, round(WINDOW_PX_AT_640 * width / 640)) | 1
    nearest = minimum_filter(np.where(depth > 0, depth, np.inf), size=window, mode="nearest")
    holes = minimum_filter((depth > 0).astype(float), size=window, mode="nearest") == 0
    nearest[holes] = -np.inf  # a hole in the window: no evidence either way
    camera_from_world = np.linalg.inv(np.asarray(frame.pose, dtype=float))
    k = frame.intrinsics

    def test(points: NDArray) -> NDArray[np.bool_]:
        local = (np.asarray(points, float) @ camera_from_world[:3, :3].T
                 + camera_from_world[:3, 3])
        z = local[:, 2]
        ahead = z > 1e-6
        safe_z = np.where(ahead, z, 1.0)
        # pixel (u, v) spans u..u+1 (back_project puts its ray through the centre)
        u = np.floor(k.fx * local[:, 0] / safe_z + k.cx)
        v = np.floor(k.fy * local[:, 1] / safe_z + k.cy)
        inside = ahead & (u >= 0) & (u < width) & (v >= 0) & (v < height)
        out = np.zeros(len(local), dtype=bool)
        ui, vi = u[inside].astype(np.int64), v[inside].astype(np.int64)
        out[inside] = z[inside] < nearest[vi, ui] - margin_m
        return out

    return test
