"""What one depth capture shows above the table, as an obstacle mesh for the planner.

After a push the object stands somewhere new, and the field needs a while of training on
the fresh keyframe before its mesh follows: a transfer planned against the field alone can
drive the tool into the object where it now is (a 100 N knock in the simulator). The
capture is current the moment it is taken, so the planner keeps clear of it as well, until
the next capture replaces it.

A tabletop seen from above is close to a height field: every cell of the table is taken to
be solid from the table up to the highest point the capture saw over it. Cells the camera
did not see stay free (the field's mesh still covers them). A cell counts only with enough
points around it, so that a stray depth pixel is not a pillar next to the arm, and pits of
one cell between seen ones (a coarse camera leaves some cells without a point) are closed.
"""

from __future__ import annotations

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.ndimage import grey_closing, uniform_filter
from skimage.measure import marching_cubes

from probefield.camera.rgbd import RGBDFrame, back_project

#: Edge of a height-field cell and of a volume voxel (m): finer than the planner's margin.
CELL_M = 0.005
#: Points a cell and its eight neighbours need before it counts as seen: one noisy pixel
#: is not an obstacle.
MIN_POINTS = 3
#: Below every seen surface (m): what a cell the capture did not see is set to.
_UNSEEN = -1.0


def capture_obstacle(frame: RGBDFrame, low: NDArray, high: NDArray, cell_m: float = CELL_M,
                     min_points: int = MIN_POINTS) -> trimesh.Trimesh | None:
    """The closed surface of the solid a capture shows in the box `low`..`high` (whose
    bottom is just above the table), or None when it shows nothing there."""
    low, high = np.asarray(low, float), np.asarray(high, float)
    k = frame.intrinsics
    points = back_project(frame.depth, frame.pose, (k.fx, k.fy, k.cx, k.cy))
    points = points[frame.depth > 0]
    points = points[np.all((points >= low) & (points <= high), axis=1)]
    if len(points) < min_points:
        return None
    shape = np.maximum(1, np.ceil((high[:2] - low[:2]) / cell_m).astype(int))
    cells = np.minimum(((points[:, :2] - low[:2]) / cell_m).astype(int), shape - 1)
    flat = cells[:, 0] * shape[1] + cells[:, 1]
    count = np.bincount(flat, minlength=shape[0] * shape[1]).reshape(shape)
    top = np.full(shape[0] * shape[1], _UNSEEN)
    np.maximum.at(top, flat, points[:, 2])
    top = top.reshape(shape)
    around = uniform_filter(count.astype(float), size=3, mode="constant") * 9
    top[(count == 0) | (around < min_points - 0.5)] = _UNSEEN
    top = grey_closing(top, size=(3, 3), mode="constant", cval=_UNSEEN)
    seen = top > low[2]
    if not seen.any():
        return None
    levels = max(1, int(np.ceil((high[2] - low[2]) / cell_m)))
    z = low[2] + (np.arange(levels) + 0.5) * cell_m
    solid = z[None, None, :] <= top[:, :, None]  # from the table up to the seen top
    solid[:, :, 0] |= seen  # a surface just above the cut still has a floor
    volume = np.pad(solid.astype(np.float32), 1)  # closed at the box's walls
    vertices, faces, _, _ = marching_cubes(volume, 0.5, spacing=(cell_m,) * 3)
    origin = low - cell_m * np.array([1.0, 1.0, 1.0]) + cell_m * np.array([0.5, 0.5, 0.5])
    return trimesh.Trimesh(vertices + origin, faces, process=False)
