"""Holes in a capture's depth, filled for the renderer's guide (beyond the paper).

The map is rendered along the rays of a capture, sampled in a band around the depth the
camera measured there (`field.views.render_view`). Where the camera measured nothing the
ray was not rendered at all, and the map had no prediction for that pixel. A RealSense
loses depth in patches on shiny and dark surfaces (the honest camera does too,
`sim/depth_artifacts.py`): on material-objects the metal can's and the glazed mug's tops
came out as holes in the map, scored wrong, some 0.1 of mIoU. The field itself knows those
surfaces from the other views; it only needs to be asked near the right depth. So a hole
enclosed by measured depth (not touching the image border, where a hole is the world beyond
the camera's range) and no larger than `max_share` of the image gets a guide inpainted
from the depth around it; the field's density then decides where in the band the surface
is.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

#: Largest hole (share of the image) that is filled: a patch, not a missing background.
MAX_SHARE = 0.02
#: Inpainting radius (px).
RADIUS_PX = 3
#: Depth step (m) of the 16-bit image inpainted.
UNIT_M = 1e-4


def fill_depth_holes(depth: NDArray, max_share: float = MAX_SHARE) -> NDArray[np.float32]:
    """`depth` with its enclosed holes (<= 0 or not finite, off the border, at most
    `max_share` of the image each) filled from the depth around them."""
    depth = np.nan_to_num(np.asarray(depth, dtype=np.float32), nan=0.0, posinf=0.0)
    holes = (depth <= 0).astype(np.uint8)
    if not holes.any() or holes.all():
        return depth
    _, labels, stats, _ = cv2.connectedComponentsWithStats(holes, connectivity=8)
    height, width = depth.shape
    left, top = stats[:, cv2.CC_STAT_LEFT], stats[:, cv2.CC_STAT_TOP]
    right = left + stats[:, cv2.CC_STAT_WIDTH]
    bottom = top + stats[:, cv2.CC_STAT_HEIGHT]
    enclosed = (left > 0) & (top > 0) & (right < width) & (bottom < height)
    small = stats[:, cv2.CC_STAT_AREA] <= max_share * depth.size
    keep = enclosed & small
    keep[0] = False  # the component of measured pixels
    fill = keep[labels].astype(np.uint8)
    if not fill.any():
        return depth
    # OpenCV inpaints 16-bit depth soundly (its float path gave values off the range of
    # the image); 0.1 mm steps, up to 6.5 m
    fixed = np.clip(np.round(depth / UNIT_M), 0, np.iinfo(np.uint16).max).astype(np.uint16)
    inpainted = cv2.inpaint(fixed, fill, RADIUS_PX, cv2.INPAINT_TELEA)
    return np.where(fill.astype(bool), inpainted.astype(np.float32) * UNIT_M, depth)
