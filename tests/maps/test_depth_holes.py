"""Enclosed holes in a capture's depth get a guide for the renderer; the border does not."""

from __future__ import annotations

import numpy as np

from probefield.maps.depth_holes import fill_depth_holes


def _depth() -> np.ndarray:
    """A table sloping away (0.50-0.70 m) with a box top at 0.45 m in the middle."""
    depth = np.repeat(np.linspace(0.70, 0.50, 60, dtype=np.float32)[:, None], 80, axis=1)
    depth[20:40, 30:50] = 0.45
    return depth


def test_a_patch_lost_on_a_shiny_top_is_filled_from_the_top_around_it() -> None:
    depth = _depth()
    depth[26:32, 36:42] = 0.0  # a specular patch inside the box top
    filled = fill_depth_holes(depth)
    assert np.allclose(filled[26:32, 36:42], 0.45, atol=0.005)
    measured = depth > 0
    assert np.array_equal(filled[measured], depth[measured])  # measured depth is kept


def test_holes_at_the_border_and_large_ones_stay_holes() -> None:
    depth = _depth()
    depth[:, :4] = 0.0  # beyond the camera's range along one side
    depth[42:58, 55:78] = 0.0  # 368 px of 4800: more than a patch
    filled = fill_depth_holes(depth)
    assert (filled[:, :4] == 0).all()
    assert (filled[42:58, 55:78] == 0).all()
    assert fill_depth_holes(depth, max_share=0.1)[50, 66] > 0
