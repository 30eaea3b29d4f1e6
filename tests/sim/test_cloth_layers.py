"""Settled cloths are stacked so a sheet dropped later lies on the ones below it.

Without this, MuJoCo's vertex-based flex contact lets thin sheets fall through each other,
and the lower sheet shows through the upper one in blobs the ground truth then follows.
"""

from __future__ import annotations

import cv2
import numpy as np

from probefield.sim.cloth_layers import ClothSheet, refine, refinement_factor, stack


def _flat_sheet(x0: float, x1: float, n: int, z: float) -> np.ndarray:
    xs, ys = np.meshgrid(np.linspace(x0, x1, n), np.linspace(0.0, 0.2, n), indexing="ij")
    return np.stack([xs, ys, np.full_like(xs, z)], -1)


def test_refine_keeps_the_settled_vertices_and_interpolates_between_them() -> None:
    grid = np.random.default_rng(0).normal(size=(4, 5, 3))
    fine = refine(grid, 3)
    assert fine.shape == (10, 13, 3)
    np.testing.assert_allclose(fine[::3, ::3], grid)
    np.testing.assert_allclose(fine[1, 0], grid[0, 0] + (grid[1, 0] - grid[0, 0]) / 3)
    assert refinement_factor((0.30, 0.30), (12, 12)) == 5  # 27 mm cells -> 5.5 mm


def test_a_sheet_dropped_higher_is_lifted_onto_the_one_below() -> None:
    lower = ClothSheet("lower", _flat_sheet(0.0, 0.2, 41, 0.004), 0.004, drop_height=0.05)
    # the physics let the upper sheet sink 3 mm into the lower one where they overlap
    upper = ClothSheet("upper", _flat_sheet(0.1, 0.3, 41, 0.001), 0.004, drop_height=0.10)
    out = stack([upper, lower], table_height=0.0)
    assert np.allclose(out["lower"], lower.vertices)  # already above the table: untouched
    over = out["upper"][..., 0] < 0.195
    clear = out["upper"][over][:, 2] - 0.004
    assert (clear >= 0.004 - 1e-9).all()  # centre-to-centre: half of each thickness
    beyond = out["upper"][..., 0] > 0.23  # past the drape over the edge
    np.testing.assert_allclose(out["upper"][beyond][:, 2], 0.002)  # on the table there


def test_laundry_pile_top_sheet_is_seen_in_one_piece(build_robot) -> None:
    """The synthetic sheet is dropped last: its visible part is one region, not blobs."""
    robot = build_robot("laundry-pile")
    prop = robot.world.scene.properties["material"]
    frame = robot.capture(robot.world.view_cameras[0])
    truth = robot.ground_truth(frame)["material"]
    seen = (truth == prop.classes.index("synthetic")).astype(np.uint8)
    count, _, stats, _ = cv2.connectedComponentsWithStats(seen, connectivity=8)
    areas = sorted(stats[1:, cv2.CC_STAT_AREA], reverse=True)
    assert count >= 2 and sum(areas[1:]) < 0.01 * areas[0], areas[:5]
