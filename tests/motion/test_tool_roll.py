"""A free-roll tool turns as little as it can about its axis between a view and a target."""

from __future__ import annotations

import numpy as np
import pytest

from probefield.feasibility import find_feasible
from probefield.motion.tool_roll import nearest_roll, roll_choices, same_but_roll, turned
from probefield.robot_model.franka_parameters import READY_Q
from probefield_sdk import Pose
from probefield_sdk.testing import box_on_table_view


def test_the_nearest_roll_keeps_point_and_axis_and_lines_x_up_with_the_tool_now():
    pose = Pose.approaching([0.5, 0.1, 0.1], [0, 0, -1], free_roll=True)
    now = turned(pose, 2.0).rotation  # the wrist turned 2 rad from the convention
    rolled = nearest_roll(pose, now)
    np.testing.assert_allclose(rolled.position, pose.position)
    np.testing.assert_allclose(rolled.rotation[:, 2], pose.rotation[:, 2], atol=1e-9)
    np.testing.assert_allclose(rolled.rotation, now, atol=1e-9)
    assert same_but_roll(rolled, pose) and rolled.free_roll
    fixed = Pose.approaching([0.5, 0.1, 0.1], [0, 0, -1])
    assert nearest_roll(fixed, now) is fixed and roll_choices(fixed, now) == [fixed]
    assert len(roll_choices(pose, now)) == 4


def test_an_offset_free_roll_pose_stays_free():
    pose = Pose.approaching([0.5, 0.0, 0.1], [0, 0, -1], free_roll=True)
    assert pose.offset(0.01, [1, 0, 0]).free_roll


class YawKinematics:
    """IK 'solves' a pose to q6 = the yaw of its x axis; yaws in `fails` are unreachable."""

    def __init__(self, fails: tuple[float, ...] = ()) -> None:
        self.fails = fails

    def solve_ik(self, target_poses, seeds=None, tool="poke_tip"):
        poses = np.asarray(target_poses)
        yaw = np.arctan2(poses[:, 1, 0], poses[:, 0, 0])
        q = np.zeros((len(poses), 7))
        q[:, 6] = yaw
        ok = np.array([not any(np.isclose(y, f, atol=1e-6) for f in self.fails) for y in yaw])
        return q, ok


class FreeWorld:
    def path_collides(self, q_from, q_to) -> bool:
        return False


def _yawed(yaws):
    def poses(point, normal):
        out = []
        for yaw in yaws:
            m = np.eye(4)
            m[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
            m[:3, 3] = point
            out.append(m)
        return np.stack(out)
    return poses


def test_of_a_targets_rolls_the_one_reached_soonest_wins_and_an_unreachable_one_gives_way():
    maps = box_on_table_view()
    pixel = tuple(np.argwhere(maps.valid)[0])
    q_now = np.zeros(7)
    q_now[6] = 1.0
    found = find_feasible([pixel], maps, YawKinematics(), FreeWorld(),
                          _yawed([-2.0, 1.2, 3.0]), q_now)
    assert found is not None and found[1][6] == pytest.approx(1.2)
    found = find_feasible([pixel], maps, YawKinematics(fails=(1.2,)), FreeWorld(),
                          _yawed([-2.0, 1.2, 3.0]), q_now)
    assert found is not None and found[1][6] == pytest.approx(3.0)



def test_a_free_roll_poke_pose_is_reached_without_turning_the_wrist_round(planned):
    turned_wrist = np.array(READY_Q)
    turned_wrist[6] += 2.0  # a camera view leaves the wrist turned like this
    above = [0.45, 0.0, 0.15]
    for free, most in ((True, 0.6), (False, None)):
        planned.backend.move_joints(turned_wrist)
        planned.move_to(Pose.approaching(above, [0, 0, -1], free_roll=free), tool="poke_tip")
        change = abs(planned.backend.joint_positions()[6] - turned_wrist[6])
        if most is not None:
            assert change < most
        else:
            assert change > 1.5  # the convention turns it back by about the 2 rad


def test_the_selections_roll_is_the_one_the_primitive_moves_to(planned):
    planned.backend.move_joints(np.array(READY_Q))
    pose = Pose.approaching([0.45, 0.05, 0.15], [0, 0, -1], free_roll=True)
    rolled = turned(pose, 1.0)
    q, ok = planned.kinematics.solve_ik(rolled.matrix[None],
                                        seeds=planned.backend.joint_positions(), tool="poke_tip")
    assert bool(ok[0])
    planned.hint("poke_tip", pose, q[0].numpy())
    planned.move_to(pose, tool="poke_tip")  # the primitive's own, conventional, roll
    np.testing.assert_allclose(planned.tool_pose("poke_tip").rotation, rolled.rotation,
                               atol=0.02)
