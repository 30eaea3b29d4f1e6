"""Whether the face around a push contact continues on both sides, with the same normal.

A push acts along the contact's normal and assumes the tool stays on one face. Near a
face's end both assumptions break: the tip (8 mm) can slip past the corner, and a neural
field renders a box's corner rounded, so the normal there turns by tens of degrees over
the last centimetre or two. The push then goes in at a slant and reads a force the face
does not have (a heavy-box push 2 mm from the end read 4.3 N where the box needs 2.8 N).

The test is made in the image, on each candidate's upright neighbours in 3D: they must
reach `margin` along the face on both sides, to within the spacing of the pixels there
(`cell`: the image samples the face no finer), and their mean
horizontal normal must agree with the candidate's. The mean, not every neighbour, so a
curved face still passes at a contact whose normal points through its axis: on a
cylinder the neighbours' normals turn both ways and average to the contact's.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from probefield_sdk import SurfaceMaps, unit

#: Neighbours whose horizontal normal is further than this from the candidate's (deg) are
#: another face: they do not count as the face going on (a box's other side is 90 deg off).
SAME_FACE_DEG = 60.0
#: Largest image window (px) searched on each side; enough for a 2 cm margin at 1.5 mm/px.
MAX_WINDOW_PX = 16


def pixel_pitch(maps: SurfaceMaps) -> float:
    """The smaller spacing (m) of neighbouring valid pixels, 10th percentile.

    A face seen at a slant spreads its pixels wider, never closer, so the small end is the
    spacing seen head-on: a window of margin / pitch pixels then covers the margin anywhere.
    """
    points = np.asarray(maps.points, dtype=float)
    valid = np.asarray(maps.valid, dtype=bool) & np.all(np.isfinite(points), axis=-1)
    steps = []
    for axis, both in ((0, valid[1:] & valid[:-1]), (1, valid[:, 1:] & valid[:, :-1])):
        gap = np.linalg.norm(np.diff(points, axis=axis), axis=-1)
        steps.append(gap[both & (gap > 0)])
    values = np.concatenate(steps)
    return float(np.percentile(values, 10)) if values.size else math.inf


def face_continues(
    maps: SurfaceMaps,
    candidates: NDArray[np.bool_],
    upright: NDArray[np.bool_],
    horizontal: NDArray[np.float64],
    margin: float,
    max_turn_deg: float,
) -> NDArray[np.bool_]:
    """`candidates` whose face continues `margin` each side with a normal that agrees.

    `upright` marks the pixels that can belong to a side face at all (near-vertical
    normals); the table and tops around a face are ignored, not counted against it.
    `horizontal` holds the unit horizontal normals (H, W, 3) the push would follow.
    """
    out = np.zeros(maps.shape, dtype=bool)
    rows, cols = np.nonzero(candidates)
    if rows.size == 0 or margin <= 0.0:
        out[rows, cols] = True
        return out
    points = np.nan_to_num(np.asarray(maps.points, dtype=float))
    flat = np.asarray(horizontal, dtype=float)
    usable = np.asarray(maps.valid, dtype=bool) & np.asarray(upright, dtype=bool)
    pitch = pixel_pitch(maps)
    here = points[rows, cols]
    normal = flat[rows, cols]
    tangent = np.stack([-normal[:, 1], normal[:, 0], np.zeros(rows.size)], axis=-1)
    same_face_cos = math.cos(math.radians(SAME_FACE_DEG))
    height, width = maps.shape

    def neighbours(window: int):
        """(shift, offset, their normals, on an upright pixel, on the same face) per image
        shift (dr, dc)."""
        for dr in range(-window, window + 1):
            r = rows + dr
            inside_r = (r >= 0) & (r < height)
            r = np.clip(r, 0, height - 1)
            for dc in range(-window, window + 1):
                c = cols + dc
                inside = inside_r & (c >= 0) & (c < width)
                c = np.clip(c, 0, width - 1)
                their = flat[r, c]
                near = inside & usable[r, c]
                same = near & (np.sum(their * normal, axis=-1) >= same_face_cos)
                yield (dr, dc), points[r, c] - here, their, near, same

    # the face's pixel spacing here: the nearer neighbour along each image axis, so a
    # neighbour across a depth jump on one side does not count
    gaps = {shift: np.where(same, np.linalg.norm(offset, axis=-1), np.inf)
            for shift, offset, _, _, same in neighbours(1) if (shift[0] == 0) != (shift[1] == 0)}
    cell = np.maximum(np.minimum(gaps[-1, 0], gaps[1, 0]), np.minimum(gaps[0, -1], gaps[0, 1]))
    cell = np.minimum(cell, 0.5 * margin)
    radius = margin + cell
    window = max(1, min(MAX_WINDOW_PX, math.ceil(float(radius.max()) / pitch)))
    normal_sum = np.zeros((rows.size, 3))
    ahead = np.zeros(rows.size)
    behind = np.zeros(rows.size)
    for _, offset, their, near, same in neighbours(window):
        within = np.linalg.norm(offset, axis=-1) <= radius
        normal_sum += np.where((near & within)[:, None], their, 0.0)
        along = np.where(same & within, np.sum(offset * tangent, axis=-1), 0.0)
        ahead = np.maximum(ahead, along)
        behind = np.minimum(behind, along)
    agrees = np.sum(unit(normal_sum) * normal, axis=-1) >= math.cos(math.radians(max_turn_deg))
    goes_on = (ahead >= margin - cell) & (behind <= cell - margin)
    out[rows, cols] = agrees & goes_on
    return out
