"""Does a class's first label show at once? The IoU, in the interaction view, between the
map's pixels of that class and the object the label was read on, one interaction later.

A run used to sit at its starting mIoU for several interactions with labels of both classes
already in; this measures that lag per label. "The object" is the connected region of the
label's true class around the read spot. Other objects that truly have the class are left
out of the comparison: the map is not yet expected to know them, and it is not wrong to.
`docs/metrics.md` defines it; `metrics.json` keeps each score under `first_label`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from probefield.camera.scan_view import visible_pixel
from probefield.evaluation.scoring import truth_for_head
from probefield.field.heads import HeadSpec
from probefield.maps.view_maps import ViewMaps
from probefield.scenes.schema import Scene

#: The IoU at or above which a first label counts as shown (the issue's bar).
SHOWN_IOU = 0.5


@dataclass(frozen=True)
class FirstLabel:
    """A class's first measured label: the interaction, the class (head index), the point."""

    index: int
    head: str
    value: int
    point: tuple[float, float, float]


def first_labels(entries: Iterable[Any], heads: Mapping[str, HeadSpec],
                 background: Mapping[str, int]) -> list[FirstLabel]:
    """Each categorical head's first successful label of each class but its background."""
    seen: set[tuple[str, int]] = set()
    out = []
    for entry in entries:
        spec = heads.get(entry.property)
        if not entry.success or entry.label is None or spec is None \
                or spec.kind != "categorical":
            continue
        value = int(entry.label.value)
        if value == background.get(spec.name) or (spec.name, value) in seen:
            continue
        seen.add((spec.name, value))
        point = entry.surface_point or entry.point
        out.append(FirstLabel(entry.index, spec.name, value, tuple(map(float, point))))
    return out


def object_iou(maps: ViewMaps, scene: Scene, spec: HeadSpec, width: int, label: FirstLabel
               ) -> float | None:
    """The label's object against the map's pixels of its class (None: the view has no
    truth, does not see the point, or the truth there is another class)."""
    view = maps.view
    if view.truth is None:
        return None
    step = view.step(width)
    truth = truth_for_head(scene, spec, view.truth, step)
    pixel = visible_pixel(np.asarray(label.point), view.frame)
    if truth is None or pixel is None:
        return None
    return region_iou(np.asarray(maps.heads[spec.name].prediction), truth,
                      int(pixel[1] // step), int(pixel[0] // step), label.value)


def region_iou(prediction: NDArray, truth: NDArray, row: int, col: int, value: int
               ) -> float | None:
    """IoU of `prediction == value` with the connected region of `truth == value` at
    (row, col), over that region and the pixels whose truth is another class (None: the
    truth at (row, col) is not `value`, or the pixel is outside)."""
    if not (0 <= row < truth.shape[0] and 0 <= col < truth.shape[1]):
        return None
    regions, _ = ndimage.label(truth == value)
    if regions[row, col] == 0:
        return None
    target = regions == regions[row, col]
    compared = target | ((truth >= 0) & (truth != value))
    shown = (prediction == value) & compared
    return float((shown & target).sum() / max((shown | target).sum(), 1))


def summary(scores: Iterable[float]) -> dict[str, Any]:
    """How many first labels were scored, how many showed, and the scores."""
    values = [float(s) for s in scores]
    shown = sum(1 for s in values if s >= SHOWN_IOU)
    return {"n": len(values), "shown": shown,
            "share": shown / len(values) if values else None, "iou": values}

