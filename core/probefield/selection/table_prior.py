"""What geometry already says about the table: nothing above its plane is the table.

Propagated labels can spread the big automatic "table" label onto unlabelled objects of a
similar colour, and the map is then confidently wrong there, so entropy never asks about
them. The table's plane is known, so above it the table class is ruled out and the
remaining classes share the probability; entropy is then over the classes still possible.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: Height above the table top (m) below which a point may still be the table.
TABLE_MARGIN_M = 0.01


def above_table(heights: NDArray, off_table: NDArray[np.bool_] | None = None,
                margin: float = TABLE_MARGIN_M) -> NDArray[np.bool_]:
    """Where the table is ruled out: `off_table` where given (the table model's verdict),
    else higher than `margin` above the top (unknown heights, NaN, are not)."""
    if off_table is not None:
        return np.asarray(off_table, dtype=bool)
    return np.nan_to_num(heights, nan=-np.inf) > margin


def restrict_table_class(
    probabilities: NDArray, heights: NDArray, table_class: int,
    margin: float = TABLE_MARGIN_M, *, plane: NDArray[np.bool_] | None = None,
    off_table: NDArray[np.bool_] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(probabilities, normalised entropy) with the table class removed above the plane.

    `probabilities` (H, W, C), `heights` (H, W) above the table top (NaN: unknown, left
    as is). Entropy is divided by log of the number of classes still possible. Pixels of
    `plane` (see `table_plane`) are the table outright: the experiment loop labels the
    plane `table` from geometry anyway, and this keeps labels of objects from bleeding onto
    the table around them in the map. `off_table`, where given, says where the table is
    ruled out instead of the height margin (the experiment loop's table model also rules
    it out on flat things of another colour).
    """
    p = np.array(probabilities, dtype=float)
    above = above_table(heights, off_table, margin)
    p[above, table_class] = 0.0
    if plane is not None:
        on_plane = np.asarray(plane, dtype=bool) & ~above
        p[on_plane] = 0.0
        p[on_plane, table_class] = 1.0
    p /= np.clip(p.sum(-1, keepdims=True), 1e-12, None)
    q = np.clip(p, 1e-12, 1.0)
    h = -(q * np.log(q)).sum(-1)
    classes = p.shape[-1]
    norm = np.where(above, np.log(max(classes - 1, 2)), np.log(classes))
    return p, np.clip(h / norm, 0.0, 1.0)


def table_plane(heights: NDArray, normals: NDArray, margin: float = TABLE_MARGIN_M,
                min_up: float = 0.8) -> NDArray[np.bool_]:
    """Pixels on the table plane and facing up: low alone would take in the bottom
    centimetre of every object's sides, whose normals are horizontal."""
    low = np.isfinite(np.asarray(heights, dtype=float)) & (np.nan_to_num(heights) <= margin)
    return low & (np.asarray(normals, dtype=float)[..., 2] >= min_up)
