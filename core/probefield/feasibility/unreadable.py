"""Surfaces a mode has failed to read more than once are not asked again (beyond the paper).

A failed interaction masks a small disc around its pixel, which is right for a failure of
the place (no IK, a collision): a few centimetres on, the arm may get there. A failure of
the *reading* is a failure of the object: a light free object that rolls or tips under the
poke (the fit refuses it as no spring), one the tool does not meet because it rolled away,
a sensor driven to its limit. The map stays unsure there, since no label lands, so the
entropy rule comes back to the same object again and again: on one generated rigidity
scene seven of thirty pokes went to a 30 g rock, and the disturbances they caused spent
the run's re-scan budget, after which the map no longer matched the scene. So once
`after` such failures fall on one surface (bounded by the capture's depth steps, as the
categorical coverage's surfaces are: `maps/read_regions.py`), the whole surface is
masked for that mode, as `unreadable`.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Iterable

import cv2
import numpy as np
from numpy.typing import NDArray

from probefield.camera.scan_view import ScanView
from probefield.feasibility.mask import QueryMask
from probefield.maps.read_regions import depth_surfaces, surface_at

log = logging.getLogger(__name__)

#: Failure reasons that say the surface cannot be read, not that the arm could not get there.
READING_FAILURES = frozenset({"invalid_reading", "no_contact", "saturated"})
REASON = "unreadable"
#: Map pixels of the rim (the steps between surfaces) masked with a surface.
RIM_PX = 3


def mask_unreadable(query: QueryMask, view: ScanView, width: int,
                    failed_points: Iterable[NDArray], after: int,
                    table: NDArray[np.bool_] | None = None,
                    pixels: Iterable[tuple[int, int]] = ()) -> list[int]:
    """Mask in `query` every surface of `view` on which at least `after` of the failed
    readings lie (`failed_points`: their 3D points; `pixels`: failures already known by
    their pixel in this view). The surfaces masked (ids of `depth_surfaces`)."""
    surfaces = depth_surfaces(view, width, table)
    where = [view.selection_pixel(np.asarray(p, dtype=float), width) for p in failed_points]
    counts = Counter(surface_at(surfaces, *px) for px in [*where, *pixels] if px is not None)
    counts.pop(0, None)  # steps, table and no-depth pixels are no surface
    masked = sorted(s for s, n in counts.items() if n >= after)
    # with its rim: the widened depth steps around a surface belong to no surface, and a
    # pick there would still land on the object
    steps = (surfaces == 0) if table is None else (surfaces == 0) & ~table
    for surface in masked:
        rim = cv2.dilate((surfaces == surface).astype(np.uint8), np.ones((3, 3), np.uint8),
                         iterations=RIM_PX)
        query.mark_mask((rim.astype(bool) & steps) | (surfaces == surface), REASON)
    if masked:
        log.info("view %d: %d surface(s) failed %d+ readings, not asked again",
                 view.keyframe, len(masked), after)
    return masked
