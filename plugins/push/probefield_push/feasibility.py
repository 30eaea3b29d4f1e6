"""Which pixels a push can act on: camera-facing side faces at a pushable height.

"Room behind the contact" for the approach is approximated from what one view shows. The
tool waits `standoff` out along the horizontal normal; when the face looks towards the
camera that point lies on the camera's side of the face, in space the camera looked
through on its way to the face, so it is free unless another object stands between face
and camera within the standoff. The standoff point must also clear the table by
`min_height`. The contact must also lie `edge_margin` inside its face, with a normal that
agrees with the face around it (`face_continuation`). The host's motion planner remains
the final word: `move_to` raises MotionFailed where this approximation is wrong.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from probefield_push.face_continuation import face_continues
from probefield_push.settings import PushSettings
from probefield_sdk import SurfaceMaps, unit


def horizontal_normals(normals: NDArray[np.float64]) -> NDArray[np.float64]:
    """Normals with their vertical part removed, renormalised (zero where vertical)."""
    flat = np.array(normals, dtype=float, copy=True)
    flat[..., 2] = 0.0
    return unit(flat)


class SideFaceRule:
    """Accepts usable, near-vertical faces in a height band that face the camera, away
    from the face's ends."""

    def __init__(self, settings: PushSettings) -> None:
        self.max_abs_nz = float(np.sin(np.deg2rad(settings.max_tilt_deg)))
        self.min_height = settings.min_height
        self.max_height = settings.max_height
        self.min_view_cos = settings.min_view_cos
        self.standoff = settings.standoff
        self.edge_margin = settings.edge_margin
        self.max_normal_turn_deg = settings.max_normal_turn_deg

    def __call__(self, maps: SurfaceMaps) -> NDArray[np.bool_]:
        points = np.nan_to_num(maps.points)
        normals = np.nan_to_num(maps.normals)
        finite = np.all(np.isfinite(maps.points), axis=-1) & np.all(
            np.isfinite(maps.normals), axis=-1
        )
        has_normal = np.linalg.norm(normals, axis=-1) > 0.5
        upright_face = np.abs(unit(normals)[..., 2]) < self.max_abs_nz
        height = points[..., 2] - maps.table_height
        in_band = (height >= self.min_height) & (height <= self.max_height)
        to_camera = -maps.view_directions
        facing = np.sum(unit(normals) * to_camera, axis=-1) > self.min_view_cos
        # The approach is horizontal, so this equals the contact height today; it is kept
        # explicit so a tilted approach cannot silently put the waiting tool into the table.
        horizontal = horizontal_normals(normals)
        standoff_points = points + self.standoff * horizontal
        clears_table = standoff_points[..., 2] - maps.table_height >= self.min_height
        candidates = (
            maps.usable() & finite & has_normal & upright_face & in_band & facing & clears_table
        )
        return face_continues(maps, candidates, finite & has_normal & upright_face, horizontal,
                              self.edge_margin, self.max_normal_turn_deg)
