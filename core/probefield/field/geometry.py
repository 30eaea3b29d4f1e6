"""Geometry exports of the field: a collision mesh, its colours, and per-pixel surface maps.

The planner needs a closed triangle mesh (FCL), a person needs to see what the map holds
(a coloured PLY), and every feasibility rule needs points, normals and curvature per pixel
of the interaction view (`SurfaceMaps`). All three come from here, so they share one
convention: metres, world frame, normals pointing out of the surface.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
import trimesh
from numpy.typing import NDArray
from skimage.measure import marching_cubes
from torch import Tensor, nn

from probefield.camera.rgbd import back_project
from probefield.field.occupancy import OCCUPIED_ALPHA
from probefield_sdk.geometry import SurfaceMaps, unit

log = logging.getLogger(__name__)

ArrayLike = NDArray[np.floating] | Tensor
MIN_COMPONENT_FRACTION = 0.001

# tab10-like categorical palette (RGB): distinct, and the same class keeps its colour.
PALETTE = np.array([
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
], dtype=np.uint8)
# a few stops of viridis: perceptually ordered, readable in grey and by the colour-blind.
_RAMP = np.array([
    (68, 1, 84), (72, 40, 120), (62, 74, 137), (49, 104, 142), (38, 130, 142),
    (31, 158, 137), (53, 183, 121), (109, 205, 89), (180, 222, 44), (253, 231, 37),
], dtype=float)


def _numpy(array: ArrayLike) -> NDArray[np.float64]:
    if isinstance(array, Tensor):
        array = array.detach().cpu().numpy()
    return np.asarray(array, dtype=np.float64)


def _device(field: nn.Module) -> torch.device:
    parameter = next(field.parameters(), None)
    return parameter.device if parameter is not None else torch.device("cpu")


def occupancy_level(voxel: float) -> float:
    """The density at which a voxel's alpha reaches OCCUPIED_ALPHA (as in `OccupancyGrid`)."""
    return -math.log(1.0 - OCCUPIED_ALPHA) / voxel


def _query(field: nn.Module, points: NDArray, chunk: int, properties: bool) -> list:
    device = _device(field)
    out = []
    for start in range(0, len(points), chunk):
        batch = torch.as_tensor(points[start : start + chunk], dtype=torch.float32, device=device)
        out.append(field(batch, properties=properties))
    return out


@torch.no_grad()
def extract_mesh(
    field: nn.Module, low: ArrayLike, high: ArrayLike, resolution: int = 128,
    level: float | None = None, chunk: int = 65536,
    min_component_fraction: float = MIN_COMPONENT_FRACTION,
    seen_free: Callable[[NDArray], NDArray] | None = None,
) -> trimesh.Trimesh:
    """A closed, outward-wound surface of the field's occupied space inside [low, high].

    Density is sampled at voxel centres (cubic voxels, `resolution` along the longest side)
    and the volume padded with one empty layer, so objects cut by the box close along its
    faces instead of leaving holes that FCL would see through. Components with fewer than
    `min_component_fraction` of all faces are floaters of the field and are dropped.
    `seen_free(centres) -> mask`: voxels known to be empty whatever the field says (what a
    fresh capture sees through), left out.
    """
    low_np, high_np = _numpy(low).reshape(3), _numpy(high).reshape(3)
    extent = high_np - low_np
    if np.any(extent <= 0):
        raise ValueError(f"extract_mesh needs low < high on every axis, got {low_np}, {high_np}")
    voxel = float(extent.max()) / resolution
    counts = np.maximum(1, np.round(extent / voxel).astype(int))
    axes = [low_np[i] + (np.arange(counts[i]) + 0.5) * voxel for i in range(3)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    density = torch.cat([o.density for o in _query(field, centres, chunk, False)]).cpu().numpy()
    if seen_free is not None:
        density = np.where(seen_free(centres), 0.0, density)
    volume = np.pad(density.reshape(*counts), 1, constant_values=0.0)
    if level is None:
        level = occupancy_level(voxel)
        if volume.max() <= level and volume.max() > 0:
            # a young field has not reached the occupancy density yet: take its half maximum
            log.info("mesh level %.3g above the field's maximum %.3g; using half of it",
                     level, volume.max())
            level = 0.5 * float(volume.max())
    level = float(level)
    if not volume.max() > level:
        raise ValueError(f"no occupied space in the box: max density {volume.max():.3g} is "
                         f"below the surface level {level:.3g}")
    verts, faces, _, _ = marching_cubes(volume, level, spacing=(voxel,) * 3,
                                        allow_degenerate=False)
    verts = verts + low_np + (0.5 - 1.0) * voxel  # undo the padding layer, back to centres
    mesh = trimesh.Trimesh(verts, faces, process=True)
    parts = mesh.split(only_watertight=False)
    if len(parts) > 1:
        keep = [p for p in parts if len(p.faces) >= min_component_fraction * len(mesh.faces)]
        mesh = trimesh.util.concatenate(keep or [max(parts, key=lambda p: len(p.faces))])
    mesh.fix_normals(multibody=True)
    return mesh


def ramp_colours(values: NDArray) -> NDArray[np.uint8]:
    """Viridis-like colours for values in [0, 1] (clipped)."""
    stops = np.linspace(0.0, 1.0, len(_RAMP))
    t = np.clip(values, 0.0, 1.0)
    rgb = np.stack([np.interp(t, stops, _RAMP[:, c]) for c in range(3)], axis=-1)
    return np.round(rgb).astype(np.uint8)


@torch.no_grad()
def colour_mesh(mesh: trimesh.Trimesh, field: nn.Module, head: str | None = None,
                chunk: int = 65536) -> trimesh.Trimesh:
    """A copy of `mesh` with per-vertex RGBA colours from the field.

    `head=None` uses the colour head (what the camera saw); a categorical head paints its
    most likely class from `PALETTE`; a continuous head paints its ensemble mean on a
    viridis ramp over the head's [minimum, maximum] (its outputs are normalised to 0..1).
    """
    specs = getattr(field, "specs", {})
    if head is not None and head not in specs:
        raise ValueError(f"unknown head {head!r}; the field has {sorted(specs)}")
    outputs = _query(field, np.asarray(mesh.vertices), chunk, head is not None)
    if head is None:
        colour = torch.cat([o.colour for o in outputs]).clamp(0, 1).cpu().numpy()
        rgb = np.round(colour * 255).astype(np.uint8)
    else:
        spec = specs[head]
        raw = torch.cat([o.properties[head] for o in outputs])
        if spec.kind == "categorical":
            rgb = PALETTE[raw.argmax(-1).cpu().numpy() % len(PALETTE)]
        else:
            # continuous heads output normalised values
            rgb = ramp_colours(raw.mean(-1).cpu().numpy())
    out = mesh.copy()
    alpha = np.full((len(rgb), 1), 255, dtype=np.uint8)
    out.visual = trimesh.visual.ColorVisuals(out, vertex_colors=np.hstack([rgb, alpha]))
    return out


def save_mesh_ply(mesh: trimesh.Trimesh, path: str | Path) -> Path:
    """Write a (binary) PLY, vertex colours included; parent folders are created."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mesh.export(path, file_type="ply")
    return path


def _shifted(a: NDArray, du: int, dv: int) -> NDArray:
    """a[v + dv, u + du], edge-padded so the result keeps the image shape."""
    pad = [(1, 1), (1, 1)] + [(0, 0)] * (a.ndim - 2)
    return np.pad(a, pad, mode="edge")[1 + dv : 1 + dv + a.shape[0],
                                       1 + du : 1 + du + a.shape[1]]


def _derivative(a: NDArray, ok_next: NDArray, ok_prev: NDArray, du: int, dv: int) -> NDArray:
    """Per-pixel derivative: central where both neighbours are usable, else one-sided.

    One-sided at a depth step keeps the normal of the surface the pixel is on, instead of
    mixing in the surface behind it.
    """
    nxt = np.where(ok_next[..., None], _shifted(a, du, dv), a)
    prv = np.where(ok_prev[..., None], _shifted(a, -du, -dv), a)
    steps = ok_next.astype(float) + ok_prev.astype(float)
    return (nxt - prv) / np.maximum(steps, 1.0)[..., None]


def surface_maps(
    depth: ArrayLike, pose: ArrayLike, intrinsics: tuple[float, float, float, float],
    table_height: float = 0.0, *, boundary_depth_jump: float = 0.02,
    boundary_normal_deg: float = 30.0,
) -> SurfaceMaps:
    """Points, normals, curvature and boundaries of a z-depth image (H, W, metres, 0 = none).

    `pose` is camera-to-world (OpenCV axes), pixel centres at u + 0.5 as in `rays.py`.
    Curvature is the mean curvature from the first and second fundamental forms of the
    point map, so it is in 1/m whatever the viewing distance or angle: 0 on a plane, 1/r on
    a sphere. A relative depth jump above `boundary_depth_jump` or a turn of the normal
    above `boundary_normal_deg` between neighbours marks a boundary.
    """
    d = _numpy(depth)
    if d.ndim != 2:
        raise ValueError(f"depth must be (H, W), got shape {d.shape}")
    d = np.where(np.isfinite(d) & (d > 0), d, 0.0)
    pose_np = _numpy(pose)
    points = back_project(d, pose_np, intrinsics)
    camera = pose_np[:3, 3].copy()

    hit = d > 0
    steps = ((1, 0), (-1, 0), (0, 1), (0, -1))
    jump = {}  # (du, dv) -> neighbour is a different surface (or nothing)
    for du, dv in steps:
        other = _shifted(d, du, dv)
        relative = np.abs(other - d) / np.maximum(d, 1e-9)
        jump[du, dv] = ~(other > 0) | (relative > boundary_depth_jump)
    border = np.zeros_like(hit)
    border[[0, -1], :] = border[:, [0, -1]] = True
    valid = hit & ~border
    for du in (-1, 0, 1):
        for dv in (-1, 0, 1):
            valid &= _shifted(hit, du, dv)

    pu = _derivative(points, ~jump[1, 0], ~jump[-1, 0], 1, 0)
    pv = _derivative(points, ~jump[0, 1], ~jump[0, -1], 0, 1)
    normals = unit(np.cross(pu, pv))
    flip = np.sum(normals * (camera - points), axis=-1) < 0
    normals = np.where(flip[..., None], -normals, normals)
    has_normal = np.any(normals != 0, axis=-1) & hit
    nu = _derivative(normals, _shifted(has_normal, 1, 0) & ~jump[1, 0],
                     _shifted(has_normal, -1, 0) & ~jump[-1, 0], 1, 0)
    nv = _derivative(normals, _shifted(has_normal, 0, 1) & ~jump[0, 1],
                     _shifted(has_normal, 0, -1) & ~jump[0, -1], 0, 1)
    e, f, g = (np.sum(a * b, axis=-1) for a, b in ((pu, pu), (pu, pv), (pv, pv)))
    ll, nn_ = -np.sum(pu * nu, axis=-1), -np.sum(pv * nv, axis=-1)
    mm = -0.5 * (np.sum(pu * nv, axis=-1) + np.sum(pv * nu, axis=-1))
    area = e * g - f * f
    mean = (e * nn_ - 2 * f * mm + g * ll) / (2 * np.where(area > 1e-20, area, np.inf))
    curvature = np.where(valid, np.abs(mean), 0.0)

    cos_limit = math.cos(math.radians(boundary_normal_deg))
    boundary = np.zeros_like(hit)
    for du, dv in steps:
        other = _shifted(normals, du, dv)
        turned = np.sum(other * normals, axis=-1) < cos_limit
        boundary |= jump[du, dv] | turned
    boundary &= hit
    return SurfaceMaps(depth=d, points=np.where(hit[..., None], points, 0.0),
                       normals=np.where(valid[..., None], normals, 0.0), curvature=curvature,
                       valid=valid, camera_position=camera, table_height=float(table_height),
                       boundary=boundary)

