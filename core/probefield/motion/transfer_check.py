"""The selection's transfer check: would the planner find a way to this candidate?"""

from __future__ import annotations

from dataclasses import replace

from probefield.motion.collision_world import CollisionWorld
from probefield.motion.kinematics import ArmKinematics, ArrayOrTensor
from probefield.motion.planner import PlannerSettings, PlanningFailed, plan_joint_path


class TransferCheck:
    """The selection's path check, answered by the planner rather than a straight line.

    `find_feasible` asks whether the arm can get from here to a candidate's joint
    solution. A straight joint path from a high camera view to a low pre-contact pose often
    sweeps through some object; the transfer that would actually run lifts over it. So a
    candidate passes when the straight path or a lifted one is free (random vias are left
    to the real transfer: too slow to try for every candidate).
    """

    def __init__(self, kinematics: ArmKinematics, world: CollisionWorld,
                 settings: PlannerSettings | None = None, tool: str | None = None) -> None:
        self.kinematics = kinematics
        self.world = world
        self.settings = replace(settings or PlannerSettings(), random_tries=0)
        self.tool = tool

    def for_tool(self, tool: str) -> TransferCheck:
        """The same check for candidates `tool` measures at, with the clearances of the
        transfer that would run (the capped one for the probe of a press or a push only)."""
        return TransferCheck(self.kinematics, self.world, self.settings, tool)

    def path_collides(self, q_from: ArrayOrTensor, q_to: ArrayOrTensor) -> bool:
        try:
            plan_joint_path(self.kinematics, self.world, q_from, q_to, self.settings,
                            measuring=self.tool)
        except PlanningFailed:
            return True
        return False
