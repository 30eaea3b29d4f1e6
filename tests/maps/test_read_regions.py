"""One reading settles the surface it was taken on; the coverage term asks elsewhere.

Also: a surface a mode failed to read twice is not asked again (one failure on it masks no
surface; `feasibility/unreadable.py`).

The scene, seen from above with camera-like depth noise: two sheets of one colour, the
right one 4 mm higher, striped in a second colour (stripes are not a new surface), with
a strip of bare table along the bottom.
"""

from __future__ import annotations

import numpy as np

from probefield.camera.rgbd import Intrinsics, RGBDFrame
from probefield.camera.scan_view import ScanView
from probefield.feasibility.mask import QueryMask
from probefield.feasibility.unreadable import REASON, mask_unreadable
from probefield.maps.read_regions import depth_surfaces, unread_surfaces

H, W, STEP = 120, 160, 4
EDGE_COLUMN = 80  # map column of the step between the sheets
TABLE_ROWS = 100  # map rows from here down are table
FX = 600.0


def _view(seed: int = 0) -> ScanView:
    rng = np.random.default_rng(seed)
    depth = np.full((H * STEP, W * STEP), 0.500, np.float32)
    depth[:, EDGE_COLUMN * STEP:] -= 0.004
    depth += rng.normal(0.0, 0.0004, depth.shape).astype(np.float32)
    rgb = np.zeros((H * STEP, W * STEP, 3), np.uint8)
    rgb[:] = (139, 45, 58)
    for start in range(EDGE_COLUMN + 6, W, 12):  # blue stripes on the upper sheet
        rgb[:, start * STEP:(start + 5) * STEP] = (44, 62, 112)
    rgb[TABLE_ROWS * STEP:] = (200, 200, 196)
    k = Intrinsics(W * STEP, H * STEP, FX, FX, W * STEP / 2, H * STEP / 2)
    return ScanView(np.zeros(7), RGBDFrame(rgb, depth, np.eye(4), k, 0.0), 0)


def _point(view: ScanView, row: int, col: int) -> np.ndarray:
    """The world point a map pixel shows (the camera sits at the origin, looking along z)."""
    u, v = view.native_pixel(row, col, W)
    z = float(view.frame.depth[int(v), int(u)])
    k = view.frame.intrinsics
    return np.array([(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z])


def _table() -> np.ndarray:
    table = np.zeros((H, W), bool)
    table[TABLE_ROWS:] = True
    return table


def test_a_depth_step_bounds_a_surface_and_stripes_do_not() -> None:
    surfaces = depth_surfaces(_view(), W, _table())
    left = surfaces[10:90, 5:EDGE_COLUMN - 4]
    right = surfaces[10:90, EDGE_COLUMN + 4:W - 5]
    assert len(np.unique(left)) == 1 and left[0, 0] > 0
    assert len(np.unique(right)) == 1 and right[0, 0] > 0  # the stripes are one surface
    assert left[0, 0] != right[0, 0]
    assert (surfaces[TABLE_ROWS:] == 0).all()


def test_a_reading_settles_its_surface_only() -> None:
    view = _view()
    unread = unread_surfaces(view, W, np.array([_point(view, 50, 30)]), _table())
    assert not unread[10:90, 5:EDGE_COLUMN - 4].any()
    assert unread[10:90, EDGE_COLUMN + 4:W - 5].all()
    both = unread_surfaces(view, W, np.array([_point(view, 50, 30), _point(view, 20, 150)]),
                           _table())
    assert not both[10:90, 5:EDGE_COLUMN - 4].any()
    assert not both[10:90, EDGE_COLUMN + 4:W - 5].any()
    assert both[10:90, EDGE_COLUMN].all()  # the step itself is left to the distance term


def test_a_reading_on_the_step_settles_the_surface_around_it() -> None:
    view = _view()
    surfaces = depth_surfaces(view, W, _table())
    row, col = 50, EDGE_COLUMN - 1
    assert surfaces[row, col] == 0
    unread = unread_surfaces(view, W, np.array([_point(view, row, col)]), _table())
    assert unread[10:90, 5:EDGE_COLUMN - 4].all() != unread[10:90, EDGE_COLUMN + 4:W - 5].all()


def test_without_readings_everything_is_unread_and_a_hidden_point_settles_nothing() -> None:
    view = _view()
    assert unread_surfaces(view, W, None, _table()).all()
    behind = _point(view, 50, 30) * 1.2  # behind the sheet along the same ray: not seen
    assert unread_surfaces(view, W, np.array([behind]), _table()).all()


# -- surfaces that failed their readings ----------------------------------------------

LEFT = (slice(10, 90), slice(5, EDGE_COLUMN - 4))
RIGHT = (slice(10, 90), slice(EDGE_COLUMN + 4, W - 5))


def _query() -> QueryMask:
    return QueryMask((TABLE_ROWS + 20, W))


def test_two_failed_readings_on_one_surface_mask_all_of_it_and_nothing_else() -> None:
    view, query = _view(), _query()
    failed = [_point(view, 30, 20), _point(view, 70, 60)]
    assert mask_unreadable(query, view, W, failed, after=2, table=_table()) != []
    assert not query.allowed[LEFT].any()
    assert query.reason_at(50, 40) == REASON
    assert query.allowed[RIGHT].all()  # the other surface is still asked
    assert query.allowed[TABLE_ROWS:].all()  # the table is no surface
    assert not query.allowed[50, EDGE_COLUMN - 1]  # nor is the step at its rim open


def test_one_failure_per_surface_masks_no_surface() -> None:
    view, query = _view(), _query()
    failed = [_point(view, 30, 20), _point(view, 30, 150)]  # one on each sheet
    assert mask_unreadable(query, view, W, failed, after=2, table=_table()) == []
    assert query.allowed.all()


def test_a_failure_known_by_its_pixel_counts_with_the_recorded_ones() -> None:
    view, query = _view(), _query()
    mask_unreadable(query, view, W, [_point(view, 30, 150)], after=2, table=_table(),
                    pixels=[(60, 120)])
    assert not query.allowed[RIGHT].any() and query.allowed[LEFT].all()
