"""The scan's views follow on from each other, so the arm does not turn round between two."""

from __future__ import annotations

import itertools

import numpy as np

from probefield.experiment.run_config import ScanConfig
from probefield.experiment.scan import planning_models, scan_goals
from probefield.motion.scan_views import visiting_order
from probefield.scenes import load_scene


def test_the_scan_visits_one_side_of_the_ring_then_the_other():
    assert visiting_order(8) == [0, 1, 2, 3, 4, 7, 6, 5]
    assert visiting_order(1) == [0]


def test_no_step_of_the_scan_turns_a_joint_most_of_a_turn():
    """Straight round the ring, with the first roll that worked, tiny-test's scan turned the
    base 4.3 rad between two views on either side of the unreachable far side."""
    scene = load_scene("tiny-test").scene

    class NoModel:
        pass

    kinematics, world = planning_models(NoModel(), scene)
    goals = scan_goals(kinematics, world, scene, ScanConfig(), seed=0)
    steps = [np.abs(b - a).max() for a, b in itertools.pairwise(goals)]
    assert len(goals) >= 4 and max(steps) < 3.5
