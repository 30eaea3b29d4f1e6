"""The map is sharpened at the breaks the capture shows, and only there.

The scene: two sheets of one colour, the right one 4 mm higher (a sheet edge), seen from
above with camera-like depth noise. The field's boundary between them is off by a strip;
averaging within the breaks puts it back on the step.
"""

from __future__ import annotations

import numpy as np

from probefield.camera.rgbd import Intrinsics, RGBDFrame
from probefield.maps.edge_aware_map import (
    EDGE_DELTA_E,
    diffuse_within,
    fill_breaks,
    surface_breaks,
)

H, W, STEP = 120, 160, 4
EDGE_COLUMN = 80  # map column of the sheet edge


def _two_sheets(seed: int = 0, colour_right: tuple[int, int, int] = (139, 45, 58)
                ) -> RGBDFrame:
    rng = np.random.default_rng(seed)
    depth = np.full((H * STEP, W * STEP), 0.500, np.float32)
    depth[:, EDGE_COLUMN * STEP:] -= 0.004  # the upper sheet is nearer the camera
    depth += rng.normal(0.0, 0.0004, depth.shape).astype(np.float32)
    rgb = np.zeros((H * STEP, W * STEP, 3), np.uint8)
    rgb[:] = (139, 45, 58)
    rgb[:, EDGE_COLUMN * STEP:] = colour_right
    k = Intrinsics(W * STEP, H * STEP, 600.0, 600.0, W * STEP / 2, H * STEP / 2)
    return RGBDFrame(rgb, depth, np.eye(4), k, 0.0)


def test_a_few_millimetre_step_is_a_break_and_noise_on_a_flat_sheet_is_not() -> None:
    breaks = surface_breaks(_two_sheets(), STEP)
    assert breaks.shape == (H, W)
    assert breaks[5:-5, EDGE_COLUMN - 1 : EDGE_COLUMN + 1].any(axis=1).mean() > 0.95
    inside = np.ones((H, W), bool)
    inside[:, EDGE_COLUMN - 2 : EDGE_COLUMN + 2] = False
    inside[:3], inside[-3:], inside[:, :3], inside[:, -3:] = False, False, False, False
    assert breaks[inside].mean() < 0.01


def test_a_colour_edge_is_a_break_where_depth_is_flat_only_when_asked_for() -> None:
    frame = _two_sheets(colour_right=(44, 62, 112))
    frame.depth[:] = 0.5
    breaks = surface_breaks(frame, STEP, edge_delta_e=EDGE_DELTA_E)
    assert breaks[5:-5, EDGE_COLUMN - 1 : EDGE_COLUMN + 1].any(axis=1).all()
    assert not surface_breaks(frame, STEP)[5:-5, 5:-5].any()


def test_a_strip_the_field_got_wrong_takes_its_regions_class_up_to_the_step() -> None:
    breaks = surface_breaks(_two_sheets(), STEP)
    field = np.zeros((H, W, 3))
    field[:, :, 0] = 0.9  # left sheet: class 0
    field[:, EDGE_COLUMN:, :] = [0.05, 0.9, 0.05]  # right sheet: class 1 ...
    field[:, EDGE_COLUMN - 5 : EDGE_COLUMN, :] = [0.3, 0.6, 0.1]  # ... bled 5 px too far left
    field /= field.sum(-1, keepdims=True)
    refined = diffuse_within(field, breaks, np.ones((H, W), bool), 150)
    before, after = field.argmax(-1), refined.argmax(-1)
    strip = (slice(10, -10), slice(EDGE_COLUMN - 5, EDGE_COLUMN - 1))
    assert (before[strip] == 1).all() and (after[strip] == 0).all()
    right = (slice(10, -10), slice(EDGE_COLUMN + 2, W - 3))
    assert (after[right] == 1).all()  # nothing leaks across the step
    np.testing.assert_allclose(refined.sum(-1), 1.0, atol=1e-5)


def test_without_breaks_a_map_is_only_smoothed_and_invalid_pixels_are_left_alone() -> None:
    field = np.zeros((H, W, 2))
    field[..., 0], field[..., 1] = 0.8, 0.2
    valid = np.ones((H, W), bool)
    valid[:, :10] = False
    field[:, :10] = [0.0, 1.0]
    refined = diffuse_within(field, np.zeros((H, W), bool), valid, 50)
    np.testing.assert_allclose(refined[:, 10:], field[:, 10:], atol=1e-5)
    np.testing.assert_allclose(refined[:, :10], field[:, :10])


def test_the_pixels_on_a_step_take_the_class_of_the_sheet_their_depth_is_on() -> None:
    frame = _two_sheets()
    breaks = surface_breaks(frame, STEP)
    field = np.zeros((H, W, 2))
    field[:, :EDGE_COLUMN] = [0.9, 0.1]
    field[:, EDGE_COLUMN:] = [0.1, 0.9]
    on_step = breaks.copy()
    on_step[:5], on_step[-5:] = False, False
    field[on_step] = [0.5, 0.5]  # the field's blur across the edge
    field[on_step & (np.arange(W) >= EDGE_COLUMN)] = [0.6, 0.4]  # ... wrong on the right
    depth = frame.depth[::STEP, ::STEP]
    valid = np.ones((H, W), bool)
    filled = fill_breaks(diffuse_within(field, breaks, valid, 150), breaks, valid, depth)
    upper = depth < 0.498  # the pixel's own measured depth says which sheet it is on
    assert on_step.sum() > 100
    assert (filled.argmax(-1)[on_step & upper] == 1).all()
    assert (filled.argmax(-1)[on_step & ~upper] == 0).all()
    np.testing.assert_allclose(filled[~breaks], diffuse_within(field, breaks, valid, 150)[~breaks])


def test_a_break_pixel_takes_nothing_from_the_other_side_of_the_table_mask() -> None:
    """A box's foot meets the table top at the same depth; the table must not bleed up."""
    probs = np.zeros((5, 5, 2))
    probs[..., 0] = 1.0  # everything around is table ...
    probs[2, 2] = [0.2, 0.8]  # ... but the break pixel itself is the box's
    breaks = np.zeros((5, 5), bool)
    breaks[2, 2] = True
    depth = np.full((5, 5), 0.6)
    valid = np.ones((5, 5), bool)
    off_table = np.zeros((5, 5), bool)
    off_table[2, 2] = True
    assert fill_breaks(probs, breaks, valid, depth)[2, 2].argmax() == 0
    kept = fill_breaks(probs, breaks, valid, depth, side=off_table)
    np.testing.assert_allclose(kept[2, 2], [0.2, 0.8])
