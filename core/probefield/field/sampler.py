"""Where along each ray the field is evaluated.

Training knows the measured depth, so it samples a few points in free space and most
around the surface (~3x fewer points than iMAP's uniform bins for the same accuracy).
Rendering a view without depth uses the surface the occupancy grid finds instead.
"""

from __future__ import annotations

import torch
from jaxtyping import Float
from torch import Tensor

from probefield.field.config import SamplingConfig


def depth_guided(
    depth: Float[Tensor, " n"], config: SamplingConfig, *, stratified: int | None = None,
    surface: int | None = None, band: float | None = None, randomise: bool = True,
    generator: torch.Generator | None = None,
) -> Float[Tensor, "n s"]:
    """Sorted sample depths: stratified in [near, far] plus uniform in depth +- band."""
    n = depth.shape[0]
    device = depth.device
    k_strat = config.stratified if stratified is None else stratified
    k_surf = config.surface if surface is None else surface
    band = config.surface_band if band is None else band
    parts = []
    if k_strat:
        edges = torch.linspace(config.near, config.far, k_strat + 1, device=device)
        jitter = (torch.rand(n, k_strat, device=device, generator=generator) if randomise
                  else torch.full((n, k_strat), 0.5, device=device))
        parts.append(edges[:-1] + (edges[1:] - edges[:-1]) * jitter)
    if k_surf:
        offsets = (torch.rand(n, k_surf, device=device, generator=generator) if randomise
                   else torch.linspace(0, 1, k_surf, device=device).expand(n, k_surf))
        parts.append(depth[:, None] + (offsets * 2 - 1) * band)
    t = torch.cat(parts, dim=-1).clamp_min(config.near)
    return torch.sort(t, dim=-1).values
