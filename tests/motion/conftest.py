"""A planned robot over the simulated arm on tiny-test, one per test module."""

from __future__ import annotations

import pytest

from probefield.motion.collision_world import CollisionWorld
from probefield.motion.kinematics import ArmKinematics
from probefield.motion.planned_robot import PlannedRobot
from probefield.plugin_host import shared_registry
from probefield.sim.factory import make_sim_robot


@pytest.fixture(scope="module")
def planned():
    sim = make_sim_robot("tiny-test", registry=shared_registry())
    kinematics = ArmKinematics()
    robot = PlannedRobot(sim, kinematics, CollisionWorld(kinematics))
    yield robot
    sim.close()
