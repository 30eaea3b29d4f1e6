"""A reading is put back (re-scan, resume) where the capture measured its surface."""

from __future__ import annotations

import numpy as np

from probefield.camera.rgbd import Intrinsics, RGBDFrame
from probefield.camera.scan_view import measured_point, visible_pixel
from probefield.record.interaction import Interaction

H, W = 48, 64


def _frame(depth_m: float = 0.6) -> RGBDFrame:
    depth = np.full((H, W), depth_m, np.float32)
    depth[:, :8] = 0.0  # no depth along the left edge
    pose = np.eye(4)
    pose[:3, 3] = [0.1, -0.2, 0.9]
    k = Intrinsics(W, H, 50.0, 50.0, W / 2, H / 2)
    return RGBDFrame(np.zeros((H, W, 3), np.uint8), depth, pose, k, 0.0)


def test_the_measured_point_lies_on_the_captured_surface_through_the_pixel():
    frame = _frame()
    point = measured_point(frame, 40.5, 10.5)
    assert point is not None
    # the camera looks along world z from 0.9 m; the surface is 0.6 m in front of it
    np.testing.assert_allclose(point, [0.1 + (40.5 - 32) / 50 * 0.6,
                                       -0.2 + (10.5 - 24) / 50 * 0.6, 1.5], atol=1e-6)
    np.testing.assert_allclose(visible_pixel(point, frame), (40.5, 10.5))
    assert measured_point(frame, 3.5, 10.5) is None  # no depth there
    assert measured_point(frame, 70.0, 10.5) is None  # outside the image


def test_a_reading_replays_at_its_surface_not_at_a_target_behind_it():
    frame = _frame()
    surface = measured_point(frame, 40.5, 10.5)
    behind = surface + np.array([0.0, 0.0, 0.03])  # a young field's depth, 3 cm too far
    assert visible_pixel(behind, frame) is None  # the depth check refuses it
    entry = _interaction(point=behind.tolist(), surface_point=surface.tolist())
    assert visible_pixel(entry.reading_point(), frame) is not None
    older = Interaction.from_json({**_line(), "point": behind.tolist()})  # before surface
    np.testing.assert_allclose(older.reading_point(), behind)              # points existed
    assert _interaction(point=[1, 2, 3]).reading_point().tolist() == [1, 2, 3]


def _line() -> dict:
    """A record line of an old version: no `surface_point`."""
    return {"index": 1, "mode": "poke", "property": "rigidity", "view": 0, "keyframe": 0,
            "pixel": [3, 4], "pixel_native": [4.5, 3.5], "point": [0.5, 0.0, 0.1],
            "normal": [0.0, 0.0, 1.0], "success": True}


def _interaction(**fields) -> Interaction:
    return Interaction(**{**_line(), **fields})
