"""Wrist-camera views for the initial scan: a ring of poses looking at the table centre.

The field is fitted from these keyframes, so they should see the workspace from several sides;
views the arm cannot reach or that collide are dropped rather than nudged, because a nudged
view no longer looks at the centre. The camera frame follows OpenCV (z = optical axis), and
it is the `wrist_camera` tool frame, so a view is simply a tool pose for that frame.
"""

from __future__ import annotations

import logging

import numpy as np
import torch
from numpy.typing import NDArray

from probefield.motion.collision_world import CollisionWorld
from probefield.motion.kinematics import ArmKinematics
from probefield.robot_model.franka_parameters import READY_Q
from probefield_sdk import Pose

log = logging.getLogger(__name__)

CAMERA = "wrist_camera"
#: Camera rolls tried per view (0: the `Pose.approaching` convention).
ROLLS_RAD = (0.0, np.pi / 2, -np.pi / 2, np.pi)


def view_poses(table_center: NDArray, n: int, radius: float, height: float,
               phase_rad: float = 0.0) -> list[Pose]:
    """`n` camera poses evenly on a ring of `radius` at `height` above the centre, aimed at it.

    The ring starts on the robot's side (-x from the centre, turned by `phase_rad`), where
    views are most reachable.
    """
    centre = np.asarray(table_center, dtype=float).reshape(3)
    poses = []
    for angle in np.pi + phase_rad + 2 * np.pi * np.arange(n) / n:
        position = centre + np.array([radius * np.cos(angle), radius * np.sin(angle), height])
        poses.append(Pose.approaching(position, centre - position))
    return poses


def scan_views(
    kinematics: ArmKinematics,
    world: CollisionWorld,
    table_center: NDArray,
    n: int = 8,
    radius: float = 0.45,
    height: float = 0.5,
    seed: int = 0,
    margin_m: float = 0.02,
    phase_rad: float = 0.0,
) -> list[NDArray[np.float64]]:
    """Collision-free joint configurations (7,) of the reachable views of the ring.

    The views are solved in the order the scan visits them, each seeded at the one before
    (the first at the ready pose, so the scan stays in the elbow-up branch), and of a view's
    rolls about the optical axis the one with the smallest joint change from the view before
    is kept: every roll sees the same, and a roll chosen by a fixed preference cost the
    scan a half turn of the wrist or the elbow between neighbours (9 s of a 28 s scan on
    rigidity-mix). `seed` fixes the random restarts.
    """
    poses = view_poses(table_center, n, radius, height, phase_rad)
    torch.manual_seed(seed)
    rolls = [_roll(angle) for angle in ROLLS_RAD]
    views: list[NDArray[np.float64]] = []
    previous = np.asarray(READY_Q, dtype=float)
    for pose in [poses[k] for k in visiting_order(n)]:
        targets = np.stack([pose.matrix @ r for r in rolls])
        q, ok = kinematics.solve_ik(targets, seeds=torch.tensor(previous), tool=CAMERA)
        q_np = q.double().cpu().numpy()
        keep = ok.cpu().numpy() & ~world.in_collision_batch(q_np, margin=margin_m)
        if not keep.any():
            continue
        good = q_np[keep]
        previous = good[np.argmin(np.abs(good - previous).max(axis=1))]
        views.append(previous)
    log.info("scan views: %d of %d reachable and collision-free", len(views), n)
    return views


def visiting_order(n: int) -> list[int]:
    """Ring indices in the order the scan visits them: the first view (the robot's side),
    then out one way round the ring to its far side, then the other way from beside the
    first. Straight round the ring, the step from the last view of one side to the first
    of the other crossed the far side, where the views are hardest to reach: the base
    turned most of a full turn in one move."""
    half = n // 2
    return [0, *range(1, half + 1), *range(n - 1, half, -1)]


def _roll(angle: float) -> NDArray[np.float64]:
    """A rotation about the local z (optical) axis, as a 4x4 to right-multiply a pose."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    return out
