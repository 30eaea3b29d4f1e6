"""Modes act through planned, collision-checked transfers on the simulated arm."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from probefield.motion.collision_world import CollisionWorld
from probefield.motion.kinematics import ArmKinematics
from probefield.motion.planned_robot import PlannedRobot
from probefield.motion.planner import PlanningFailed
from probefield.plugin_host import load_plugins, shared_registry
from probefield.plugin_host.switches import PluginSwitches
from probefield.sim.factory import make_sim_robot
from probefield_sdk import InteractionTarget, Pose, RobotContext
from probefield_sdk.mode_parts import build_mode


@pytest.fixture(scope="module")
def planned():
    sim = make_sim_robot("tiny-test", registry=shared_registry())
    kinematics = ArmKinematics()
    robot = PlannedRobot(sim, kinematics, CollisionWorld(kinematics))
    yield robot
    sim.close()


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
        straight = planned.world.path_collides(
            planned.backend.joint_positions(),
            planned.kinematics.solve_ik(goal.matrix[None], tool="poke_tip")[0][0].numpy(),
        )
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
