"""The overhead view the arm waits at between interactions: it looks straight down over the
table, and the arm's way from it to a tool pose on the table is short."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from probefield.experiment.run_config import ScanConfig
from probefield.experiment.scan import planning_models, scan_sequence
from probefield.motion.differential_ik import FRANKA_VELOCITY_LIMITS
from probefield.motion.scan_views import CAMERA, overhead_view
from probefield.scenes.loading import load_scene
from probefield_sdk import Pose

LIMITS = np.asarray(FRANKA_VELOCITY_LIMITS, float)


def _travel(kinematics, start: np.ndarray, point: np.ndarray) -> float:
    """Seconds at full joint speed (the slowest joint's) from `start` to the best of four
    tool rolls of a poke straight down at `point`, IK seeded at `start` as the planner's."""
    pose = Pose.approaching(point, np.array([0.0, 0.0, -1.0])).matrix
    rolls = []
    for angle in (0.0, np.pi / 2, -np.pi / 2, np.pi):
        c, s = np.cos(angle), np.sin(angle)
        roll = np.eye(4)
        roll[:2, :2] = [[c, -s], [s, c]]
        rolls.append(pose @ roll)
    q, ok = kinematics.solve_ik(np.stack(rolls), seeds=torch.as_tensor(start)[None].repeat(4, 1),
                                tool="poke_tip")
    q = q.double().numpy()[ok.numpy()]
    assert len(q), f"no IK solution for a poke at {point}"
    return float(np.min(np.max(np.abs(q - start) / LIMITS, axis=1)))


@pytest.mark.parametrize("scene_name", ["rigidity-mix", "gen:material:3"])
def test_the_overhead_view_looks_straight_down_over_the_table_centre(scene_name: str) -> None:
    scene = load_scene(scene_name).scene
    kinematics, world = planning_models(object(), scene)
    config = ScanConfig()
    _, overhead = scan_sequence(kinematics, world, scene, config, seed=0)
    assert overhead is not None
    camera = kinematics.link_transforms_numpy(overhead)[kinematics.frame_index[CAMERA], 0]
    centre = np.array([*scene.table.center, scene.table.height])
    np.testing.assert_allclose(camera[:3, 3], centre + [0, 0, config.overhead_height_m],
                               atol=0.005)
    assert camera[:3, 2] @ np.array([0.0, 0.0, -1.0]) > 0.999  # the optical axis points down
    assert not world.in_collision_batch(overhead[None], margin=0.02)[0]


def test_off_or_out_of_reach_there_is_no_overhead_view() -> None:
    scene = load_scene("rigidity-mix").scene
    kinematics, world = planning_models(object(), scene)
    ring, overhead = scan_sequence(kinematics, world, scene,
                                   ScanConfig(overhead_view=False), seed=0)
    assert overhead is None and len(ring) >= 3
    far = np.array([*scene.table.center, scene.table.height]) + [1.5, 0.0, 0.0]
    assert overhead_view(kinematics, world, far, 0.65) is None


def test_from_the_overhead_view_the_arm_reaches_pokes_on_the_table_in_about_half_the_time(
) -> None:
    """Each transfer between the waiting view and a target is timed by its slowest joint;
    from the ring's interaction view (base turned, elbow folded, looking in at a slant)
    the arm turns far round to stand a tool upright over the table, from overhead it
    barely does: on rigidity-mix 0.81 s against 0.46 s at full joint speed (the simulator
    moves at 0.4 of it on a quintic: 3.8 s against 2.1 s)."""
    scene = load_scene("rigidity-mix").scene
    kinematics, world = planning_models(object(), scene)
    ring, overhead = scan_sequence(kinematics, world, scene, ScanConfig(), seed=0)
    centre = np.array([*scene.table.center, scene.table.height + 0.05])
    points = [centre + [dx, dy, 0.0] for dx in (-0.1, 0.1) for dy in (-0.15, 0.0, 0.15)]
    from_ring = np.mean([_travel(kinematics, ring[0], p) for p in points])
    from_above = np.mean([_travel(kinematics, overhead, p) for p in points])
    assert from_above < 0.65 * from_ring, (from_above, from_ring)
