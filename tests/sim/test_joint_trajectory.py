"""Transfers follow the straight joint line the planner checked, timed like the real arm's."""

from __future__ import annotations

import numpy as np

from probefield.robot_model.franka_parameters import VELOCITY_LIMITS
from probefield.sim.arm_controller import (
    PANDA_ACCELERATION_LIMITS,
    joint_trajectory,
)
from probefield.sim.scene_builder import TIMESTEP

SCALE = 0.4


def test_a_transfer_stays_on_the_checked_line_within_the_scaled_limits():
    start = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    goal = start + [-1.02, -0.03, -1.71, 0.04, -0.93, 0.9, 0.67]  # a poke's move out
    q, dq, ddq = joint_trajectory(start, goal, np.array(VELOCITY_LIMITS), SCALE, TIMESTEP)
    np.testing.assert_allclose(q[0], start, atol=1e-9)
    np.testing.assert_allclose(q[-1], goal, atol=1e-9)
    np.testing.assert_allclose(dq[[0, -1]], 0.0, atol=1e-9)
    along = (q - start) @ (goal - start) / np.sum((goal - start) ** 2)
    np.testing.assert_allclose(q, start + np.outer(along, goal - start), atol=1e-9)
    assert np.all(np.diff(along) >= -1e-12)  # never back along the line
    assert np.all(np.abs(dq) <= np.array(VELOCITY_LIMITS) * SCALE + 1e-6)
    assert np.all(np.abs(ddq) <= np.array(PANDA_ACCELERATION_LIMITS) * SCALE + 1e-6)
    duration = (len(q) - 1) * TIMESTEP
    slowest = np.max(np.abs(goal - start) / (np.array(VELOCITY_LIMITS) * SCALE))
    # no faster than the velocity limit allows, and well short of a quintic's 1.875x of it
    assert slowest <= duration < 1.5 * slowest


def test_no_move_is_one_sample_where_the_arm_is():
    start = np.array([0.1, 0.2, 0.3, -1.0, 0.0, 1.0, 0.5])
    q, dq, ddq = joint_trajectory(start, start.copy(), np.array(VELOCITY_LIMITS), SCALE,
                                  TIMESTEP)
    assert q.shape == (1, 7) and not dq.any() and not ddq.any()
