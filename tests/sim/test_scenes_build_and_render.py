"""Every built-in scene builds, renders, and its ground truth agrees with what was rendered.

Ground truth is what a mapped property is scored against, so a pixel of object k must carry
object k's class, the table the table's, and nothing else (robot, sky) any class at all.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest
from world_queries import owner_image

from probefield.camera.rgbd import RGBDFrame
from probefield.scenes.loading import builtin_scene_names, load_scene
from probefield.scenes.schema import CategoricalProperty, ContinuousProperty
from probefield.sim.cloth import _cache_key, cache_dir
from probefield.sim.ground_truth import IGNORE, object_class
from probefield.sim.scene_builder import OWNER_ROBOT, OWNER_TABLE, WRIST_CAMERA, build_world
from probefield.sim.sim_robot import SimRobot

G = 9.81
#: An object "visible" in a view covers at least this many pixels of it.
VISIBLE_PIXELS = 50
STICTION_SCENES = [
    name for name in builtin_scene_names()
    if any(isinstance(p, ContinuousProperty) and p.source == "stiction"
           for p in load_scene(name).scene.properties.values())
]


@dataclass
class Rendered:
    robot: SimRobot
    frames: dict[str, RGBDFrame]
    truth: dict[str, dict[str, np.ndarray]]


@pytest.fixture(scope="module")
def renders(build_robot) -> Callable[[str], Rendered]:
    """Per scene, built once: its wrist view and first default view, with ground truth."""
    cache: dict[str, Rendered] = {}

    def render(scene: str) -> Rendered:
        if scene not in cache:
            robot = build_robot(scene)
            frames = {
                WRIST_CAMERA: robot.capture(WRIST_CAMERA),
                "view0": robot.capture(robot.world.view_cameras[0]),
            }
            truth = {view: robot.ground_truth(frame) for view, frame in frames.items()}
            cache[scene] = Rendered(robot, frames, truth)
        return cache[scene]

    return render


@pytest.fixture(params=builtin_scene_names())
def rendered(request: pytest.FixtureRequest, renders: Callable[[str], Rendered]) -> Rendered:
    return renders(request.param)


def test_every_builtin_scene_has_a_default_view(rendered: Rendered) -> None:
    assert rendered.robot.world.view_cameras, "a scene needs views for `scenes render`"


@pytest.mark.parametrize("view", [WRIST_CAMERA, "view0"])
def test_views_render_rgb_and_mostly_valid_depth(rendered: Rendered, view: str) -> None:
    camera = rendered.robot.world.scene.camera
    frame = rendered.frames[view]
    assert frame.rgb.dtype == np.uint8
    assert frame.rgb.shape == (camera.height, camera.width, 3)
    assert frame.rgb.std() > 5, "an image with no contrast rendered nothing"
    assert frame.depth.dtype == np.float32
    assert frame.depth.shape == (camera.height, camera.width)
    assert np.all(np.isfinite(frame.depth)) and np.all(frame.depth >= 0)
    assert np.mean(frame.depth > 0) > 0.9
    np.testing.assert_allclose(frame.pose[3], [0, 0, 0, 1])
    np.testing.assert_allclose(frame.pose[:3, :3] @ frame.pose[:3, :3].T, np.eye(3), atol=1e-6)


@pytest.mark.parametrize("view", [WRIST_CAMERA, "view0"])
def test_ground_truth_images_match_the_frame_shape(rendered: Rendered, view: str) -> None:
    scene = rendered.robot.world.scene
    truth = rendered.truth[view]
    assert set(truth) == set(scene.properties)
    for name, image in truth.items():
        assert image.shape == rendered.frames[view].depth.shape, name


@pytest.mark.parametrize("view", [WRIST_CAMERA, "view0"])
def test_categorical_truth_follows_the_rendered_segmentation(
    rendered: Rendered, view: str
) -> None:
    world = rendered.robot.world
    owner = owner_image(world, rendered.frames[view])
    categorical = {n: p for n, p in world.scene.properties.items()
                   if isinstance(p, CategoricalProperty)}
    for name, prop in categorical.items():
        image = rendered.truth[view][name]
        assert image.dtype.kind == "i"
        for index, obj in enumerate(world.scene.objects):
            expected = prop.classes.index(object_class(prop, obj))
            assert np.all(image[owner == index] == expected), (name, obj.name)
        table = prop.classes.index(world.scene.table.material)
        assert np.all(image[owner == OWNER_TABLE] == table), name
        assert np.all(image[owner == OWNER_ROBOT] == IGNORE), name
        assert np.all(image[owner == -1] == IGNORE), name


@pytest.mark.parametrize("rendered", STICTION_SCENES, indirect=True)
@pytest.mark.parametrize("view", [WRIST_CAMERA, "view0"])
def test_stiction_truth_is_positive_on_movable_objects_only(rendered: Rendered, view: str) -> None:
    world = rendered.robot.world
    owner = owner_image(world, rendered.frames[view])
    image = rendered.truth[view]["stiction"]
    movable = np.isin(owner, [i for i, o in enumerate(world.scene.objects)
                              if not o.physics.fixed])
    assert np.all(np.isfinite(image[movable]))
    assert np.all(image[movable] > 0)
    assert np.all(np.isnan(image[~movable]))
    for index, obj in enumerate(world.scene.objects):
        mass = obj.physics.mass_kg + sum(p.mass_kg for p in obj.physics.point_masses)
        limit = obj.physics.friction * mass * G  # no push needs more than pure sliding
        assert np.max(image[owner == index], initial=0.0) <= 1.01 * limit, obj.name


def test_every_object_is_visible_in_a_default_view_and_in_its_truth(rendered: Rendered) -> None:
    world = rendered.robot.world
    owner = owner_image(world, rendered.frames["view0"])
    truth = rendered.truth["view0"]
    for index, obj in enumerate(world.scene.objects):
        pixels = owner == index
        assert pixels.sum() >= VISIBLE_PIXELS, f"{obj.name} hardly visible in view0"
        for name, prop in world.scene.properties.items():
            values = truth[name][pixels]
            if isinstance(prop, CategoricalProperty):
                assert prop.classes.index(object_class(prop, obj)) in values, (name, obj.name)
            elif not obj.physics.fixed:
                assert np.isfinite(values).any(), (name, obj.name)


# -- laundry: cloth settles once, then comes from the cache -----------------------------


def test_laundry_cloth_comes_from_the_cache_on_a_second_build(build_robot) -> None:
    first = build_robot("laundry-pile")  # settles the cloth when the cache is cold
    loaded = load_scene("laundry-pile")
    assert (cache_dir() / f"{_cache_key(loaded.scene)}.npz").exists()
    start = time.perf_counter()
    second = build_world(loaded)
    assert time.perf_counter() - start < 5.0
    for obj in second.objects:
        geom = second.model.geom(obj.geom_names[0]).id
        np.testing.assert_allclose(
            second.model.mesh_vert[second.model.mesh_vertadr[second.model.geom_dataid[geom]]],
            first.world.model.mesh_vert[
                first.world.model.mesh_vertadr[first.world.model.geom_dataid[geom]]
            ],
        )


def test_laundry_truth_shows_all_three_cloth_materials(build_robot) -> None:
    robot = build_robot("laundry-pile")
    prop = robot.world.scene.properties["material"]
    assert isinstance(prop, CategoricalProperty)
    frame = robot.capture(robot.world.view_cameras[0])
    classes = set(robot.ground_truth(frame)["material"].ravel().tolist())
    assert {prop.classes.index(m) for m in ("wool", "cotton", "synthetic")} <= classes


def test_cloth_lies_draped_on_the_table(build_robot) -> None:
    """Settled cloth rests on the table: above it, below where it was dropped, not flat."""
    world = build_robot("laundry-pile").world
    model, data = world.model, world.data
    for built, obj in zip(world.objects, world.scene.objects, strict=True):
        geom = model.geom(built.geom_names[0]).id
        mesh = model.geom_dataid[geom]
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        rotation = data.geom_xmat[geom].reshape(3, 3)
        z = (model.mesh_vert[start : start + count] @ rotation.T + data.geom_xpos[geom])[:, 2]
        assert z.min() > world.scene.table.height - 0.003, obj.name
        assert z.max() < obj.pose.position[2], obj.name
        assert np.ptp(z) > 2 * obj.shape.thickness, f"{obj.name} lies flat"


# -- the command line ---------------------------------------------------------------------


def test_scenes_render_writes_every_view(tmp_path: Path, run_cli) -> None:
    out = tmp_path / "render"
    result = run_cli("scenes", "render", "tiny-test", "--out", str(out))
    assert result.code == 0, result.stderr
    scene = load_scene("tiny-test").scene
    shape = (scene.camera.height, scene.camera.width)
    for view in [WRIST_CAMERA, "view0", "view1"]:
        depth = np.load(out / f"{view}_depth.npy")
        assert depth.shape == shape and depth.dtype == np.float32
        for png in ["rgb", "depth", *(f"gt_{p}" for p in scene.properties)]:
            image = cv2.imread(str(out / f"{view}_{png}.png"))
            assert image is not None and image.shape == (*shape, 3), (view, png)
        for prop in scene.properties:
            assert np.load(out / f"{view}_gt_{prop}.npy").shape == shape, (view, prop)


def test_scenes_render_refuses_an_unknown_scene(tmp_path: Path, run_cli) -> None:
    result = run_cli("scenes", "render", "no-such-scene", "--out", str(tmp_path / "x"))
    assert result.code == 2
    assert "no-such-scene" in result.stderr and "tiny-test" in result.stderr
    assert not (tmp_path / "x").exists()
