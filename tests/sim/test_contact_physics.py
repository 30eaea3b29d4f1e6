"""Contact in the simulator measures what the scene declares: stiffness, stiction, rigidity.

The modes are only as good as the physics they are tested on, so these run each built-in
contact mode end to end (primitive, then converter) on objects whose truth the scene file
states, and check the arm's own safety behaviour on the way.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from world_queries import body_position, object_index, scene_object, top_centre

from probefield.sim.ground_truth import all_support_loads
from probefield.sim.quasi_static_push import LimitSurface
from probefield.sim.sim_robot import SimRobot
from probefield_sdk import GuardedMove, InteractionTarget, InvalidReading, MotionFailed, Pose
from probefield_sdk.mode_parts import ModeParts, build_mode

G = 9.81
DOWN = np.array([0.0, 0.0, -1.0])
TIP_RADIUS = 0.008
SOFT = [("tiny-test", "soft-box"), ("rigidity-mix", "sand-box-a"),
        ("rigidity-mix", "blue-cylinder-e"), ("rigidity-mix", "green-box-c")]
RIGID = [("tiny-test", "rigid-box"), ("rigidity-mix", "blue-box-b"),
         ("rigidity-mix", "sand-cylinder-d")]
CYLINDERS = ["cylinder-500g", "cylinder-1500g", "cylinder-100g"]


@pytest.fixture(scope="module")
def robots(build_robot):
    cache: dict[str, SimRobot] = {}

    def get(scene: str) -> SimRobot:
        if scene not in cache:
            cache[scene] = build_robot(scene)
        return cache[scene]

    return get


@pytest.fixture(scope="module")
def poke(registry) -> ModeParts:
    return build_mode(registry, "poke")


@pytest.fixture(scope="module")
def push(registry) -> ModeParts:
    return build_mode(registry, "push")


def press_top(robot: SimRobot, mode: ModeParts, name: str):
    target = InteractionTarget(top_centre(robot.world, name), [0.0, 0.0, 1.0])
    trace = mode.primitive.execute(robot, target, mode.sensor)
    return trace, mode.converter.convert(trace)


# -- poke -----------------------------------------------------------------------------------


@pytest.mark.parametrize(("scene", "name"), SOFT)
def test_a_poke_measures_a_soft_objects_declared_stiffness(robots, poke, scene, name) -> None:
    robot = robots(scene)
    _, label = press_top(robot, poke, name)
    declared = scene_object(robot.world, name).physics.stiffness_n_per_m
    assert label.detail["slope_n_per_m"] == pytest.approx(declared, rel=0.2)
    assert label.detail["class"] == "soft"


def _tiny_with_soft_box(mass_kg: float, stiffness: float):
    from probefield.scenes.loading import LoadedScene, load_scene

    loaded = load_scene("tiny-test")
    objects = [o.model_copy(update={"physics": o.physics.model_copy(update={
        "mass_kg": mass_kg, "density": None, "stiffness_n_per_m": stiffness,
        "fixed": False})})
        if o.name == "soft-box" else o for o in loaded.scene.objects]
    return LoadedScene(loaded.scene.model_copy(update={"objects": objects}), loaded.source)


@pytest.mark.parametrize("stiffness", [250.0, 530.0])
def test_a_light_free_sponge_does_not_sink_into_the_table_under_a_press(
        build_robot, poke, stiffness) -> None:
    """A free 30 g spring-topped box read 18 % soft while its base sank into the table
    (MuJoCo's contact softness scales with the body's mass)."""
    robot = build_robot(_tiny_with_soft_box(0.03, stiffness))
    _, label = press_top(robot, poke, "soft-box")
    assert label.detail["slope_n_per_m"] == pytest.approx(stiffness, rel=0.1)


@pytest.mark.parametrize(("scene", "name"), RIGID)
def test_a_poke_on_a_rigid_object_reads_rigid(robots, poke, scene, name) -> None:
    _, label = press_top(robots(scene), poke, name)
    assert label.detail["slope_n_per_m"] > 1000
    assert label.detail["class"] == "rigid"


def _tiny_with_rigid_sphere(radius: float):
    """tiny-test with its rigid box swapped for a fixed rigid ball (a generated rigidity
    scene's shape), standing on the table where the box stood."""
    from probefield.scenes.loading import LoadedScene, load_scene
    from probefield.scenes.schema import SceneObject

    loaded = load_scene("tiny-test")
    ball = SceneObject.model_validate({
        "name": "rigid-ball", "material": "plastic",
        "shape": {"kind": "sphere", "radius": radius},
        "pose": {"position": [0.50, 0.10, radius]},
        "appearance": {"color": "#d9c27a"}, "physics": {"mass_kg": 0.05, "fixed": True}})
    objects = [ball if o.name == "rigid-box" else o for o in loaded.scene.objects]
    return LoadedScene(loaded.scene.model_copy(update={"objects": objects}), loaded.source)


def test_a_poke_that_slides_off_a_rigid_ball_onto_its_side_is_no_reading(
        build_robot, registry, poke) -> None:
    """The map may see a small ball's side as a top: pressed there, the tip slides down it
    and the slope read is the arm's compliance (a 5 cm ball read 700 N/m, "soft", on a
    generated scene). Its top still reads rigid."""
    radius = 0.05
    robot = build_robot(_tiny_with_rigid_sphere(radius))
    centre = body_position(robot.world, "rigid-ball")
    top = InteractionTarget(centre + [0.0, 0.0, radius], [0.0, 0.0, 1.0])
    label = poke.converter.convert(poke.primitive.execute(robot, top, poke.sensor))
    assert label.detail["class"] == "rigid" and label.detail["reaction_lean_deg"] < 10
    side = np.array([np.sin(np.deg2rad(45.0)), 0.0, np.cos(np.deg2rad(45.0))])
    target = InteractionTarget(centre + radius * side, [0.0, 0.0, 1.0])  # the map's flat guess
    trace = poke.primitive.execute(robot, target, poke.sensor)
    with pytest.raises(InvalidReading, match="leaned"):
        poke.converter.convert(trace)
    kept = build_mode(registry, "poke", {"max_reaction_lean_deg": None}).converter.convert(trace)
    assert kept.detail["slope_n_per_m"] < 1000  # what the run would have labelled: soft


# -- guarded moves --------------------------------------------------------------------------


def test_a_guarded_press_stops_at_its_force_limit_pressing_up(robots) -> None:
    robot = robots("tiny-test")
    top = top_centre(robot.world, "rigid-box")
    robot.move_to(Pose.approaching(top + [0, 0, TIP_RADIUS + 0.02], DOWN), tool="poke_tip")
    limit = 10.0
    sim_start, wall_start = robot.data.time, time.perf_counter()
    motion = robot.guarded_move(GuardedMove(DOWN, 0.05, 0.01, limit, "poke_tip"))
    speed_up = (robot.data.time - sim_start) / (time.perf_counter() - wall_start)
    force = np.linalg.norm(motion.wrench[:, :3], axis=1)
    assert motion.stop_reason == "force_limit"
    assert limit <= force.max() <= limit + 1.5
    assert motion.wrench[-1, 2] > 0.9 * limit, "the box pushes the tool up: +z"
    assert motion.force_against(DOWN)[-1] == pytest.approx(force[-1], rel=0.05)
    # it stopped on the box, not somewhere below it
    assert motion.position[-1, 2] == pytest.approx(top[2] + TIP_RADIUS, abs=0.003)
    assert speed_up > 2, "physics should run faster than real time"


def test_a_guarded_move_in_free_space_stops_at_its_travel_limit(robots) -> None:
    robot = robots("tiny-test")
    robot.move_to(Pose.approaching([0.4, 0.0, 0.25], DOWN), tool="poke_tip")
    motion = robot.guarded_move(GuardedMove([1.0, 0, 0], 0.03, 0.02, 5.0, "poke_tip"))
    assert motion.stop_reason == "travel_limit"
    assert motion.travel([1.0, 0, 0])[-1] == pytest.approx(0.03, abs=0.002)
    assert np.abs(motion.wrench[:, :3]).max() < 0.2, "free motion reads only sensor noise"


def test_the_wrench_reads_zero_out_of_contact(robots) -> None:
    robot = robots("tiny-test")
    robot.move_to(Pose.approaching([0.45, 0.0, 0.2], DOWN), tool="poke_tip")
    readings = np.array([robot.read_wrench() for _ in range(200)])
    noise = robot.world.scene.robot.wrench_noise_n
    np.testing.assert_allclose(readings[:, :3].mean(axis=0), 0.0, atol=4 * noise / np.sqrt(200))
    assert readings[:, :3].std() == pytest.approx(noise, rel=0.2)


@pytest.mark.parametrize("into", ["rigid-box", "table"])
def test_a_transfer_into_an_obstacle_stops_with_a_collision(robots, into) -> None:
    robot = robots("tiny-test")
    above = Pose.approaching([0.5, 0.1, 0.15], DOWN)
    robot.move_to(above, tool="poke_tip")
    if into == "table":
        goal = Pose.approaching([0.35, 0.0, robot.world.scene.table.height - 0.03], DOWN)
    else:
        goal = Pose.approaching(top_centre(robot.world, into) - [0, 0, 0.03], DOWN)
    q = robot.solve_ik(goal, "poke_tip")
    assert q is not None
    with pytest.raises(MotionFailed) as failure:
        robot.move_joints(q)
    assert failure.value.reason == "collision"
    assert "poke_tip" in str(failure.value)
    # the arm holds where it stopped and can carry on
    assert np.linalg.norm(robot.read_wrench()[:3]) < 1.0
    robot.move_to(above, tool="poke_tip")
    np.testing.assert_allclose(robot.tool_pose("poke_tip").position, above.position, atol=0.005)


def test_a_joint_goal_outside_the_limits_is_refused(robots) -> None:
    robot = robots("tiny-test")
    goal = robot.world.arm.upper + 0.1
    with pytest.raises(MotionFailed) as failure:
        robot.move_joints(goal)
    assert failure.value.reason == "joint_limits"


# -- push -----------------------------------------------------------------------------------


def side_target(robot: SimRobot, name: str) -> InteractionTarget:
    """The -x side face at the object's centre height, facing -x."""
    centre = body_position(robot.world, name)
    obj = scene_object(robot.world, name)
    return InteractionTarget(centre - [obj.shape.radius, 0.0, 0.0], [-1.0, 0.0, 0.0])


@pytest.mark.parametrize("name", CYLINDERS)
def test_a_push_measures_stiction_mu_m_g(robots, push, name) -> None:
    robot = robots("push-cylinders")
    before = body_position(robot.world, name)
    trace = push.primitive.execute(robot, side_target(robot, name), push.sensor)
    label = push.converter.convert(trace)
    physics = scene_object(robot.world, name).physics
    assert label.value == pytest.approx(physics.friction * physics.mass_kg * G, rel=0.15)
    moved = body_position(robot.world, name) - before
    assert moved[0] > 0.002, "the pushed cylinder slid along the push"
    assert abs(moved[2]) < 1e-3, "and stayed upright on the table"


def test_a_push_moves_only_the_pushed_object(robots, push) -> None:
    robot = robots("push-cylinders")
    others = {n: body_position(robot.world, n) for n in CYLINDERS[1:]}
    push.primitive.execute(robot, side_target(robot, CYLINDERS[0]), push.sensor)
    for name, before in others.items():
        np.testing.assert_allclose(body_position(robot.world, name), before, atol=2e-4)


def test_pushes_along_a_weighted_box_follow_the_quasi_static_model(robots, push) -> None:
    """Pushed near its light end the box turns and needs less force than at its heavy end."""
    robot = robots("push-heavy-box")
    world = robot.world
    index = object_index(world, "weighted-box")
    measured, predicted = [], []
    for along in (-0.12, 0.11):  # the 5 kg point mass sits at +0.12
        centre = body_position(world, "weighted-box")
        point = centre + [-0.05, along, 0.0]
        loads = all_support_loads(world.model, world.data, world.geom_owner, world.table_geom,
                                  world.scene)[index]
        model = LimitSurface(loads.points, loads.loads, loads.friction)
        predicted.append(model.push_force(point[None, :2], np.array([[1.0, 0.0]]))[0])
        trace = push.primitive.execute(robot, InteractionTarget(point, [-1, 0, 0]), push.sensor)
        measured.append(push.converter.convert(trace).value)
    np.testing.assert_allclose(measured, predicted, rtol=0.15)
    assert measured[0] < 0.5 * measured[1]
