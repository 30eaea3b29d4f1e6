"""The robot self-filter: a capture keeps no depth of the arm, nor of its silhouette's rim."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from probefield.camera.rgbd import Intrinsics, RGBDFrame, back_project
from probefield.experiment.scan import self_filtered

H, W = 240, 320


def _robot_above(z: float) -> SimpleNamespace:
    """A stand-in robot whose arm is whatever lies higher than `z` over the table."""
    world = SimpleNamespace(robot_points=lambda points, q: points[..., 2] > z)
    return SimpleNamespace(world=world, backend=SimpleNamespace(joint_positions=np.zeros(7).copy))


def test_flying_pixels_at_the_arms_silhouette_go_with_the_arm() -> None:
    """A RealSense pixel straddling the arm's edge reads between the arm and the table: a
    point in mid-air where the arm was, which the planner would then avoid (and a press
    could push the hand into). It goes with the arm; the table beside it stays."""
    depth = np.full((H, W), 0.5, np.float32)  # a table 0.5 m below the camera
    depth[:, :100] = 0.2  # the arm, 30 cm over the table, fills the left of the view
    depth[::2, 100] = 0.35  # flying pixels along its edge: 15 cm over the table
    pose = np.eye(4)
    pose[:3, :3] = np.diag([1.0, -1.0, -1.0])
    pose[2, 3] = 0.5
    k = Intrinsics(W, H, 300.0, 300.0, W / 2, H / 2)
    frame = RGBDFrame(np.zeros((H, W, 3), np.uint8), depth, pose, k, 0.0)
    filtered = self_filtered(_robot_above(0.25), frame)  # type: ignore[arg-type]
    points = back_project(filtered.depth, pose, (k.fx, k.fy, k.cx, k.cy))
    kept = filtered.depth > 0
    assert not (kept & (points[..., 2] > 0.01)).any(), "a point over the table was kept"
    assert kept[:, 104:].all(), "the table beside the arm lost its depth"
    assert not kept[:, :100].any()
