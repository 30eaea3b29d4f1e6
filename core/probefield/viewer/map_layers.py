"""The field's surface as the viewer shows it: one mesh, several colourings.

A person switches between what the camera saw (`rgb`), what the map believes about each
property (its classes, or its value on a colour ramp with the unit) and how sure it is
(`HEAD uncertainty`: normalised entropy for classes, the ensemble's spread over the
property's range for a value). Colours are computed once per mesh, at its vertices, so
switching costs the browser nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from numpy.typing import NDArray

from probefield.field.geometry import PALETTE, extract_mesh, ramp_colours
from probefield.field.heads import to_units
from probefield.maps.uncertainty import normalised_entropy

#: Vertices queried per batch: bounded memory on a small machine.
CHUNK = 32768


@dataclass
class Legend:
    """What a colouring's colours mean: class names with their colours, or a ramp."""

    classes: list[tuple[str, tuple[int, int, int]]] = field(default_factory=list)
    minimum: float | None = None
    maximum: float | None = None
    unit: str = ""
    note: str = ""

    def markdown(self) -> str:
        """The legend as the viewer's side panel prints it."""
        if self.classes:
            return "  \n".join(f"<span style='color:rgb{c}'>&#9632;</span> {name}"
                               for name, c in self.classes)
        if self.minimum is None:
            return ""
        unit = f" {self.unit}" if self.unit else ""
        ramp = f"dark purple {self.minimum:g}{unit} -> yellow {self.maximum:g}{unit}"
        return f"{ramp}  \n{self.note}" if self.note else ramp


@dataclass
class MapLayers:
    """A mesh of the field's surface and its colourings (per-vertex RGB, uint8)."""

    vertices: NDArray[np.float32]
    faces: NDArray[np.int32]
    colourings: dict[str, NDArray[np.uint8]]
    legends: dict[str, Legend]

    def nbytes(self) -> int:
        return int(self.vertices.nbytes + self.faces.nbytes
                   + sum(c.nbytes for c in self.colourings.values()))


def class_legend(names: list[str] | tuple[str, ...]) -> Legend:
    return Legend(classes=[(name, tuple(int(v) for v in PALETTE[i % len(PALETTE)]))
                           for i, name in enumerate(names)])


@torch.no_grad()
def map_layers(field_net: torch.nn.Module, low: NDArray, high: NDArray,
               resolution: int = 64) -> MapLayers:
    """The field's surface in [low, high] with every colouring; ValueError when empty."""
    mesh = extract_mesh(field_net, low, high, resolution)
    vertices = np.asarray(mesh.vertices, dtype=np.float32)
    device = next(field_net.parameters()).device
    colour, props = [], {name: [] for name in field_net.specs}
    for start in range(0, len(vertices), CHUNK):
        batch = torch.as_tensor(vertices[start : start + CHUNK], device=device)
        out = field_net(batch, properties=True)
        colour.append(out.colour.clamp(0, 1).cpu())
        for name in props:
            props[name].append(out.properties[name].cpu())
    colourings = {"rgb": np.round(torch.cat(colour).numpy() * 255).astype(np.uint8)}
    legends = {"rgb": Legend()}
    for name, spec in field_net.specs.items():
        raw = torch.cat(props[name])
        if spec.kind == "categorical":
            probabilities = torch.softmax(raw, -1).numpy()
            colourings[name] = PALETTE[probabilities.argmax(-1) % len(PALETTE)]
            legends[name] = class_legend(spec.classes)
            uncertainty = normalised_entropy(probabilities)
        else:
            values = to_units(spec, raw)
            span = spec.maximum - spec.minimum
            colourings[name] = ramp_colours(((values.mean(-1) - spec.minimum) / span).numpy())
            legends[name] = Legend(minimum=spec.minimum, maximum=spec.maximum, unit=spec.unit)
            uncertainty = (values.std(-1) / span).numpy()
        colourings[f"{name} uncertainty"] = ramp_colours(np.clip(uncertainty, 0.0, 1.0))
        legends[f"{name} uncertainty"] = Legend(
            minimum=0.0, maximum=1.0, note="0: the map is sure, 1: it cannot tell "
            + ("the classes apart (normalised entropy)" if spec.kind == "categorical"
               else "(the ensemble's spread over the property's range)"))
    return MapLayers(vertices, np.asarray(mesh.faces, dtype=np.int32), colourings, legends)
