"""Modes act through planned, collision-checked transfers on the simulated arm."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from probefield.motion.planned_robot import PlannedRobot
from probefield.motion.planner import PlanningFailed
from probefield.plugin_host import load_plugins
from probefield.plugin_host.switches import PluginSwitches
from probefield_sdk import InteractionTarget, Pose, RobotContext
from probefield_sdk.mode_parts import build_mode


def top_of(robot: PlannedRobot, index: int) -> np.ndarray:
    obj = robot.backend.world.scene.objects[index]
    return np.array(obj.pose.position) + [0, 0, obj.shape.size[2] / 2]


def test_the_poke_mode_runs_through_planned_transfers(planned):
    assert isinstance(planned, RobotContext)
    poke = build_mode(load_plugins(switches=PluginSwitches()), "poke")
    trace = poke.primitive.execute(planned, InteractionTarget(top_of(planned, 0), [0, 0, 1]),
                                   poke.sensor)
    label = poke.converter.convert(trace)
    assert label.value == 2  # "soft" in poke's [table, rigid, soft]: 300 N/m declared
    assert planned.transfers >= 2  # approach and retreat were both planned


def test_a_transfer_into_the_table_is_refused_before_anything_moves(planned):
    before = planned.backend.joint_positions()
    below = Pose.approaching([0.5, 0.0, -0.03], [0, 0, -1])
    with pytest.raises(PlanningFailed):
        planned.move_to(below, tool="poke_tip")
    np.testing.assert_allclose(planned.backend.joint_positions(), before, atol=1e-3)


def test_an_obstacle_in_the_world_makes_the_transfer_go_around_it(planned):
    start = Pose.approaching(top_of(planned, 0) + [0, 0, 0.06], [0, 0, -1])
    goal = Pose.approaching(top_of(planned, 1) + [0, 0, 0.06], [0, 0, -1])
    planned.move_to(start, tool="poke_tip")
    wall = trimesh.creation.box(extents=[0.3, 0.02, 0.25])
    wall.apply_translation([0.5, 0.0, 0.125])  # between the two boxes
    planned.world.add_mesh("wall", wall)
    try:
        here = planned.backend.joint_positions()
        # the goal solved from here, as the transfer solves it (an unseeded solve may land
        # on a configuration whose straight path happens to pass the wall)
        straight = planned.world.path_collides(
            here, planned.kinematics.solve_ik(goal.matrix[None], seeds=here,
                                              tool="poke_tip")[0][0].numpy())
        planned.move_to(goal, tool="poke_tip")
    finally:
        planned.world.remove("wall")
    assert straight, "the straight transfer should have crossed the wall"
    reached = planned.backend.tool_pose("poke_tip").position
    np.testing.assert_allclose(reached, goal.position, atol=0.01)


def test_targets_outside_the_configured_workspace_box_are_refused(planned):
    scene_robot = planned.backend.world.scene.robot
    boxed = PlannedRobot(planned.backend, planned.kinematics, planned.world,
                         workspace=(scene_robot.workspace_low, scene_robot.workspace_high))
    far = Pose.approaching([0.95, 0.0, 0.3], [0, 0, -1])  # x beyond workspace_high
    with pytest.raises(PlanningFailed) as failure:
        boxed.move_to(far, tool="poke_tip")
    assert failure.value.reason == "workspace"


def test_a_press_that_would_drive_the_hand_into_the_scene_is_refused_before_it_runs(planned):
    """A guarded move stops on force, not on the model: pressing beside a taller thing
    would bring the hand down onto it, which only the check of the move's line can see."""
    from probefield_sdk import GuardedMove

    planned.move_to(Pose.approaching(top_of(planned, 0) + [0, 0, 0.05], [0, 0, -1]),
                    tool="poke_tip")
    press = GuardedMove(direction=[0, 0, -1], distance=0.07, speed=0.01, max_force=15.0,
                        tool="poke_tip")
    before = planned.backend.joint_positions()
    hand_z = planned.kinematics.link_transforms_numpy(before[None])[
        planned.kinematics.frame_index["hand"], 0][2, 3]
    tip = planned.backend.tool_pose("poke_tip").position
    # beside the tool, within the hand's reach but clear of the tip; its top just under
    # the hand before the press, well above it at the press's end
    ledge = trimesh.creation.box(extents=[0.1, 0.045, hand_z - 0.045])
    ledge.apply_translation([tip[0], tip[1] - 0.0575, (hand_z - 0.045) / 2])
    planned.world.add_mesh("ledge", ledge)
    try:
        with pytest.raises(PlanningFailed) as refused:
            planned.guarded_move(press)
    finally:
        planned.world.remove("ledge")
    assert refused.value.reason == "collision" and "act move" in str(refused.value)
    np.testing.assert_allclose(planned.backend.joint_positions(), before, atol=1e-3)
    trace = planned.guarded_move(press)  # without the ledge the same press runs
    assert trace.stop_reason in ("force_limit", "travel_limit")
