"""Per-pixel ground truth of every mapped property, derived from the scene's physics.

Categorical properties become class-index images in the scene property's class list
(-1 where there is no ground truth: background, the robot). Stiction becomes a value image:
the quasi-static force to start the object sliding when pushed at that surface point along
the inward horizontal normal (or, on a top face, away from the camera), computed from the
support loads the simulator itself produced, so it is what the push mode should measure.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from probefield.camera.rgbd import RGBDFrame, back_project
from probefield.scenes.schema import CategoricalProperty, ContinuousProperty, Scene, SceneObject
from probefield.sim.quasi_static_push import LimitSurface

IGNORE = -1


@dataclass
class SupportLoads:
    """Where an object rests on the table and how hard (N), from the simulator's contacts."""

    points: NDArray[np.float64]
    loads: NDArray[np.float64]
    friction: float

    @property
    def weight(self) -> float:
        return float(self.loads.sum())


def support_loads(
    model: mujoco.MjModel, data: mujoco.MjData, object_geoms: set[int], table_geom: int,
    friction: float,
) -> SupportLoads | None:
    points, loads = [], []
    force = np.zeros(6)
    for i in range(data.ncon):
        contact = data.contact[i]
        pair = {int(contact.geom1), int(contact.geom2)}
        if table_geom in pair and pair & object_geoms:
            mujoco.mj_contactForce(model, data, i, force)
            if force[0] > 1e-6:
                points.append(contact.pos.copy())
                loads.append(force[0])
    if not loads:
        return None
    return SupportLoads(np.array(points), np.array(loads), friction)


def point_map(frame: RGBDFrame, depth: NDArray | None = None) -> NDArray[np.float64]:
    """World points (H, W, 3) of every pixel of a frame (invalid depth gives the camera)."""
    k = frame.intrinsics
    return back_project(frame.depth if depth is None else depth, frame.pose,
                        (k.fx, k.fy, k.cx, k.cy))


def normal_map(points: NDArray, camera_position: NDArray) -> NDArray[np.float64]:
    """Outward normals from the point map by central differences, facing the camera."""
    dx = np.gradient(points, axis=1)
    dy = np.gradient(points, axis=0)
    n = np.cross(dx, dy)
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
    towards = camera_position - points
    flip = np.einsum("hwc,hwc->hw", n, towards) < 0
    return np.where(flip[..., None], -n, n)


def pixel_owners(segmentation: NDArray, geom_owner: NDArray) -> NDArray[np.int64]:
    """Per pixel: object index, -2 table, -3 robot, -1 nothing (background, helper geoms)."""
    return np.where(segmentation >= 0, geom_owner[np.maximum(segmentation, 0)], -1)


def categorical_image(
    prop: CategoricalProperty, owner: NDArray, objects: list[SceneObject], table_class: str,
) -> NDArray[np.int32]:
    """Class index per pixel from the pixel owners (see `pixel_owners`)."""
    per_object = np.array(
        [prop.classes.index(c) if c is not None else IGNORE
         for c in (object_class(prop, o) for o in objects)] + [IGNORE],
        dtype=np.int32,
    )
    image = np.where(owner >= 0, per_object[np.maximum(owner, 0)], IGNORE)
    return np.where(owner == -2, prop.classes.index(table_class), image).astype(np.int32)


def object_class(prop: CategoricalProperty, obj: SceneObject) -> str | None:
    if prop.source == "material":
        return obj.material
    if prop.source == "extra":
        value = obj.properties.get(prop.extra_name or "")
        return None if value is None else str(value)
    stiffness = obj.physics.stiffness_n_per_m
    object_classes = prop.classes[1:]
    if stiffness is None:
        return object_classes[-1]
    bin_index = int(np.searchsorted(prop.thresholds_n_per_m, stiffness, side="right"))
    return object_classes[bin_index]


def stiction_image(
    owner: NDArray, frame: RGBDFrame, clean_depth: NDArray, supports: dict[int, SupportLoads],
) -> NDArray[np.float64]:
    """Quasi-static push force (N) per object pixel; NaN elsewhere."""
    out = np.full(owner.shape, np.nan)
    points = point_map(frame, clean_depth)
    normals = normal_map(points, frame.pose[:3, 3])
    view = points - frame.pose[:3, 3]
    for index, loads in supports.items():
        mask = owner == index
        if not mask.any():
            continue
        inward = -normals[mask][:, :2]
        flat = np.linalg.norm(inward, axis=-1) < 0.3  # top face: push away from the camera
        inward[flat] = view[mask][flat][:, :2]
        surface = LimitSurface(loads.points, loads.loads, loads.friction)
        out[mask] = surface.push_force(points[mask][:, :2], inward)
    return out


def continuous_image(
    prop: ContinuousProperty, owner: NDArray, objects: list[SceneObject], frame: RGBDFrame,
    clean_depth: NDArray, supports: dict[int, SupportLoads],
) -> NDArray[np.float64]:
    if prop.source == "stiction":
        return stiction_image(owner, frame, clean_depth, supports)
    values = np.array(
        [float(o.properties.get(prop.extra_name or "", np.nan)) for o in objects] + [np.nan]
    )
    return np.where(owner >= 0, values[np.maximum(owner, 0)], np.nan)


def all_support_loads(
    model: mujoco.MjModel, data: mujoco.MjData, geom_owner: NDArray, table_geom: int,
    scene: Scene,
) -> dict[int, SupportLoads]:
    """Support loads of every object resting on the table (fixed objects have none)."""
    out = {}
    for index, obj in enumerate(scene.objects):
        geoms = {int(g) for g in np.flatnonzero(geom_owner == index)}
        loads = support_loads(model, data, geoms, table_geom, obj.physics.friction)
        if loads is not None:
            out[index] = loads
    return out


def ground_truth_images(
    scene: Scene, frame: RGBDFrame, geom_owner: NDArray, supports: dict[int, SupportLoads]
) -> dict[str, NDArray]:
    """Every property the scene maps, as an image aligned with `frame` (sim frames only)."""
    if frame.segmentation is None or frame.true_depth is None:
        raise ValueError("ground truth needs a simulated frame with segmentation and true depth")
    owner = pixel_owners(frame.segmentation, geom_owner)
    out: dict[str, NDArray] = {}
    for name, prop in scene.properties.items():
        if isinstance(prop, CategoricalProperty):
            out[name] = categorical_image(prop, owner, scene.objects, scene.table.material)
        else:
            image = continuous_image(prop, owner, scene.objects, frame, frame.true_depth,
                                     supports)
            if prop.source == "extra" and prop.extra_name in scene.table.properties:
                table_value = float(scene.table.properties[prop.extra_name])
                image = np.where(owner == -2, table_value, image)
            out[name] = image
    return out
