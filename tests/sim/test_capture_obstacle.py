"""After the robot moves an object, the planner keeps clear of where the object is now.

The field's mesh follows a pushed object only after training on the new keyframe; the
capture taken right after the push is the planner's other obstacle. Checked in the
simulator: a box moved 12 cm, one capture, and tool poses inside the box's new place are
refused while its old place is free.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from world_queries import top_centre

from probefield.maps.capture_obstacle import capture_obstacle
from probefield.motion.collision_world import CollisionWorld, TableBox
from probefield.motion.kinematics import ArmKinematics
from probefield.sim.sim_robot import SimRobot
from probefield_sdk import Pose

DOWN = np.array([0.0, 0.0, -1.0])


@pytest.fixture(scope="module")
def robot(build_robot) -> SimRobot:
    return build_robot("tiny-test")


def _move_free_body(robot: SimRobot, name: str, offset: np.ndarray) -> None:
    model, data = robot.world.model, robot.world.data
    address = model.jnt_qposadr[model.joint(f"{name}_free").id]
    data.qpos[address : address + 3] += offset
    mujoco.mj_forward(model, data)


def test_the_planner_avoids_a_moved_box_where_the_capture_shows_it(robot) -> None:
    old = top_centre(robot.world, "rigid-box")
    _move_free_body(robot, "rigid-box", np.array([0.12, 0.0, 0.0]))
    robot.hold(0.3)
    new = top_centre(robot.world, "rigid-box")
    assert np.linalg.norm(new[:2] - old[:2]) > 0.1
    frame = robot.capture(robot.evaluation_cameras()[0], noise=True)
    table = robot.world.scene.table.height
    low = np.array([0.2, -0.4, table + 0.015])
    high = np.array([0.85, 0.4, table + 0.3])
    mesh = capture_obstacle(frame, low, high)
    assert mesh is not None and mesh.is_watertight
    kinematics = ArmKinematics()
    world = CollisionWorld(kinematics, TableBox.of(robot.world.scene.table))
    world.add_mesh("capture", mesh)

    def tip_at(point: np.ndarray) -> np.ndarray:
        q = robot.solve_ik(Pose.approaching(point, DOWN), "poke_tip")
        assert q is not None
        return q

    assert world.in_collision(tip_at(new - [0, 0, 0.02]))  # inside the box where it is now
    assert not world.in_collision(tip_at(old - [0, 0, 0.02]))  # its old place is free
    assert not world.in_collision(tip_at(new + [0, 0, 0.03]))  # only the box, not a slab
    assert mesh.bounds[1][2] == pytest.approx(new[2], abs=0.01)  # as high as the box


def test_a_stray_depth_pixel_is_not_an_obstacle(robot) -> None:
    frame = robot.capture(robot.evaluation_cameras()[0], noise=False)
    table = robot.world.scene.table.height
    low = np.array([0.2, -0.4, table + 0.015])
    high = np.array([0.85, 0.4, table + 0.3])
    before = capture_obstacle(frame, low, high)
    assert before is not None
    depth = frame.depth.copy()
    depth[5, 5] *= 0.5  # one flying pixel, halfway to the camera
    stray = capture_obstacle(type(frame)(**{**frame.__dict__, "depth": depth}), low, high)
    assert stray is not None and np.allclose(stray.bounds, before.bounds)
