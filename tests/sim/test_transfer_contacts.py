"""The simulator's safety log: what the arm touched while it travelled, and how hard.

A run's figure "transfer contacts above 5 N" is only as good as this log, so it is checked
on a knock that must show, a press that must not (the target of the act phase), and a clean
transfer that touches nothing.
"""

from __future__ import annotations

import numpy as np
import pytest
from world_queries import top_centre

from probefield.sim.sim_robot import SimRobot
from probefield_sdk import GuardedMove, MotionFailed, Pose

DOWN = np.array([0.0, 0.0, -1.0])


@pytest.fixture(scope="module")
def robot(build_robot) -> SimRobot:
    return build_robot("tiny-test")


def test_a_knock_during_a_transfer_is_logged_with_its_link_body_and_force(robot) -> None:
    above = Pose.approaching([0.5, 0.1, 0.15], DOWN)
    robot.move_to(above, tool="poke_tip")
    robot.transfer_contacts()
    into = Pose.approaching(top_centre(robot.world, "rigid-box") - [0, 0, 0.03], DOWN)
    q = robot.solve_ik(into, "poke_tip")
    assert q is not None
    with pytest.raises(MotionFailed):
        robot.move_joints(q)
    events = robot.transfer_contacts()
    assert [(e.robot, e.other) for e in events if e.peak_n > 5.0] == [("poke_tip", "rigid-box")]
    assert max(e.peak_n for e in events) > 10.0
    robot.move_to(above, tool="poke_tip")
    robot.transfer_contacts()


def test_a_clean_transfer_logs_nothing(robot) -> None:
    robot.move_to(Pose.approaching([0.45, -0.1, 0.25], DOWN), tool="poke_tip")
    robot.transfer_contacts()
    robot.move_to(Pose.approaching([0.4, 0.15, 0.3], DOWN), tool="poke_tip")
    assert robot.transfer_contacts() == []


def test_leaving_the_pressed_target_is_not_a_knock_but_a_later_touch_is(robot) -> None:
    top = top_centre(robot.world, "rigid-box")
    pre = Pose.approaching(top + [0, 0, 0.03], DOWN)
    robot.move_to(pre, tool="poke_tip")
    robot.transfer_contacts()
    trace = robot.guarded_move(GuardedMove(direction=DOWN, distance=0.05, speed=0.02,
                                           max_force=8.0, tool="poke_tip"))
    assert trace.stop_reason == "force_limit"
    robot.move_to(pre, tool="poke_tip")  # starts touching the box it pressed
    assert [e for e in robot.transfer_contacts() if e.other == "rigid-box"] == []
    # once clear, the same box is an obstacle again
    q = robot.solve_ik(Pose.approaching(top - [0, 0, 0.03], DOWN), "poke_tip")
    with pytest.raises(MotionFailed):
        robot.move_joints(q)
    assert any(e.other == "rigid-box" for e in robot.transfer_contacts())
    robot.move_to(pre, tool="poke_tip")
