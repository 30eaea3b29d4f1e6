"""Which re-scanned view becomes the interaction view (targets are chosen and the map is
scored in it)."""

from __future__ import annotations

import numpy as np

from probefield.camera.rgbd import Intrinsics, RGBDFrame
from probefield.camera.scan_view import ScanView
from probefield.experiment.scan import interaction_view_first


def view(q: float, robot_fraction: float, valid: float = 1.0) -> ScanView:
    depth = np.zeros((10, 10), np.float32)
    depth.reshape(-1)[: int(valid * 100)] = 1.0
    frame = RGBDFrame(np.zeros((10, 10, 3), np.uint8), depth, np.eye(4),
                      Intrinsics(10, 10, 5.0, 5.0, 5.0, 5.0), 0.0)
    return ScanView(np.full(7, q), frame, int(q), None, robot_fraction)


def test_the_first_scans_view_comes_first_wherever_the_rescan_reached_it() -> None:
    views = [view(1, 0.0), view(2, 0.3), view(0, 0.1)]
    ordered = interaction_view_first(views, np.full(7, 0.0))
    assert [v.keyframe for v in ordered] == [0, 1, 2]


def test_without_it_the_view_that_sees_least_of_the_arm_and_most_of_the_scene() -> None:
    views = [view(1, 0.4), view(2, 0.05, valid=0.5), view(3, 0.05, valid=0.9)]
    ordered = interaction_view_first(views, np.full(7, 9.0))
    assert [v.keyframe for v in ordered] == [3, 1, 2]
