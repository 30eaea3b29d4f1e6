"""The robot a mode's primitive gets: the backend, with every transfer planned and checked.

A primitive says `move_to(pose, tool=...)`; here that becomes IK, a collision-checked joint
path (with via-pose fallback) against the table and the field's mesh, and only then the
backend's joint motions. A guarded move's line is checked first (the arm behind the tool
must not meet the scene on its full travel), then goes to the backend, whose own force and
travel limits apply; sensing goes straight to it.
"""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import NDArray

from probefield.motion.collision_world import CollisionWorld
from probefield.motion.kinematics import ArmKinematics
from probefield.motion.planner import (
    PlannerSettings,
    PlanningFailed,
    act_path,
    plan_joint_path,
    plan_transfer,
)
from probefield.motion.tool_roll import roll_choices, same_but_roll
from probefield.robot.backend import RobotBackend
from probefield_sdk import GuardedMove, MotionTrace, Pose

log = logging.getLogger(__name__)


class PlannedRobot:
    """Implements the SDK's `RobotContext` over a `RobotBackend` (world = robot base frame)."""

    def __init__(self, backend: RobotBackend, kinematics: ArmKinematics, world: CollisionWorld,
                 settings: PlannerSettings | None = None,
                 workspace: tuple[NDArray, NDArray] | None = None) -> None:
        self.backend = backend
        self.kinematics = kinematics
        self.world = world
        self.settings = settings or PlannerSettings()
        self.workspace = None if workspace is None else (
            np.asarray(workspace[0], float), np.asarray(workspace[1], float))
        self.transfers = 0
        #: Joint motions sent to the backend, every one of them a checked path segment.
        self.checked_motions = 0
        self._hints: list[tuple[str, Pose, NDArray]] = []

    def hint(self, tool: str, pose: Pose, q: NDArray) -> None:
        """Remember an IK solution `q` for `tool` at `pose`, found while selecting.

        IK is randomised: the selection's check found a collision-free solution, and the
        primitive's `move_to` of that same pose reuses it rather than risk another. For a
        free-roll pose "the same" is the same point and axis: the selection chose the roll.
        """
        self._hints = [(tool, pose, np.asarray(q, float))]

    def _hinted(self, tool: str, pose: Pose) -> NDArray | None:
        for hint_tool, hinted, q in self._hints:
            if hint_tool != tool:
                continue
            if (same_but_roll(hinted, pose) if pose.free_roll
                    else np.allclose(hinted.matrix, pose.matrix, atol=1e-6)):
                return q
        return None

    @property
    def capabilities(self) -> frozenset[str]:
        return self.backend.capabilities

    def tool_pose(self, tool: str) -> Pose:
        return self.backend.tool_pose(tool)

    def move_to(self, pose: Pose, *, tool: str) -> None:
        low, high = self.workspace if self.workspace is not None else (None, None)
        if low is not None and not (np.all(pose.position >= low) and np.all(pose.position <= high)):
            raise PlanningFailed(
                "workspace", f"{tool} target {pose.position.round(3).tolist()} is outside the "
                f"workspace box {self.workspace[0].tolist()} .. {self.workspace[1].tolist()}",
            )
        hinted = self._hinted(tool, pose)
        # a free-roll pose turns as little as it can from here; a roll past joint 7's
        # limit gives way to the next (`roll_choices`)
        rolls = ([pose] if hinted is not None
                 else roll_choices(pose, self.backend.tool_pose(tool).rotation))
        for k, rolled in enumerate(rolls):
            try:
                path = plan_transfer(self.kinematics, self.world, self.backend.joint_positions(),
                                     rolled, tool, self.settings, goal_q=hinted)
            except PlanningFailed as exc:
                if exc.reason in ("no_ik", "collision") and k + 1 < len(rolls):
                    continue
                raise
            break
        log.debug("transfer to %s with %d via(s)", pose.position.round(3), len(path) - 1)
        self._follow(path)

    def move_joints(self, goal: NDArray) -> None:
        """A checked transfer to a joint goal (scan views, the interaction view)."""
        self._follow(plan_joint_path(self.kinematics, self.world,
                                     self.backend.joint_positions(), goal, self.settings))

    def _follow(self, path: list[NDArray]) -> None:
        for q in path:
            self.checked_motions += 1
            self.backend.move_joints(q)
        self.transfers += 1

    def guarded_move(self, move: GuardedMove) -> MotionTrace:
        q = np.asarray(self.backend.joint_positions(), dtype=float)
        act_path(self.kinematics, self.world, q, self.backend.tool_pose(move.tool),
                 np.asarray(move.direction, dtype=float), move.distance, move.tool,
                 self.settings)
        return self.backend.guarded_move(move)

    def read_wrench(self) -> NDArray:
        return self.backend.read_wrench()

    def read_sensor(self, name: str) -> NDArray:
        return self.backend.read_sensor(name)
