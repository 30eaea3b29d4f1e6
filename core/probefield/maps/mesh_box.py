"""Where the field's mesh is extracted: the workspace box, capped at what was measured."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from probefield.camera.rgbd import back_project
from probefield.camera.scan_view import ScanView
from probefield.scenes.schema import Scene


def mesh_box(scene: Scene, views: Sequence[ScanView], near_m: float, above_table: bool
             ) -> tuple[np.ndarray, np.ndarray]:
    """The workspace box from just above the table (or just below it, for the record's
    mesh) to a little over the highest surface the cameras measured: unobserved space
    higher up holds only the field's stray blobs, which the planner would take for
    obstacles next to the arm."""
    r, t = scene.robot, scene.table
    low = np.array([r.workspace_low[0], r.workspace_low[1],
                    t.height + (0.015 if above_table else -0.02)])
    top = observed_top(scene, views, low, near_m)
    high = np.array([r.workspace_high[0], r.workspace_high[1], min(t.height + 0.35, top + 0.03)])
    return low, high


def observed_top(scene: Scene, views: Sequence[ScanView], low: np.ndarray, near_m: float
                 ) -> float:
    """The 99.5th percentile height of measured points inside the workspace footprint
    (depth nearer than `near_m`, the field's own cut-off, left out)."""
    r, t = scene.robot, scene.table
    tops = [t.height + 0.05]
    for view in views:
        k = view.frame.intrinsics
        points = back_project(view.frame.depth, view.frame.pose, (k.fx, k.fy, k.cx, k.cy))
        points = points[view.frame.depth >= near_m]
        inside = np.all((points[:, :2] >= low[:2]) & (points[:, :2] <= r.workspace_high[:2]),
                        axis=1)
        if inside.any():
            tops.append(float(np.percentile(points[inside, 2], 99.5)))
    return max(tops)
