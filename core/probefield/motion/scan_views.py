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
#: A roll whose arm blocks more than this share of the camera's rays is passed over for
#: the next; an arm link across the image hides half the scene from that keyframe.
MAX_BLOCKED = 0.25
#: Half-angle (rad) of the cone of rays checked, and how far along them (m).
RAY_HALF_ANGLE = np.radians(25.0)
RAY_DISTANCES = np.linspace(0.03, 0.6, 20)


def view_poses(table_center: NDArray, n: int, radius: float, height: float) -> list[Pose]:
    """`n` camera poses evenly on a ring of `radius` at `height` above the centre, aimed at it.

    The ring starts on the robot's side (-x from the centre), where views are most reachable.
    """
    centre = np.asarray(table_center, dtype=float).reshape(3)
    poses = []
    for angle in np.pi + 2 * np.pi * np.arange(n) / n:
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
    attempts: int = 6,
) -> list[NDArray[np.float64]]:
    """Collision-free joint configurations (7,) of the reachable views of the ring.

    All views go to IK in one batch, seeded at the ready pose (so the solutions stay in the
    elbow-up branch the scan moves between); `seed` fixes the random restarts.
    """
    poses = view_poses(table_center, n, radius, height)
    kinematics.seed_restarts(seed)
    # Rolls about the optical axis keep the view but change the wrist; the first that works
    # and leaves the camera clear of the arm wins. A view whose solutions all put the arm
    # in front of the camera is solved again (fresh restarts) up to `attempts` times.
    rolls = [_roll(angle) for angle in ROLLS_RAD]
    chosen: dict[int, NDArray[np.float64]] = {}
    fallback: dict[int, tuple[float, NDArray[np.float64]]] = {}
    pending = list(range(n))
    for _ in range(attempts):
        if not pending:
            break
        targets = np.stack([poses[v].matrix @ r for v in pending for r in rolls])
        q, ok = kinematics.solve_ik(targets, seeds=torch.tensor(READY_Q), tool=CAMERA)
        q_np = q.double().cpu().numpy()
        keep = ok.cpu().numpy() & ~world.in_collision_batch(q_np, margin=margin_m)
        for view, rows in zip(pending, np.arange(len(targets)).reshape(-1, len(rolls)),
                              strict=True):
            for row in rows[keep[rows]]:
                share = blocked_share(kinematics, world, q_np[row], float(table_center[2]))
                if share <= MAX_BLOCKED:
                    chosen[view] = q_np[row]
                    break
                if view not in fallback or share < fallback[view][0]:
                    fallback[view] = (share, q_np[row])
        pending = [v for v in pending if v not in chosen]
    for view in pending:
        if view in fallback:
            log.warning("scan view %d: the arm blocks %.0f%% of the camera at best", view,
                        100 * fallback[view][0])
            chosen[view] = fallback[view][1]
    views = [chosen[v] for v in range(n) if v in chosen]
    log.info("scan views: %d of %d reachable and collision-free", len(views), n)
    return views


def blocked_share(kinematics: ArmKinematics, world: CollisionWorld, q: NDArray,
                  table_height: float, grid: int = 9) -> float:
    """The share of a cone of camera rays that meet the arm before the table."""
    camera = kinematics.forward(q, CAMERA)[0].double().cpu().numpy()
    spread = np.tan(RAY_HALF_ANGLE) * np.linspace(-1.0, 1.0, grid)
    x, y = np.meshgrid(spread, spread)
    rays = np.stack([x, y, np.ones_like(x)], axis=-1).reshape(-1, 3)
    rays = (rays / np.linalg.norm(rays, axis=-1, keepdims=True)) @ camera[:3, :3].T
    points = camera[:3, 3] + rays[:, None, :] * RAY_DISTANCES[None, :, None]
    above = points[..., 2] > table_height
    on_arm = world.robot_points(points, q, padding=0.0) & above
    return float(on_arm.any(axis=1).mean())


def _roll(angle: float) -> NDArray[np.float64]:
    """A rotation about the local z (optical) axis, as a 4x4 to right-multiply a pose."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    return out
