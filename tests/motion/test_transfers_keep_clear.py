"""Transfers keep clear: a thin obstacle cannot be stepped over, a tool in contact leaves the
way it came in, and when there is no checked way the planner refuses instead of moving."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch
import trimesh

from probefield.motion.collision_world import CollisionWorld
from probefield.motion.kinematics import ArmKinematics
from probefield.motion.planner import (
    APPROACH_M,
    NO_CLEAR_PATH,
    RETRACT_M,
    PlanningFailed,
    plan_joint_path,
    plan_transfer,
)
from probefield.robot_model.franka_parameters import READY_Q
from probefield_sdk import Pose

DOWN = np.array([0.0, 0.0, -1.0])
READY = np.array(READY_Q)


@pytest.fixture(scope="module")
def kinematics() -> ArmKinematics:
    return ArmKinematics()


def tip(kinematics: ArmKinematics, q: np.ndarray) -> np.ndarray:
    return kinematics.link_transforms_numpy(q)[kinematics.frame_index["poke_tip"], 0]


def solve(kinematics: ArmKinematics, position, seed=READY) -> np.ndarray:
    torch.manual_seed(0)
    pose = Pose.approaching(np.asarray(position, float), DOWN).matrix
    q, ok = kinematics.solve_ik(pose[None], seeds=torch.as_tensor(seed), tool="poke_tip")
    assert bool(ok[0])
    return q[0].double().numpy()


def test_a_thin_sheet_between_two_coarse_steps_is_still_seen(kinematics) -> None:
    """The tip sweeps 30 cm sideways; a 2 mm sheet across its way falls between two of
    the 0.05 rad joint steps but not between two swept ones."""
    world = CollisionWorld(kinematics, table=None)
    a = solve(kinematics, [0.45, -0.15, 0.2])
    b = solve(kinematics, [0.45, 0.15, 0.2], seed=a)
    coarse = world.interpolate(a, b, 0.05)
    crossing = tip(kinematics, coarse[0])[1, 3], tip(kinematics, coarse[1])[1, 3]
    y = float(np.mean(crossing))  # halfway between the first two coarse waypoints
    sheet = trimesh.creation.box((0.04, 0.002, 0.01))  # a patch across the tip's way only
    sheet.apply_translation((*tip(kinematics, coarse[0])[:1, 3], y, 0.2))
    world.add_mesh("sheet", sheet)
    assert not world.in_collision_batch(coarse).any(), "the sheet must fall between steps"
    assert world.path_collides(a, b, margin=0.0)
    swept = world.swept(a, b, margin=0.0)
    step = np.linalg.norm(np.diff([tip(kinematics, q)[:3, 3] for q in swept], axis=0), axis=1)
    assert step.max() <= 0.004 + 1e-4  # never more than the rod's radius per step


def test_a_pressed_tool_backs_off_along_its_axis_before_it_travels(kinematics) -> None:
    world = CollisionWorld(kinematics)  # the table top is at z = 0
    pressed = solve(kinematics, [0.5, 0.0, 0.006])  # the tip sphere touches the table
    assert world.in_collision(pressed, margin=0.01)
    goal = Pose.approaching([0.35, 0.2, 0.25], DOWN)
    path = plan_transfer(kinematics, world, pressed, goal, "poke_tip")
    start = tip(kinematics, pressed)[:3, 3]
    retract = [tip(kinematics, q)[:3, 3] for q in path[:-1]]
    assert retract, "leaving a contact begins with the retract"
    # straight back up the tool axis (here: up), no sideways drag along the table
    sideways = np.abs(np.asarray(retract)[:, :2] - start[:2]).max()
    assert sideways < 0.003 and retract[0][2] > start[2]
    # the whole retract, not only up to where the model first calls the tool clear
    assert retract[-1][2] - start[2] == pytest.approx(RETRACT_M, abs=2e-3)


def test_a_tool_that_slid_down_beside_a_box_backs_off_the_whole_way(kinematics) -> None:
    """After a poke slid off a box's top edge the tip rests beside the box near the table.
    The model calls it clear a centimetre up, right beside the edge: a joint line from
    there to the pre-contact pose above cuts back through the box's corner (a 13-18 N knock
    in the simulator). The retract goes the whole way up the axis first."""
    world = CollisionWorld(kinematics)
    box = trimesh.creation.box((0.1, 0.08, 0.05))
    box.apply_translation((0.42, -0.18, 0.025))
    world.add_mesh("box", box)
    beside = solve(kinematics, [0.3625, -0.18, 0.008])  # tip sphere against table and face
    pre = Pose.approaching([0.35, -0.18, 0.06], DOWN)  # 1.25 cm off the way straight up
    path = plan_transfer(kinematics, world, beside, pre, "poke_tip")
    heights = [tip(kinematics, q)[2, 3] for q in path]
    start = tip(kinematics, beside)[:3, 3]
    assert max(heights) - start[2] >= RETRACT_M - 2e-3
    up = next(k for k, z in enumerate(heights) if z - start[2] >= RETRACT_M - 2e-3)
    drift = [np.linalg.norm(tip(kinematics, q)[:2, 3] - start[:2]) for q in path[: up + 1]]
    assert max(drift) < 0.004, "straight up the axis, not sideways towards the corner"


def test_a_press_returns_to_its_pre_contact_pose_in_a_straight_line(kinematics) -> None:
    """The pose a press came down from lies on the way back up its axis: the tool goes
    there in a straight line and stops, instead of retracting `RETRACT_M` past it and
    coming back down (two more stops and half a second of every poke)."""
    world = CollisionWorld(kinematics)
    box = trimesh.creation.box((0.1, 0.08, 0.05))
    box.apply_translation((0.45, -0.18, 0.025))
    world.add_mesh("box", box)
    pressed = solve(kinematics, [0.45, -0.18, 0.056])  # the tip sphere pressed on the top
    assert world.in_collision(pressed, margin=0.01)
    pre = Pose.approaching([0.452, -0.18, 0.106], DOWN)  # 5 cm up, 2 mm the press slid
    path = plan_transfer(kinematics, world, pressed, pre, "poke_tip")
    positions = np.array([tip(kinematics, q)[:3, 3] for q in path])
    np.testing.assert_allclose(positions[-1], pre.position, atol=2e-3)
    assert positions[:, 2].max() <= pre.position[2] + 1e-3, "no overshoot past the goal"
    line = pre.position - tip(kinematics, pressed)[:3, 3]
    for p in positions:  # on the line from the press to the goal
        d = p - tip(kinematics, pressed)[:3, 3]
        assert np.linalg.norm(d - (d @ line) / (line @ line) * line) < 1e-3


def test_a_goal_close_to_a_surface_is_approached_along_the_tool_axis(kinematics) -> None:
    """A reading pose a centimetre over a box, next to a taller box: the transfer's last
    stretch comes straight down the tool axis from `APPROACH_M` up, and everything before
    it keeps the full margin with the tool links too."""
    world = CollisionWorld(kinematics)
    low = trimesh.creation.box((0.1, 0.1, 0.05))
    low.apply_translation((0.5, 0.0, 0.025))
    tall = trimesh.creation.box((0.06, 0.1, 0.12))
    tall.apply_translation((0.5, 0.09, 0.06))
    world.add_mesh("boxes", trimesh.util.concatenate([low, tall]))
    goal = Pose.approaching([0.5, -0.01, 0.062], DOWN)
    path = plan_transfer(kinematics, world, READY, goal, "poke_tip")
    tips = np.array([tip(kinematics, q)[:3, 3] for q in path])
    straight = [k for k in range(len(tips))
                if np.linalg.norm(tips[k, :2] - goal.position[:2]) < 0.003]
    first = straight[0]
    assert straight == list(range(first, len(tips)))
    assert tips[first, 2] - goal.position[2] == pytest.approx(APPROACH_M, abs=3e-3)
    chain = [READY, *path[: first + 1]]
    assert not any(world.path_collides(a, b, margin=0.01, tool_margin=0.01)
                   for a, b in itertools.pairwise(chain))
    assert world.in_collision(path[-1], margin=0.01, tool_margin=0.01)  # the goal is close


def test_no_way_out_of_a_contact_is_a_refusal_not_a_blind_move(kinematics) -> None:
    """The tip pressed on the table inside a tall upturned cup: neither the retract nor the
    lift gets the tool clear, and dragging it sideways through the cup is not an option."""
    world = CollisionWorld(kinematics)
    pressed = solve(kinematics, [0.5, 0.0, 0.006])
    cup = trimesh.creation.box((0.06, 0.06, 0.1))
    cup.apply_translation((0.5, 0.0, 0.05))
    world.add_mesh("cup", cup)
    tools = {"poke_tip", "spectrometer", "thermometer", "wrist_camera"}
    assert world.in_collision(pressed) and not world.in_collision(pressed, allowed=tools)
    with pytest.raises(PlanningFailed) as refused:
        plan_joint_path(kinematics, world, pressed, READY)
    assert refused.value.reason == NO_CLEAR_PATH


def test_an_arm_link_in_contact_is_not_dragged_out(kinematics) -> None:
    world = CollisionWorld(kinematics)
    q = solve(kinematics, [0.5, 0.0, 0.25])
    elbow = kinematics.link_transforms_numpy(q)[kinematics.frame_index["link4"], 0][:3, 3]
    block = trimesh.creation.box((0.1, 0.1, 0.1))
    block.apply_translation(elbow)
    world.add_mesh("block", block)
    assert world.in_collision(q)
    with pytest.raises(PlanningFailed) as refused:  # whatever the goal
        plan_joint_path(kinematics, world, q, READY)
    assert refused.value.reason == NO_CLEAR_PATH


def test_the_retract_follows_the_tool_axis_when_it_is_not_vertical(kinematics) -> None:
    """A push leaves the tool beside an object, pointing sideways: it backs off sideways."""
    world = CollisionWorld(kinematics)
    side = np.array([0.0, 1.0, 0.0])
    torch.manual_seed(0)
    pose = Pose.approaching(np.array([0.5, 0.0, 0.15]), side).matrix
    q, ok = kinematics.solve_ik(pose[None], seeds=torch.as_tensor(READY), tool="poke_tip")
    assert bool(ok[0])
    q = q[0].double().numpy()
    wall = trimesh.creation.box((0.2, 0.02, 0.2))
    wall.apply_translation((0.5, 0.016, 0.1))  # the tip sphere touches its face
    world.add_mesh("object", wall)
    assert world.in_collision(q, margin=0.01)
    path = plan_transfer(kinematics, world, q, Pose.approaching([0.4, -0.2, 0.3], DOWN),
                         "poke_tip")
    first = tip(kinematics, path[0])[:3, 3] - tip(kinematics, q)[:3, 3]
    assert first[1] < 0 and abs(first[1]) > 3 * abs(first[2])  # away from the wall


def test_what_the_selections_check_admits_the_transfer_finds(kinematics) -> None:
    """The selection keeps a target only when its path check finds a way; the primitive's
    transfer to it must then find one too (a push on the cylinders had failed as
    `collision` after its target passed the check: IK restarts are random, and the two
    lifted to different configurations)."""
    from probefield.motion.transfer_check import TransferCheck

    world = CollisionWorld(kinematics)
    for y in (-0.18, 0.0, 0.18):
        cylinder = trimesh.creation.cylinder(radius=0.0375, height=0.1)
        cylinder.apply_translation((0.5, y, 0.05))
        world.add_mesh(f"cylinder{y}", cylinder)
    check = TransferCheck(kinematics, world).for_tool("push_tip")
    rng = np.random.default_rng(0)
    admitted = 0
    for i in range(60):
        axis = np.array([0.7, rng.uniform(-0.2, 0.2), -0.71])
        axis /= np.linalg.norm(axis)
        y = rng.choice([-0.18, 0.0, 0.18]) + rng.uniform(-0.02, 0.02)
        pose = Pose.approaching(np.array([0.4625, y, rng.uniform(0.03, 0.09)]) - 0.03 * axis,
                                axis)
        torch.manual_seed(i)
        q, ok = kinematics.solve_ik(pose.matrix[None], seeds=torch.as_tensor(READY),
                                    tool="push_tip")
        if not bool(ok[0]) or check.path_collides(READY, q[0].double().numpy()):
            continue
        admitted += 1
        torch.manual_seed(10_000 + i)  # the transfer runs later, with other random restarts
        plan_transfer(kinematics, world, READY, pose, "push_tip", goal_q=q[0].double().numpy())
    assert admitted >= 10


def test_beside_a_reading_only_the_reading_tool_comes_close(kinematics) -> None:
    """A spectrometer reads 5.5 cm over a box; the probe tip, 3.4 cm to its side, hangs
    7 mm over a taller rim there (a mug's beside a box's edge). The tools' 4 mm cap is
    the probe's for a press or a push alone: at a reading every link keeps the full
    centimetre, so the pose is refused, by the transfer and by the selection's check
    alike; without the rim it is taken. The same rim 7 mm under the tip of a press's
    pre-contact pose is within its cap."""
    from probefield.motion.transfer_check import TransferCheck

    down = Pose.approaching([0.5, 0.0, 0.05 + 0.055], DOWN)
    torch.manual_seed(0)
    q, ok = kinematics.solve_ik(down.matrix[None], seeds=torch.as_tensor(READY),
                                tool="spectrometer")
    assert bool(ok[0])
    goal = q[0].double().numpy()
    tip_at = tip(kinematics, goal)[:3, 3]
    assert np.linalg.norm(tip_at[:2] - down.position[:2]) > 0.03  # the tip is to the side
    world = CollisionWorld(kinematics)
    box = trimesh.creation.box((0.3, 0.3, 0.05))
    box.apply_translation((0.5, 0.0, 0.025))
    world.add_mesh("box", box)
    path = plan_transfer(kinematics, world, READY, down, "spectrometer", goal_q=goal)
    assert np.allclose(path[-1], goal)
    rim = trimesh.creation.box((0.02, 0.02, 0.02))
    rim.apply_translation((*tip_at[:2], tip_at[2] - 0.008 - 0.007 - 0.01))  # 7 mm under it
    world.add_mesh("rim", rim)
    assert not world.in_collision(goal, margin=0.01)  # every tool link capped: admitted
    with pytest.raises(PlanningFailed) as refused:
        plan_transfer(kinematics, world, READY, down, "spectrometer", goal_q=goal)
    assert refused.value.reason == "collision"
    assert TransferCheck(kinematics, world).for_tool("spectrometer").path_collides(READY, goal)
    assert not world.in_collision(goal, margin=0.01, measuring="poke_tip")
    assert not world.in_collision(goal, margin=0.01, measuring="push_tip")
    assert world.in_collision(goal, margin=0.01, measuring="thermometer")
