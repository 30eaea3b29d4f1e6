"""A selection step on the real kinematics and collision world picks a reachable target."""

from __future__ import annotations

import numpy as np
import pytest

from probefield.feasibility.mask import FeasibilityMask, QueryMask
from probefield.feasibility.rules import OffBoundaries, OffTablePlane
from probefield.motion.collision_world import CollisionWorld
from probefield.motion.kinematics import ArmKinematics
from probefield.selection.selection_step import select_target
from probefield.selection.strategies import EntropyStrategy
from probefield_sdk import Pose
from probefield_sdk.testing import box_on_table_view


def tops(maps):
    return maps.usable() & (maps.normals[..., 2] > 0.95)


@pytest.fixture(scope="module")
def arm():
    kinematics = ArmKinematics()
    return kinematics, CollisionWorld(kinematics)


def test_the_chosen_target_is_feasible_reachable_and_not_chosen_twice(arm):
    kinematics, world = arm
    # the synthetic box sits at the origin; move it in front of the robot
    maps = box_on_table_view(box_center=(0.5, 0.0, 0.05), eye=(0.75, -0.45, 0.45))
    rng = np.random.default_rng(0)
    entropy = rng.random(maps.shape)
    feasibility = FeasibilityMask([tops, OffTablePlane(), OffBoundaries()])
    query = QueryMask(maps.shape)
    q_now = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])

    def pre_contact(point, normal):
        return Pose.approaching(point + 0.05 * normal, -normal).matrix

    chosen = select_target(maps, {"entropy": entropy}, EntropyStrategy(), feasibility,
                           query, kinematics, world, q_now, pre_contact, tool="poke_tip")
    assert chosen is not None
    r, c = chosen.pixel
    mask, _ = feasibility.evaluate(maps)
    assert mask[r, c], "the chosen pixel must pass every feasibility rule"
    assert chosen.point[2] > 0.09  # on the box top
    reached = kinematics.forward(chosen.q[None], "poke_tip")[0]
    target = pre_contact(chosen.point, chosen.normal)
    assert np.linalg.norm(np.asarray(reached)[:3, 3] - target[:3, 3]) < 0.002
    assert not query.allowed[r, c], "a tried pixel is masked for later steps"
    again = select_target(maps, {"entropy": entropy}, EntropyStrategy(), feasibility,
                          query, kinematics, world, q_now, pre_contact, tool="poke_tip")
    assert again is not None and again.pixel != chosen.pixel


def test_several_views_pick_the_most_uncertain_one_and_record_it(arm):
    from probefield.selection.selection_step import select_from_views

    kinematics, world = arm
    maps = box_on_table_view(box_center=(0.5, 0.0, 0.05), eye=(0.75, -0.45, 0.45))
    calm = np.full(maps.shape, 0.1)
    unsure = np.full(maps.shape, 0.9)
    feasibility = FeasibilityMask([tops, OffTablePlane(), OffBoundaries()])
    q_now = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])

    def pre_contact(point, normal):
        return Pose.approaching(point + 0.05 * normal, -normal).matrix

    views = [(maps, {"entropy": calm}, QueryMask(maps.shape)),
             (maps, {"entropy": unsure}, QueryMask(maps.shape))]
    chosen = select_from_views(views, EntropyStrategy(suppression="none"), feasibility,
                               kinematics, world, q_now, pre_contact, tool="poke_tip")
    assert chosen is not None and chosen.view == 1 and chosen.score == pytest.approx(0.9)
