"""IK reaches what FK reaches, and the collision world rejects what would hit the table, an
obstacle or the arm itself, while the ready pose and detours stay free."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import trimesh

from probefield.motion.collision_world import CollisionWorld, segment_distances
from probefield.motion.kinematics import ArmKinematics
from probefield.robot_model import urdf_path
from probefield.robot_model.franka_parameters import READY_Q

TOOL_DOWN = np.diag([1.0, -1.0, -1.0])  # tool +z pointing at the table, as at READY_Q


@pytest.fixture(scope="module")
def kinematics() -> ArmKinematics:
    return ArmKinematics()


@pytest.fixture(scope="module")
def world(kinematics: ArmKinematics) -> CollisionWorld:
    return CollisionWorld(kinematics)


def tool_down_at(x: float, y: float, z: float) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = TOOL_DOWN
    pose[:3, 3] = (x, y, z)
    return pose


def reach(kinematics: ArmKinematics, *poses: np.ndarray) -> np.ndarray:
    torch.manual_seed(3)
    q, ok = kinematics.solve_ik(np.stack(poses), seeds=torch.tensor(READY_Q))
    assert bool(ok.all()), "test poses must be reachable"
    return q.double().numpy()


# ------------------------------------------------------------------------- kinematics

def test_ik_reaches_random_reachable_targets_within_2mm_2deg(kinematics: ArmKinematics) -> None:
    torch.manual_seed(0)
    targets = kinematics.forward(kinematics.random_configurations(64))
    q, ok = kinematics.solve_ik(targets)
    assert ok.float().mean() >= 0.9
    reached = kinematics.link_transforms_numpy(q)[kinematics.frame_index["poke_tip"]][ok.numpy()]
    goal = targets.double().numpy()[ok.numpy()]
    assert np.linalg.norm(reached[:, :3, 3] - goal[:, :3, 3], axis=1).max() <= 0.002
    cos = (np.einsum("nij,nij->n", reached[:, :3, :3], goal[:, :3, :3]) - 1) / 2
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() <= 2.0


def test_ik_solutions_respect_joint_limits(kinematics: ArmKinematics) -> None:
    torch.manual_seed(1)
    targets = kinematics.forward(kinematics.random_configurations(32))
    q, _ = kinematics.solve_ik(targets)
    assert bool(((q >= kinematics.lower - 1e-6) & (q <= kinematics.upper + 1e-6)).all())


def test_ik_with_a_seed_stays_near_the_seed(kinematics: ArmKinematics) -> None:
    ready = torch.tensor(READY_Q)
    nearby = kinematics.forward(ready + 0.05)
    q, ok = kinematics.solve_ik(nearby, seeds=ready)
    assert bool(ok.all())
    assert float((q[0] - ready).abs().max()) < 0.3


def test_double_precision_kinematics_solve_ik_too() -> None:
    """The Franka backend plans its own transfers (`move_to`) in float64."""
    kinematics = ArmKinematics(dtype=torch.float64)
    ready = torch.tensor(READY_Q, dtype=torch.float64)
    target = kinematics.forward(ready + 0.05)
    q, ok = kinematics.solve_ik(target, seeds=ready)
    assert bool(ok.all()) and q.dtype == torch.float64
    reached = kinematics.forward(q[0])
    assert float((reached[..., :3, 3] - target[..., :3, 3]).norm()) < 2e-3


def test_ik_reports_failure_for_an_unreachable_target(kinematics: ArmKinematics) -> None:
    _, ok = kinematics.solve_ik(tool_down_at(2.0, 0.0, 0.3))
    assert not bool(ok.any())


def test_fk_poke_tip_at_ready_matches_mujoco(kinematics: ArmKinematics) -> None:
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_path(str(urdf_path()))
    data = mujoco.MjData(model)
    data.qpos[:] = READY_Q
    mujoco.mj_kinematics(model, data)
    pose = kinematics.forward(READY_Q, "poke_tip")[0].double().numpy()
    np.testing.assert_allclose(pose[:3, 3], data.body("poke_tip").xpos, atol=1e-5)
    np.testing.assert_allclose(pose[:3, :3], data.body("poke_tip").xmat.reshape(3, 3),
                               atol=1e-5)


def test_numpy_fk_matches_pytorch_kinematics(kinematics: ArmKinematics) -> None:
    torch.manual_seed(2)
    q = kinematics.random_configurations(50)
    np.testing.assert_allclose(kinematics.link_transforms_numpy(q),
                               kinematics.link_transforms(q).double().numpy(), atol=1e-5)


# ------------------------------------------------------------------------- collisions

def test_segment_distance_handles_crossing_parallel_and_point_segments() -> None:
    o = np.zeros(3)
    ex, ey = np.eye(3)[0], np.eye(3)[1]
    assert segment_distances(-ex, ex, -ey + 0.1 * np.eye(3)[2], ey + 0.1 * np.eye(3)[2]) == \
        pytest.approx(0.1)
    assert segment_distances(o, ex, ey, ey + ex) == pytest.approx(1.0)
    assert segment_distances(o, o, 2 * ex, 3 * ex) == pytest.approx(2.0)


def test_ready_pose_is_collision_free_above_the_table(world: CollisionWorld) -> None:
    assert not world.in_collision(READY_Q)
    assert not world.in_collision(READY_Q, margin=0.01)
    assert world.min_distance(READY_Q) > 0.01


def test_tool_5cm_below_the_table_top_collides(kinematics: ArmKinematics,
                                                world: CollisionWorld) -> None:
    (q,) = reach(kinematics, tool_down_at(0.5, 0.0, -0.05))
    assert world.in_collision(q)
    assert world.min_distance(q) == 0.0
    # 5 cm deep, the shorter spectrometer and thermometer are in the table too
    assert world.in_collision(q, allowed={"poke_tip"})


def test_allowed_poke_tip_may_touch_while_the_rest_of_the_tool_may_not(
    kinematics: ArmKinematics, world: CollisionWorld
) -> None:
    (q,) = reach(kinematics, tool_down_at(0.5, 0.0, -0.01))
    assert world.in_collision(q)
    assert not world.in_collision(q, allowed={"poke_tip"})


def test_self_collision_is_detected_without_any_obstacle(kinematics: ArmKinematics) -> None:
    bare = CollisionWorld(kinematics, table=None)
    torch.manual_seed(5)
    hits = bare.in_collision_batch(kinematics.random_configurations(200))
    assert not bare.in_collision(READY_Q)
    assert 0 < hits.sum() < 200  # some random poses fold the arm onto itself, most do not


def test_batched_check_agrees_with_single_checks(world: CollisionWorld) -> None:
    torch.manual_seed(4)
    q = world.kinematics.random_configurations(40).double().numpy()
    batch = world.in_collision_batch(q)
    assert batch.tolist() == [world.in_collision(row) for row in q]
    assert 0 < batch.sum() < len(q)


def test_path_through_a_box_collides_and_the_path_around_it_does_not(
    kinematics: ArmKinematics,
) -> None:
    world = CollisionWorld(kinematics)
    left, right, above = reach(kinematics, tool_down_at(0.5, -0.25, 0.12),
                               tool_down_at(0.5, 0.25, 0.12), tool_down_at(0.5, 0.0, 0.55))
    assert not world.path_collides(left, right)
    world.add_mesh("box", trimesh.creation.box(
        extents=(0.12, 0.12, 0.3), transform=trimesh.transformations.translation_matrix(
            (0.5, 0.0, 0.15))))
    assert world.path_collides(left, right)
    assert not world.path_collides(left, above)
    assert not world.path_collides(above, right)


def test_interpolation_bounds_the_joint_step(world: CollisionWorld) -> None:
    waypoints = world.interpolate(np.zeros(7), np.full(7, 0.33), max_step_rad=0.05)
    assert np.abs(np.diff(waypoints, axis=0)).max() <= 0.05 + 1e-12
    np.testing.assert_allclose(waypoints[-1], 0.33)
    assert math.isclose(waypoints[0, 0], 0.0)
