"""Volume rendering: per-sample densities become weights, weights become pixel values.

Depth, colour and every property head are rendered with the same weights, so a label
given at a pixel constrains the same points the geometry puts at that pixel.
"""

from __future__ import annotations

import torch
from jaxtyping import Float
from torch import Tensor


def render_weights(
    t: Float[Tensor, "n s"], density: Float[Tensor, "n s"]
) -> Float[Tensor, "n s"]:
    delta = torch.diff(t, dim=-1)
    delta = torch.cat([delta, torch.full_like(delta[:, :1], 1e3)], dim=-1)
    alpha = 1.0 - torch.exp(-density * delta)
    transmittance = torch.cumprod(
        torch.cat([torch.ones_like(alpha[:, :1]), 1.0 - alpha + 1e-10], dim=-1), dim=-1
    )[:, :-1]
    return transmittance * alpha


def render_depth(
    weights: Float[Tensor, "n s"], t: Float[Tensor, "n s"]
) -> tuple[Float[Tensor, " n"], Float[Tensor, " n"]]:
    """Expected depth and its variance along each ray."""
    depth = (weights * t).sum(-1)
    variance = (weights * (t - depth[:, None]) ** 2).sum(-1)
    return depth, variance


def render_values(
    weights: Float[Tensor, "n s"], values: Float[Tensor, "n s c"]
) -> Float[Tensor, "n c"]:
    """Colour, class logits or head values, accumulated along each ray."""
    return (weights[..., None] * values).sum(-2)
