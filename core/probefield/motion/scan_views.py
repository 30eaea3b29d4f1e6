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
#: Camera rolls tried per view, preferred first (0: the `Pose.approaching` convention).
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
    """Collision-free joint configurations (7,) of the reachable views of the ring, in
    ring order (`_reachable`)."""
    poses = view_poses(table_center, n, radius, height, phase_rad)
    views = [q for q in _reachable(kinematics, world, poses, seed, margin_m) if q is not None]
    log.info("scan views: %d of %d reachable and collision-free", len(views), n)
    return views


def overhead_view(kinematics: ArmKinematics, world: CollisionWorld, table_center: NDArray,
                  height: float = 0.5, seed: int = 0, margin_m: float = 0.02
                  ) -> NDArray[np.float64] | None:
    """The joint configuration (7,) of a camera straight above `table_center` at `height`,
    looking down, or None when no roll of it is reachable and collision-free.

    A tool that acts on the table from above stands in nearly this posture, so the arm's
    transfers between this view and its targets are short (about half those from a ring
    view, which looks in at a slant with the base turned and the elbow folded); the
    experiment waits here between interactions. Solved as the ring is.
    """
    centre = np.asarray(table_center, dtype=float).reshape(3)
    pose = Pose.approaching(centre + np.array([0.0, 0.0, height]), np.array([0.0, 0.0, -1.0]))
    q = _reachable(kinematics, world, [pose], seed, margin_m)[0]
    if q is None:
        log.info("overhead view: not reachable at %.2f m above the table centre", height)
    return q


def _reachable(kinematics: ArmKinematics, world: CollisionWorld, poses: list[Pose],
               seed: int, margin_m: float) -> list[NDArray[np.float64] | None]:
    """Per camera pose, the configuration of its first roll (`ROLLS_RAD`) with a
    collision-free IK solution, or None. All go to IK in one batch, seeded at the ready
    pose (so the solutions stay in the elbow-up branch the scan moves between); `seed`
    fixes the random restarts."""
    torch.manual_seed(seed)
    # Rolls about the optical axis keep the view but change the wrist; the first that works wins.
    rolls = [_roll(angle) for angle in ROLLS_RAD]
    targets = np.stack([p.matrix @ r for p in poses for r in rolls])
    q, ok = kinematics.solve_ik(targets, seeds=torch.tensor(READY_Q), tool=CAMERA)
    q_np = q.double().cpu().numpy()
    keep = ok.cpu().numpy() & ~world.in_collision_batch(q_np, margin=margin_m)
    out: list[NDArray[np.float64] | None] = []
    for rows in np.arange(len(targets)).reshape(len(poses), len(rolls)):
        good = rows[keep[rows]]
        out.append(q_np[good[0]] if len(good) else None)
    return out


def _roll(angle: float) -> NDArray[np.float64]:
    """A rotation about the local z (optical) axis, as a 4x4 to right-multiply a pose."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    return out
