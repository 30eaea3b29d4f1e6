"""Which surfaces of a view no measurement has been taken on yet (beyond the paper).

A categorical head's coverage term ranks pixels by their distance to the nearest reading,
so objects the map is falsely sure of still get asked. By distance alone a large surface
keeps asking for readings long after one told its class: on the laundry pile the striped
top sheet took half the readings while the boundaries between the sheets, where the map
was wrong, went unread. The capture shows where one surface ends: a depth step. A surface
bounded by depth steps that holds a reading has told its class; the coverage term is kept
for surfaces that hold none, and entropy alone decides inside the others.

Only depth steps (and the table, which is never read) bound a surface here: a colour edge
inside one object (stripes, a label) does not make a new surface to read. A step between
two sheets of cloth is a few millimetres, so its line in the image has gaps; the steps
are widened by a pixel to close them. Only a surface of at least `MIN_SURFACE` of the map
is settled by a reading; fragments (surfaces seen at a grazing angle break up into them)
and the step pixels keep the coverage term by distance.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from probefield.camera.scan_view import ScanView
from probefield.maps.edge_aware_map import surface_breaks
from probefield.maps.frame_cache import FrameCache

_SURFACES: FrameCache[NDArray[np.int32]] = FrameCache()
#: A reading chosen on a step pixel reads the surface most of its neighbours within this
#: many map pixels lie on.
NEAR_PX = 2
#: Smallest surface (fraction of the map's pixels) a reading settles; the
#: smallest object of the built-in scenes covers about three times as much at 160 px.
MIN_SURFACE = 0.005


def depth_surfaces(view: ScanView, width: int,
                   table: NDArray[np.bool_] | None = None) -> NDArray[np.int32]:
    """Each map pixel's surface: connected pixels (4-neighbours) with no depth step
    between them; 0 on the (widened) steps, on `table` and where there is no depth."""
    step = view.step(width)

    def build() -> NDArray[np.int32]:
        breaks = surface_breaks(view.frame, step)
        height, width_px = view.small_shape(width)
        wall = np.ones((height, width_px), np.uint8)
        bh, bw = min(height, breaks.shape[0]), min(width_px, breaks.shape[1])
        wall[:bh, :bw] = breaks[:bh, :bw]
        wall = cv2.dilate(wall, np.ones((3, 3), np.uint8))
        if table is not None:
            wall[np.asarray(table, dtype=bool)] = 1
        labels = cv2.connectedComponents(1 - wall, connectivity=4)[1].astype(np.int32)
        sizes = np.bincount(labels.ravel())
        labels[sizes[labels] < MIN_SURFACE * labels.size] = 0
        return labels

    return _SURFACES.get(view.frame, build, key=(step, width, table is not None))


def unread_surfaces(view: ScanView, width: int, measured: NDArray | None,
                    table: NDArray[np.bool_] | None = None) -> NDArray[np.bool_]:
    """Map pixels not on a surface that holds one of the `measured` points (N, 3) visible
    in this view."""
    surfaces = depth_surfaces(view, width, table)
    read = set()
    for point in [] if measured is None else np.asarray(measured, dtype=float):
        pixel = view.selection_pixel(point, width)
        if pixel is not None:
            read.add(surface_at(surfaces, *pixel))
    read.discard(0)
    return ~np.isin(surfaces, list(read))


def surface_at(surfaces: NDArray[np.int32], row: int, col: int) -> int:
    """The surface at a map pixel; on a step, the one most pixels within `NEAR_PX` lie on
    (0 when none does)."""
    if not (0 <= row < surfaces.shape[0] and 0 <= col < surfaces.shape[1]):
        return 0
    if surfaces[row, col]:
        return int(surfaces[row, col])
    near = surfaces[max(row - NEAR_PX, 0):row + NEAR_PX + 1,
                    max(col - NEAR_PX, 0):col + NEAR_PX + 1]
    near = near[near > 0]
    return int(np.bincount(near).argmax()) if near.size else 0
