"""Cloth sheets: dropped and settled once with MuJoCo flex, then cached as static meshes.

Simulating cloth costs ~1000x a rigid step, and nothing in probefield moves cloth (modes
that touch laundry only look at it), so the settled shape is computed once per scene
content, stored in the user cache, and rebuilt as a rendered mesh in every later build.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from probefield.scenes.schema import Cloth, Scene, SceneObject
from probefield.sim.cloth_layers import ClothSheet, refine, refinement_factor, stack
from probefield.sim.object_bodies import euler_quat
from probefield.sim.textures import add_material

log = logging.getLogger(__name__)

SETTLE_SECONDS = 1.5
SETTLE_TIMESTEP = 0.002
CACHE_VERSION = 1


def cloth_objects(scene: Scene) -> list[SceneObject]:
    return [o for o in scene.objects if isinstance(o.shape, Cloth)]


def cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "probefield" / "cloth"


def _cache_key(scene: Scene) -> str:
    content = {
        "version": CACHE_VERSION,
        "mujoco": mujoco.__version__,
        "table": scene.table.model_dump(mode="json"),
        "cloths": [o.model_dump(mode="json", include={"name", "shape", "pose", "physics"})
                   for o in cloth_objects(scene)],
    }
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()[:20]


def _settle_xml(scene: Scene) -> str:
    table = scene.table
    parts = [
        "<mujoco>",
        f'<option timestep="{SETTLE_TIMESTEP}" integrator="implicitfast"/>',
        "<worldbody>",
        f'<geom type="box" size="{table.size[0] / 2} {table.size[1] / 2} 0.01" '
        f'pos="{table.center[0]} {table.center[1]} {table.height - 0.01}"/>',
    ]
    for obj in cloth_objects(scene):
        shape: Cloth = obj.shape  # type: ignore[assignment]
        nx, ny = shape.grid
        spacing = (shape.size[0] / (nx - 1), shape.size[1] / (ny - 1))
        quat = euler_quat(obj.pose.euler_deg)
        mass = obj.physics.mass_kg or 0.05
        parts.append(
            f'<flexcomp name="{obj.name}" type="grid" count="{nx} {ny} 1" '
            f'spacing="{spacing[0]} {spacing[1]} 0.01" '
            f'pos="{" ".join(map(str, obj.pose.position))}" '
            f'quat="{" ".join(map(str, quat))}" radius="{shape.thickness / 2}" dim="2" '
            f'mass="{mass}"><contact condim="3" solref="0.01 1" selfcollide="none" '
            f'friction="{obj.physics.friction}"/><edge equality="true" damping="0.002"/>'
            "</flexcomp>"
        )
    parts += ["</worldbody>", "</mujoco>"]
    return "\n".join(parts)


def settle_cloths(scene: Scene) -> dict[str, NDArray[np.float64]]:
    """Vertex positions (nx*ny, 3) of every cloth after settling, from cache when possible."""
    cloths = cloth_objects(scene)
    if not cloths:
        return {}
    path = cache_dir() / f"{_cache_key(scene)}.npz"
    if path.exists():
        with np.load(path) as cached:
            return {name: cached[name] for name in cached.files}
    model = mujoco.MjModel.from_xml_string(_settle_xml(scene))
    data = mujoco.MjData(model)
    for _ in range(int(SETTLE_SECONDS / SETTLE_TIMESTEP)):
        mujoco.mj_step(model, data)
    out = {}
    for index, obj in enumerate(cloths):
        start = model.flex_vertadr[index]
        out[obj.name] = data.flexvert_xpos[start : start + model.flex_vertnum[index]].copy()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **out)
    tmp.replace(path)
    log.info("settled %d cloth(s) for scene %s, cached in %s", len(cloths), scene.name, path)
    return out


def _grid_faces(nx: int, ny: int) -> NDArray[np.int64]:
    """Two triangles per grid cell, vertex index = ix * ny + iy (MuJoCo's grid order)."""
    ix, iy = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
    a = (ix * ny + iy).ravel()
    b, c, d = a + ny, a + 1, a + ny + 1
    return np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, c], -1)])


def _vertex_normals(vertices: NDArray, faces: NDArray) -> NDArray:
    normals = np.zeros_like(vertices)
    tri = vertices[faces]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    for k in range(3):
        np.add.at(normals, faces[:, k], face_n)
    normals[normals[:, 2] < 0] *= -1  # a draped sheet faces up
    return normals / np.maximum(np.linalg.norm(normals, axis=-1, keepdims=True), 1e-12)


def stacked_cloths(scene: Scene, settled: dict[str, NDArray]) -> dict[str, NDArray]:
    """The settled sheets refined and stacked (`cloth_layers.stack`): grids (nx, ny, 3)."""
    sheets = []
    for obj in cloth_objects(scene):
        shape: Cloth = obj.shape  # type: ignore[assignment]
        grid = settled[obj.name].reshape(shape.grid[0], shape.grid[1], 3)
        factor = refinement_factor(shape.size, shape.grid)
        sheets.append(ClothSheet(obj.name, refine(grid, factor), shape.thickness,
                                 obj.pose.position[2]))
    return stack(sheets, scene.table.height)


def add_cloth_meshes(
    spec: mujoco.MjSpec, scene: Scene, settled: dict[str, NDArray], seed: int = 0
) -> dict[str, list[str]]:
    """Static, non-colliding shell meshes of the settled cloths; returns geom names per object."""
    names: dict[str, list[str]] = {}
    stacked = stacked_cloths(scene, settled)
    for obj in cloth_objects(scene):
        shape: Cloth = obj.shape  # type: ignore[assignment]
        nx, ny = stacked[obj.name].shape[:2]
        top = stacked[obj.name].reshape(-1, 3)
        faces = _grid_faces(nx, ny)
        offset = _vertex_normals(top, faces) * shape.thickness
        vertices = np.concatenate([top + offset / 2, top - offset / 2])
        n = top.shape[0]
        shell = np.concatenate([faces, faces[:, ::-1] + n])
        ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        period = 2 * (obj.appearance.texture.scale if obj.appearance.texture else 0.05)
        uv = np.stack(
            [ix.ravel() * shape.size[0] / (nx - 1), iy.ravel() * shape.size[1] / (ny - 1)], -1
        ) / period
        mesh = spec.add_mesh(
            name=f"mesh_{obj.name}", uservert=vertices.ravel().tolist(),
            userface=shell.ravel().tolist(),
            usertexcoord=np.concatenate([uv, uv]).ravel().tolist(),
        )
        mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
        material = add_material(spec, obj.name, obj.appearance, seed=seed, uniform=False)
        geom = spec.worldbody.add_geom(
            name=f"{obj.name}_geom", type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"mesh_{obj.name}", material=material, contype=0, conaffinity=0,
        )
        names[obj.name] = [geom.name]
    return names
