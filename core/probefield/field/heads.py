"""Property heads: what the field predicts for one physical property at a point.

A categorical head is one linear layer giving class logits (as in iLabel). A continuous
head is a small ensemble of linear value heads: their mean is the prediction and their
spread the uncertainty the selector needs, high where no label constrains them. Each member
also adds a fixed random "prior" read-out of the shared features (randomised prior
functions, Osband et al. 2018): training cancels it where labels are, and elsewhere it keeps
the members apart. Without it one label pulls every member's bias to the same value and the
ensemble agrees everywhere, so its spread no longer tells labelled from unlabelled surfaces
(measured: lower at the label than on another object in 2 of 4 seeds; with it, 9 of 9).
Continuous heads work in normalised units (0 = minimum, 1 = maximum of the label space), so the
optimiser sees the same scale whether a property is in newtons or degrees.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch
from jaxtyping import Float
from torch import Tensor, nn

ENSEMBLE = 4
#: The prior read-out's weight scale (times 1/sqrt(features)) and its fixed seed; the prior
#: is rebuilt from the seed, not saved, so older checkpoints still load.
PRIOR_SCALE = 2.0
PRIOR_SEED = 1234


@dataclass(frozen=True)
class HeadSpec:
    """One mapped property: its name, kind and size."""

    name: str
    kind: Literal["categorical", "continuous"]
    classes: tuple[str, ...] = ()
    unit: str = ""
    minimum: float = 0.0
    maximum: float = 1.0

    @property
    def outputs(self) -> int:
        return len(self.classes) if self.kind == "categorical" else ENSEMBLE

    def __post_init__(self) -> None:
        if self.kind == "categorical" and len(self.classes) < 2:
            raise ValueError(f"head {self.name!r}: a categorical head needs >= 2 classes")
        if self.kind == "continuous" and not self.minimum < self.maximum:
            raise ValueError(f"head {self.name!r}: minimum must be below maximum")


class PropertyHead(nn.Module):
    def __init__(self, spec: HeadSpec, features: int) -> None:
        super().__init__()
        self.spec = spec
        self.linear = nn.Linear(features, spec.outputs)
        if spec.kind == "continuous":
            # spread the ensemble's initial guesses around the middle of the range (the
            # prior keeps them apart; a wider spread is slower for L1 to pull to a label)
            with torch.no_grad():
                self.linear.bias.copy_(torch.linspace(0.4, 0.6, ENSEMBLE))
            gen = torch.Generator().manual_seed(PRIOR_SEED)
            self.register_buffer("prior", torch.randn(features, ENSEMBLE, generator=gen)
                                 * PRIOR_SCALE / features**0.5, persistent=False)
        else:
            self.prior = None

    def forward(self, hidden: Float[Tensor, "*batch features"]) -> Float[Tensor, "*batch out"]:
        out = self.linear(hidden)
        if self.prior is not None:
            out = out + hidden @ self.prior
        return out


def to_units(spec: HeadSpec, normalised: Tensor) -> Tensor:
    """Normalised continuous-head output -> the property's unit."""
    return spec.minimum + (spec.maximum - spec.minimum) * normalised


def to_normalised(spec: HeadSpec, value: Tensor) -> Tensor:
    return (value - spec.minimum) / (spec.maximum - spec.minimum)
