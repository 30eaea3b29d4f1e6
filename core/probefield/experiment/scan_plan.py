"""The scan's motions planned before anything moves: the dry run and the first-motion prompt.

On a real arm the operator should see where the robot is about to go before it goes; the
scan is the only part of a run that is known in advance (everything after depends on the
map), so it is planned here exactly as `experiment.scan` will run it.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from probefield.experiment.run_config import RunConfig
from probefield.scenes.schema import Scene
from probefield_sdk import MotionFailed

log = logging.getLogger(__name__)


@dataclass
class PlannedTransfer:
    """One scan view's transfer: the joint goal, where the camera will be, the checked
    waypoints from the previous configuration, or why it is refused (then skipped)."""

    view: int
    goal: np.ndarray
    camera: np.ndarray
    waypoints: list[np.ndarray] = field(default_factory=list)
    refused: str | None = None


@dataclass
class MotionPlan:
    """The motions a run makes before its map exists (the scan), from `start`."""

    robot: str
    start: np.ndarray
    transfers: list[PlannedTransfer]
    tool_frames: tuple[str, ...]
    #: Views on the scan ring; those without a collision-free IK solution are not planned.
    ring_views: int = 0
    #: The last transfer goes to the overhead view (`scan.overhead_view`), not the ring.
    overhead: bool = False

    @property
    def reachable(self) -> int:
        return sum(t.refused is None for t in self.transfers)


def plan_scan(config: RunConfig, scene: Scene, backend: Any) -> MotionPlan:
    """The scan's views and each checked transfer, as the loop will run them, moving nothing.

    The same planner calls as `experiment.scan` (same views, same seed, the table as the
    only obstacle since no map exists yet), chained from the backend's current joints; a
    refused view is skipped by the run, so the next transfer starts where the last good one
    ended. A backend with its own pre-motion check (`check_transfer`, the Franka's joint
    limits and workspace box) is asked too. Motions after the scan depend on the map and
    are planned, checked the same way, during the run.
    """
    from probefield.experiment.scan import planning_models, scan_sequence
    from probefield.motion.planner import PlannerSettings, PlanningFailed, plan_joint_path
    from probefield.motion.scan_views import CAMERA
    from probefield.robot.backend import TransferChecker

    kinematics, world = planning_models(backend, scene)  # as the Experimenter plans
    s = config.scan
    ring, overhead = scan_sequence(kinematics, world, scene, s, config.seed)
    goals = ring if overhead is None else [*ring, overhead]
    settings = PlannerSettings()
    here = np.asarray(backend.joint_positions(), dtype=float)
    start = here.copy()
    check = backend.check_transfer if isinstance(backend, TransferChecker) else None
    transfers = []
    for index, goal in enumerate(goals):
        camera = kinematics.link_transforms_numpy(goal)[kinematics.frame_index[CAMERA], 0]
        planned = PlannedTransfer(index, np.asarray(goal, float), camera[:3, 3].copy())
        try:
            path = plan_joint_path(kinematics, world, here, goal, settings)
            previous = here
            for q in path:
                if check is not None:
                    check(q, start=previous)
                previous = np.asarray(q, float)
            planned.waypoints = [np.asarray(q, float) for q in path]
            here = planned.waypoints[-1] if planned.waypoints else here
        except (PlanningFailed, MotionFailed) as exc:
            planned.refused = str(exc)
        log.info("scan view %d: %s", index, planned.refused or
                 f"{len(planned.waypoints)} waypoint(s)")
        transfers.append(planned)
    return MotionPlan(config.robot.kind, start, transfers, tuple(backend.tool_frames), s.views,
                      overhead is not None)
