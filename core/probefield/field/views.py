"""Rendering whole images of the field: depth, colour, property maps and their uncertainty.

Where the view's depth was measured (a keyframe), samples go around it; otherwise around
the surface the occupancy grid finds. Chunked, so any resolution fits in memory.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from torch import Tensor

from probefield.field.heads import to_units
from probefield.field.network import PropertyField
from probefield.field.occupancy import OccupancyGrid
from probefield.field.rays import pixel_rays
from probefield.field.renderer import render_depth, render_values, render_weights
from probefield.field.sampler import depth_guided


@dataclass
class RenderedView:
    """Per-pixel maps, numpy, shape (H, W[, C]); `valid` False where no surface was found.

    Normals and curvature come from the rendered depth via `field.geometry.surface_maps`.
    """

    depth: np.ndarray
    depth_variance: np.ndarray
    colour: np.ndarray
    valid: np.ndarray
    probabilities: dict[str, np.ndarray] = field(default_factory=dict)
    values: dict[str, np.ndarray] = field(default_factory=dict)
    uncertainty: dict[str, np.ndarray] = field(default_factory=dict)

    def labels(self, head: str) -> np.ndarray:
        """Most likely class index per pixel (-1 where invalid)."""
        return np.where(self.valid, self.probabilities[head].argmax(-1), -1)


@torch.no_grad()
def render_view(
    field_net: PropertyField, pose: np.ndarray | Tensor, width: int, height: int,
    intrinsics: tuple[float, float, float, float], *, depth: np.ndarray | Tensor | None = None,
    occupancy: OccupancyGrid | None = None, points_per_chunk: int = 131072,
) -> RenderedView:
    """Render a whole view; at most `points_per_chunk` points go through the network at once,
    which bounds memory whatever the resolution or samples per ray (the paper preset's 4x256
    network at 37 samples needs this to stay far below 2 GB)."""
    device = next(field_net.parameters()).device
    pose_t = torch.as_tensor(np.asarray(pose) if not isinstance(pose, Tensor) else pose,
                             dtype=torch.float32, device=device)
    v, u = torch.meshgrid(torch.arange(height, device=device),
                          torch.arange(width, device=device), indexing="ij")
    v, u = v.reshape(-1), u.reshape(-1)
    origins, dirs = pixel_rays(u.float(), v.float(), *intrinsics, pose_t)
    sampling = field_net.config.sampling
    guide = torch.full((u.numel(),), float("nan"), device=device)
    if depth is not None:
        measured = torch.as_tensor(np.asarray(depth), dtype=torch.float32, device=device)
        guide = torch.where(measured.reshape(-1) > 0, measured.reshape(-1), guide)
    if occupancy is not None:
        missing = torch.isnan(guide)
        if missing.any():
            guide[missing] = occupancy.first_hit(origins[missing], dirs[missing])
    if depth is None and occupancy is None:
        raise ValueError("render_view needs the view's depth or an occupancy grid")
    valid = ~torch.isnan(guide)
    out_depth = torch.zeros(u.numel(), device=device)
    out_var = torch.zeros(u.numel(), device=device)
    out_colour = torch.zeros(u.numel(), 3, device=device)
    props = {name: torch.zeros(u.numel(), spec.outputs, device=device)
             for name, spec in field_net.specs.items()}
    index = torch.nonzero(valid).squeeze(1)
    chunk = max(1, points_per_chunk // sampling.render_samples)
    for start in range(0, index.numel(), chunk):
        rows = index[start : start + chunk]
        t = depth_guided(guide[rows], sampling, stratified=0, surface=sampling.render_samples,
                         band=sampling.render_band, randomise=False)
        points = origins[rows, None] + dirs[rows, None] * t[..., None]
        out = field_net(points)
        weights = render_weights(t, out.density)
        out_depth[rows], out_var[rows] = render_depth(weights, t)
        out_colour[rows] = render_values(weights, out.colour)
        for name, values in out.properties.items():
            props[name][rows] = render_values(weights, values)
    view = RenderedView(
        depth=out_depth.reshape(height, width).cpu().numpy(),
        depth_variance=out_var.reshape(height, width).cpu().numpy(),
        colour=out_colour.reshape(height, width, 3).cpu().numpy(),
        valid=valid.reshape(height, width).cpu().numpy(),
    )
    for name, spec in field_net.specs.items():
        raw = props[name]
        if spec.kind == "categorical":
            view.probabilities[name] = torch.softmax(raw, -1).reshape(
                height, width, -1).cpu().numpy()
        else:
            values = to_units(spec, raw)
            view.values[name] = values.mean(-1).reshape(height, width).cpu().numpy()
            view.uncertainty[name] = values.std(-1).reshape(height, width).cpu().numpy()
    return view
