"""Differential IK follows the requested twist inside its bounds, interaction plans put the tool
at the pre-contact pose without ever returning a colliding path, and scan views look at the
table centre."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch
import trimesh

from probefield.motion.collision_world import CollisionWorld
from probefield.motion.differential_ik import DifferentialIK
from probefield.motion.kinematics import ArmKinematics
from probefield.motion.planner import PlanningFailed, plan_interaction
from probefield.motion.scan_views import scan_views
from probefield.robot_model.franka_parameters import READY_Q

TOOL_DOWN = np.diag([1.0, -1.0, -1.0])
READY = np.array(READY_Q)


@pytest.fixture(scope="module")
def kinematics() -> ArmKinematics:
    return ArmKinematics()


@pytest.fixture(scope="module")
def ik(kinematics: ArmKinematics) -> DifferentialIK:
    return DifferentialIK(kinematics, "poke_tip", dt=0.01)


def tool_pose(kinematics: ArmKinematics, q: np.ndarray, tool: str = "poke_tip") -> np.ndarray:
    return kinematics.link_transforms_numpy(q)[kinematics.frame_index[tool], 0]


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    cos = a @ b / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def within_bounds(ik: DifferentialIK, q: np.ndarray, dq: np.ndarray) -> bool:
    v = ik.velocity_limits * ik.dt + 1e-9
    inside = (q + dq >= ik.lower - 1e-9) & (q + dq <= ik.upper + 1e-9)
    return bool((np.abs(dq) <= v).all() and inside.all())


# ------------------------------------------------------------------------- differential IK

@pytest.mark.parametrize("twist", [(0.05, 0.0, 0.0), (0.0, 0.05, 0.0), (0.02, -0.03, -0.04)])
def test_step_moves_the_tool_along_the_twist(ik: DifferentialIK, kinematics: ArmKinematics,
                                             twist: tuple[float, float, float]) -> None:
    linear = np.array(twist)
    dq = ik.step(READY, np.concatenate([linear, np.zeros(3)]))
    moved = tool_pose(kinematics, READY + dq)[:3, 3] - tool_pose(kinematics, READY)[:3, 3]
    assert angle_deg(moved, linear) < 5.0
    assert np.linalg.norm(moved) == pytest.approx(np.linalg.norm(linear) * ik.dt, rel=0.1)
    assert within_bounds(ik, READY, dq)


def test_step_respects_velocity_bounds_for_a_fast_twist(ik: DifferentialIK) -> None:
    dq = ik.step(READY, np.array([5.0, 0.0, -5.0, 0.0, 0.0, 3.0]))
    assert within_bounds(ik, READY, dq)
    assert np.abs(dq).max() == pytest.approx(ik.velocity_limits.max() * ik.dt, rel=0.05)


def test_pushing_against_a_joint_limit_stops_at_the_limit(ik: DifferentialIK) -> None:
    q = READY.copy()
    q[3] = ik.upper[3] - 0.005  # elbow almost straight: stretching further pushes joint 4 up
    twist = np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0])
    for _ in range(20):
        dq = ik.step(q, twist)
        assert within_bounds(ik, q, dq)
        q = q + dq
    assert (q >= ik.lower - 1e-9).all() and (q <= ik.upper + 1e-9).all()


def test_the_qp_matrix_is_really_updated(ik: DifferentialIK) -> None:
    twist = np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
    other = READY + np.array([0.6, 0.3, -0.4, 0.3, 0.5, -0.3, 0.2])
    first, second = ik.step(READY, twist), ik.step(other, twist)
    assert not np.allclose(first, second, atol=1e-5)
    # Bounds inactive for this small step: the QP answer is the damped least-squares one of
    # the *new* Jacobian, which a solver still holding the old P would not give.
    jac = ik.jacobian(other)
    exact = np.linalg.solve(jac.T @ jac + ik.damping * np.eye(7), jac.T @ twist * ik.dt)
    np.testing.assert_allclose(second, exact, atol=1e-7)


def test_cartesian_path_tracks_a_straight_line(ik: DifferentialIK,
                                               kinematics: ArmKinematics) -> None:
    start = tool_pose(kinematics, READY)
    target = start.copy()
    target[:3, 3] += (0.0, 0.0, -0.08)
    path = ik.cartesian_path(READY, target, 40)
    positions = np.stack([tool_pose(kinematics, q)[:3, 3] for q in path])
    assert np.linalg.norm(positions[-1] - target[:3, 3]) < 0.002
    assert np.abs(positions[:, :2] - start[:2, 3]).max() < 0.002  # no sideways drift


# ------------------------------------------------------------------------- planner

def test_plan_over_a_table_reaches_the_pre_contact_pose(kinematics: ArmKinematics) -> None:
    world = CollisionWorld(kinematics)
    torch.manual_seed(0)
    plan = plan_interaction(kinematics, world, READY, np.array([0.5, 0.15, 0.05]),
                            np.array([0.0, 0.0, 1.0]), standoff_m=0.05, act_distance_m=0.02)
    reached = tool_pose(kinematics, plan.pre_contact_q)
    np.testing.assert_allclose(plan.transfer[0], READY)
    assert np.linalg.norm(reached[:3, 3] - (0.5, 0.15, 0.10)) < 0.002
    assert angle_deg(reached[:3, 2], np.array([0.0, 0.0, -1.0])) < 2.0
    assert plan.act_travel_m == pytest.approx(0.07)
    act_end = tool_pose(kinematics, plan.act[-1])[:3, 3]
    assert np.linalg.norm(act_end - (0.5, 0.15, 0.03)) < 0.003
    np.testing.assert_allclose(plan.retreat[-1], plan.pre_contact_q)
    assert not world.path_collides(plan.transfer[0], plan.transfer[-1])


def test_a_wall_forces_a_detour_that_is_collision_free(kinematics: ArmKinematics) -> None:
    world = CollisionWorld(kinematics)
    start_pose = np.eye(4)
    start_pose[:3, :3], start_pose[:3, 3] = TOOL_DOWN, (0.45, -0.3, 0.1)
    torch.manual_seed(1)
    q, ok = kinematics.solve_ik(start_pose[None], seeds=torch.tensor(READY_Q))
    assert bool(ok[0])
    q_start = q[0].double().numpy()
    wall = trimesh.creation.box((0.35, 0.05, 0.3))
    wall.apply_translation((0.45, 0.0, 0.15))
    world.add_mesh("wall", wall)
    assert not world.in_collision(q_start)
    try:
        plan = plan_interaction(kinematics, world, q_start, np.array([0.45, 0.3, 0.05]),
                                np.array([0.0, 0.0, 1.0]))
    except PlanningFailed as failure:
        assert failure.reason == "collision"
        return
    assert world.path_collides(q_start, plan.pre_contact_q), "the straight path must collide"
    assert plan.vias, "a detour needs via configurations"
    chain = [q_start, *plan.vias, plan.pre_contact_q]
    for a, b in itertools.pairwise(chain):
        assert not world.path_collides(a, b)
    assert not world.in_collision_batch(plan.transfer).any()


def test_unreachable_target_raises_no_ik(kinematics: ArmKinematics) -> None:
    world = CollisionWorld(kinematics)
    with pytest.raises(PlanningFailed) as failure:
        plan_interaction(kinematics, world, READY, np.array([2.0, 0.0, 0.1]),
                         np.array([0.0, 0.0, 1.0]))
    assert failure.value.reason == "no_ik"


# ------------------------------------------------------------------------- scan views

def test_scan_views_look_at_the_table_centre(kinematics: ArmKinematics) -> None:
    world = CollisionWorld(kinematics)
    centre = np.array([0.5, 0.0, 0.0])
    views = scan_views(kinematics, world, centre)
    assert len(views) >= 4
    for q in views:
        assert not world.in_collision(q)
        camera = tool_pose(kinematics, q, "wrist_camera")
        assert angle_deg(camera[:3, 2], centre - camera[:3, 3]) < 5.0
