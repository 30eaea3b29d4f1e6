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
from probefield.robot_model.franka_parameters import READY_Q, VELOCITY_LIMITS
from probefield_sdk import Pose

log = logging.getLogger(__name__)

CAMERA = "wrist_camera"
#: Camera rolls tried per view, preferred first (0: the `Pose.approaching` convention).
ROLLS_RAD = (0.0, np.pi / 2, -np.pi / 2, np.pi)
#: Each roll's half-turn partner in `ROLLS_RAD`: the same view upside down, which covers
#: the same patch of table (a quarter turn would trade a landscape view for a portrait one).
HALF_TURN = (3, 2, 1, 0)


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

    All views go to IK in one batch, seeded at the ready pose (so the solutions stay in the
    elbow-up branch the scan moves between); `seed` fixes the random restarts. The first
    roll about the optical axis that works decides what the view covers; that roll and its
    half turn (the same image upside down) are then solved again from the view before (the
    ready pose, where a run starts, for the first), and the configuration the arm reaches
    soonest is kept: from the ready pose, neighbouring views came out in other arm branches,
    with joints 1 and 3 turning 3-4 rad against each other and joint 7 up to 3.2 rad
    between views.
    """
    poses = view_poses(table_center, n, radius, height, phase_rad)
    torch.manual_seed(seed)
    # Rolls about the optical axis keep the view but change the wrist; the first that works wins.
    rolls = [_roll(angle) for angle in ROLLS_RAD]
    targets = np.stack([p.matrix @ r for p in poses for r in rolls])
    q, ok = kinematics.solve_ik(targets, seeds=torch.tensor(READY_Q), tool=CAMERA)
    q_np = q.double().cpu().numpy()
    keep = ok.cpu().numpy() & ~world.in_collision_batch(q_np, margin=margin_m)
    views: list[NDArray[np.float64]] = []
    before = np.asarray(READY_Q, dtype=float)
    for rows in np.arange(len(targets)).reshape(n, len(rolls)):
        good = rows[keep[rows]]
        if not len(good):
            continue
        first = int(good[0])
        # the roll the batch chose and its half turn, solved again from the view before:
        # seeded at the ready pose, neighbouring views land in other arm branches
        pair = targets[[first, int(rows[HALF_TURN[first - rows[0]]])]]
        near, reached = kinematics.solve_ik(pair, seeds=torch.tensor(before), tool=CAMERA)
        near_np = near.double().cpu().numpy()
        reached_np = reached.cpu().numpy() & ~world.in_collision_batch(near_np,
                                                                      margin=margin_m)
        choices = [q_np[first], *near_np[reached_np]]
        before = min(choices, key=lambda q: travel_s(before, q))
        views.append(before)
    log.info("scan views: %d of %d reachable and collision-free", len(views), n)
    return views


def travel_s(q0: NDArray, q1: NDArray) -> float:
    """Seconds of a joint move at full speed, in proportion to what any smooth profile
    takes: the joint furthest from its goal for its speed limit."""
    return float(np.max(np.abs(np.asarray(q1) - q0) / np.asarray(VELOCITY_LIMITS)))


def _roll(angle: float) -> NDArray[np.float64]:
    """A rotation about the local z (optical) axis, as a 4x4 to right-multiply a pose."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    return out
