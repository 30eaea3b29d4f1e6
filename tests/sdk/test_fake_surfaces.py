"""The fake robot's three surfaces behave like the simulator's objects a mode will meet."""

from __future__ import annotations

import numpy as np
import pytest

from probefield_sdk import GuardedMove, Pose
from probefield_sdk.testing import FakeRobot
from probefield_sdk.testing.fake_robot import IMPACT_N_S_PER_M

DOWN = np.array([0.0, 0.0, -1.0])


def press(robot: FakeRobot, speed: float, max_force: float = 60.0, distance: float = 0.04):
    """A press from 1 cm above the surface z = 0."""
    robot.move_to(Pose.approaching([0.0, 0.0, 0.01], DOWN), tool="poke_tip")
    return robot.guarded_move(GuardedMove(DOWN, distance, speed, max_force, "poke_tip"))


@pytest.mark.parametrize("speed", [0.01, 0.03, 0.1])
def test_first_contact_with_a_rigid_block_has_an_impact_proportional_to_speed(speed):
    motion = press(FakeRobot.rigid_block(), speed, max_force=1e3, distance=0.01 + 0.04 * speed)
    force = motion.force_against(DOWN)
    first = force[motion.commanded[:, 2] < 0.0]  # the first 40 ms of contact
    assert first.max() == pytest.approx(IMPACT_N_S_PER_M * speed, rel=0.25)
    assert force[motion.commanded[:, 2] >= 0.0].max() == 0.0


def test_a_soft_spring_takes_the_impact_and_reads_its_stiffness():
    motion = press(FakeRobot.soft_spring(stiffness=300.0), 0.1)
    force = motion.force_against(DOWN)
    depth = -motion.position[:, 2]  # how far the tool is into the surface
    touching = depth > 0.002
    assert force[depth > 0][:5].max() < 1.0, "no impact on a sprung surface"
    assert np.allclose(force[touching] / depth[touching], 300.0, rtol=0.02)


def test_the_arm_gives_way_to_the_contact_through_its_compliance():
    # the tool's measured travel shows the surface's stiffness; the setpoint runs ahead of
    # it by force / controller stiffness, so the force rises at the series stiffness
    motion = press(FakeRobot.rigid_block(impact=0.0), 0.01, max_force=15.0)
    lag = (motion.commanded - motion.position) @ DOWN
    force = motion.force_against(DOWN)
    assert motion.stop_reason == "force_limit"
    np.testing.assert_allclose(lag[force > 1.0], force[force > 1.0] / 800.0, rtol=1e-6)


@pytest.mark.parametrize("normal", [(-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)])
def test_a_sliding_box_gives_way_at_its_stiction_whatever_face_is_pressed(normal):
    normal = np.asarray(normal)
    robot = FakeRobot.sliding_box((0.0, 0.0, 0.0), normal, stiction=2.0, impact=0.0)
    robot.move_to(Pose.approaching(0.01 * normal, -normal), tool="push_tip")
    motion = robot.guarded_move(GuardedMove(-normal, 0.05, 0.005, 20.0, "push_tip"))
    force = motion.force_against(-normal)
    assert motion.stop_reason == "travel_limit"
    assert force.max() == pytest.approx(2.0, rel=0.01)
    assert force[-1] == pytest.approx(0.6 * 2.0, rel=0.01)


def test_a_push_that_starts_in_contact_has_no_second_impact():
    robot = FakeRobot.rigid_block((0.0, 0.0, 0.0), impact=IMPACT_N_S_PER_M)
    robot.move_to(Pose.approaching([0.0, 0.0, 0.005], DOWN), tool="poke_tip")
    touch = robot.guarded_move(GuardedMove(DOWN, 0.02, 0.01, 1.0, "poke_tip"))
    assert touch.stop_reason == "force_limit"
    push = robot.guarded_move(GuardedMove(DOWN, 0.0005, 0.01, 60.0, "poke_tip"))
    force = push.force_against(DOWN)
    assert np.all(np.diff(force) >= -1e-9), "from rest the force only builds"


def test_the_surfaces_say_what_they_are():
    assert FakeRobot.rigid_block().surface == "rigid_block"
    assert FakeRobot.soft_spring().surface == "soft_spring"
    assert FakeRobot.sliding_box().surface == "sliding_box"
    with pytest.raises(ValueError, match="stiffness must be positive"):
        FakeRobot.soft_spring(stiffness=0.0)
