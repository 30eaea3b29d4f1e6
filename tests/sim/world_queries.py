"""Reading a built world the way the tests check it: who owns a pixel, where an object is."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from probefield.camera.rgbd import RGBDFrame
from probefield.scenes.schema import Box, Cylinder, SceneObject
from probefield.sim.ground_truth import pixel_owners
from probefield.sim.scene_builder import SimWorld


def owner_image(world: SimWorld, frame: RGBDFrame) -> NDArray[np.int64]:
    """Per pixel: object index, -2 table, -3 robot, -1 nothing (background or helper geom)."""
    assert frame.segmentation is not None
    return pixel_owners(frame.segmentation, world.geom_owner)


def object_index(world: SimWorld, name: str) -> int:
    return [o.name for o in world.scene.objects].index(name)


def scene_object(world: SimWorld, name: str) -> SceneObject:
    return world.scene.objects[object_index(world, name)]


def body_position(world: SimWorld, name: str) -> NDArray[np.float64]:
    """Where an object's body is now (objects settle, and pushes move them)."""
    return world.data.xpos[world.model.body(name).id].copy()


def height(obj: SceneObject) -> float:
    if isinstance(obj.shape, Box):
        return obj.shape.size[2]
    if isinstance(obj.shape, Cylinder):
        return obj.shape.height
    raise AssertionError(f"{obj.name}: not an upright box or cylinder")


def top_centre(world: SimWorld, name: str) -> NDArray[np.float64]:
    """Centre of an upright object's top face, from its current body position."""
    centre = body_position(world, name)
    obj = scene_object(world, name)
    return np.array([centre[0], centre[1], centre[2] + height(obj) / 2])


def reach_along_x(obj: SceneObject) -> float:
    """Distance from an upright object's axis to its side along world +x."""
    if isinstance(obj.shape, Cylinder):
        return obj.shape.radius
    assert isinstance(obj.shape, Box)
    half = np.array(obj.shape.size[:2]) / 2
    yaw = np.radians(obj.pose.euler_deg[2])
    cos, sin = abs(np.cos(yaw)), abs(np.sin(yaw))
    return float(min(half[0] / cos if cos > 1e-9 else np.inf,
                     half[1] / sin if sin > 1e-9 else np.inf))


def project(frame: RGBDFrame, point: NDArray) -> tuple[NDArray[np.float64], float]:
    """Pixel (u, v) (continuous, pixel centres at +0.5) and camera z of a world point."""
    world_from_camera = frame.pose
    camera = world_from_camera[:3, :3].T @ (np.asarray(point) - world_from_camera[:3, 3])
    k = frame.intrinsics
    uv = np.array([k.fx * camera[0] / camera[2] + k.cx, k.fy * camera[1] / camera[2] + k.cy])
    return uv, float(camera[2])
