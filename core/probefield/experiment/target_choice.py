"""Choosing the next target: the query views' maps, the strategy's pick among feasible
pixels, checked for IK and a collision-free path."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from probefield.experiment.active_mode import ActiveMode
from probefield.experiment.map_render import MapRenderer
from probefield.experiment.run_config import RunConfig
from probefield.experiment.run_state import RunState
from probefield.maps.view_maps import ViewMaps
from probefield.motion.kinematics import ArmKinematics
from probefield.motion.planned_robot import PlannedRobot
from probefield.motion.tool_roll import roll_choices
from probefield.motion.transfer_check import TransferCheck
from probefield.record.interaction import Interaction
from probefield.selection.selection_step import Selection, select_from_views
from probefield_sdk import InteractionFailed, Pose

#: Selection attempts per interaction: the candidates of a failed attempt are masked, so
#: the next one ranks the rest (low, pitched push poses fail IK or collide often).
SELECTION_ROUNDS = 6


def measured_points(entries: Sequence[Interaction], attribute: str = "point"
                    ) -> dict[str, np.ndarray]:
    """Per head, the 3D target points of the successful measurements so far (or, with
    `attribute="normal"`, the surface normals there, in the same order)."""
    out: dict[str, list] = {}
    for entry in entries:
        if entry.success:
            out.setdefault(entry.property, []).append(list(getattr(entry, attribute)))
    return {head: np.asarray(values) for head, values in out.items()}


class TargetChooser:
    """Renders the maps selection ranks and picks the next (view, pixel, pose)."""

    def __init__(self, config: RunConfig, renderer: MapRenderer, robot: PlannedRobot,
                 kinematics: ArmKinematics, transfer_check: TransferCheck,
                 rng: np.random.Generator) -> None:
        self.config, self.renderer, self.robot = config, renderer, robot
        self.kinematics, self.transfer_check, self.rng = kinematics, transfer_check, rng

    def query_maps(self, state: RunState) -> list[ViewMaps]:
        """The query views as selection ranks them (coverage of the measurements included)."""
        measured = measured_points(state.entries)
        normals = measured_points(state.entries, "normal")
        return [self.renderer.render(state, v, measured, normals) for v in state.query_views()]

    def actionable_doubt(self, mode: ActiveMode, maps: Sequence[ViewMaps],
                         any_left: bool = False) -> float:
        """The highest uncertainty over pixels the mode could still act on (-1 with
        `any_left` when there are none)."""
        best = -1.0 if any_left else 0.0
        for m in maps:
            feasible, _ = mode.feasibility.evaluate(m.surface)
            allowed = feasible & mode.queries[m.view.keyframe].allowed
            if allowed.any():
                best = max(best, float(m.heads[mode.head.name].score[allowed].max()))
        return best

    def select(self, mode: ActiveMode, maps: Sequence[ViewMaps],
               state: RunState) -> Selection | None:
        """The best feasible target the arm can reach without collision, or None.
        `state`: the run so far, whose readings a strategy may weigh (`reach`)."""
        tool = mode.approach(np.array([0.5, 0.0, 0.05]), np.array([-1.0, 0.0, 0.0]))[1]
        turned_now = self.robot.tool_pose(tool).rotation

        def pose_for_target(point: np.ndarray, normal: np.ndarray) -> np.ndarray:
            """The approach pose, or a free-roll one's rolls (the motion's `roll_choices`,
            as the primitive's `move_to` will turn it from here)."""
            try:
                pose = mode.approach(point, normal)[0]
            except (InteractionFailed, ValueError):
                return Pose([10.0, 0.0, 0.0]).matrix  # unreachable: the IK check rejects it
            return np.stack([p.matrix for p in roll_choices(pose, turned_now)])

        # where the tool is now and where this head was read, for a strategy that weighs
        # travel and what earlier readings already taught (`reach`). Waiting overhead, the
        # arm is about as far from every target (that is the overhead view's point), and
        # "nearest the tool" would only mean nearest the table centre: on the generated
        # laundry family that bias slowed the maps (docs/results.md, "The arm waits over
        # the table"), so no tool point is given there
        here = None if state.overhead is not None else self.robot.tool_pose(tool).position
        extra = {"tool_point": here,
                 "measured": measured_points(state.entries).get(
                     mode.head.name, np.zeros((0, 3)))}
        queries = [(m.surface, {**m.strategy_maps(mode.head.name), **extra},
                    mode.queries[m.view.keyframe]) for m in maps]
        chosen = None
        for _ in range(SELECTION_ROUNDS):  # each round masks the candidates that failed
            chosen = select_from_views(queries, mode.strategy, mode.feasibility,
                                       self.kinematics, self.transfer_check.for_tool(tool),
                                       self.robot.backend.joint_positions(), pose_for_target,
                                       tool=tool, candidates=self.config.selection.candidates,
                                       rng=self.rng)
            if chosen is not None or self.actionable_doubt(mode, maps, any_left=True) < 0:
                break
        if chosen is not None:
            self.robot.hint(tool, mode.approach(chosen.point, chosen.normal)[0], chosen.q)
        return chosen
