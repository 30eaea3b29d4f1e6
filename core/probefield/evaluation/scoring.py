"""Scoring a rendered view against the simulator's ground truth, per head."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from probefield.camera.scan_view import ScanView
from probefield.evaluation.metrics import (
    class_index_map,
    continuous_errors,
    false_confidence,
    miou,
    to_head_classes,
)
from probefield.field.heads import HeadSpec
from probefield.field.network import PropertyField
from probefield.maps.table_model import TableModel
from probefield.maps.view_maps import ViewMaps, render_view_maps
from probefield.robot.backend import SimulatorFacilities
from probefield.scenes.schema import CategoricalProperty, Scene


def truth_for_head(scene: Scene, spec: HeadSpec, truth: Mapping[str, NDArray], step: int
                   ) -> NDArray | None:
    """The head's ground truth at selection resolution, in the head's class indices."""
    if spec.name not in truth or spec.name not in scene.properties:
        return None
    image = np.asarray(truth[spec.name])[::step, ::step]
    prop = scene.properties[spec.name]
    if spec.kind == "categorical":
        if not isinstance(prop, CategoricalProperty):
            return None
        return to_head_classes(image, class_index_map(prop.classes, spec.classes))
    return image.astype(float)


#: Pixels (of the capture) around a reading within which the truth must not change for the
#: reading to count as away from a boundary.
BOUNDARY_PX = 6


def truth_at(scene: Scene, head: str, truth: Mapping[str, NDArray] | None, u: float, v: float
             ) -> tuple[str | float | None, bool | None]:
    """(what the simulator says is at capture pixel (u, v) for `head`, whether the truth is
    the same all around it within BOUNDARY_PX); (None, None) without ground truth. A
    categorical head's truth is its class name, a continuous one's its value."""
    if truth is None or head not in truth or head not in scene.properties:
        return None, None
    image = np.asarray(truth[head])
    row, col = round(v), round(u)
    if not (0 <= row < image.shape[0] and 0 <= col < image.shape[1]):
        return None, None
    r = BOUNDARY_PX
    patch = image[max(row - r, 0):row + r + 1, max(col - r, 0):col + r + 1]
    prop = scene.properties[head]
    if isinstance(prop, CategoricalProperty):
        index = int(image[row, col])
        name = prop.classes[index] if 0 <= index < len(prop.classes) else None
        return name, bool(np.all(patch == index))
    value = float(image[row, col])
    if not np.isfinite(value):
        return None, None
    return value, bool(np.all(np.isclose(patch, value, rtol=0.05)))


def score_view(maps: ViewMaps, scene: Scene, specs: Mapping[str, HeadSpec], width: int
               ) -> dict[str, dict[str, float]]:
    """{head: {miou, false_confidence} or {l1, relative_error}} for one view; {} without truth.

    Pixels the field did not render count as wrong (class -1 / NaN), so a map cannot score
    well by leaving hard pixels out.
    """
    if maps.view.truth is None:
        return {}
    step = maps.view.step(width)
    out: dict[str, dict[str, float]] = {}
    for name, spec in specs.items():
        truth = truth_for_head(scene, spec, maps.view.truth, step)
        if truth is None:
            continue
        head = maps.heads[name]
        if spec.kind == "categorical":
            out[name] = {"miou": miou(head.prediction, truth),
                         "false_confidence": false_confidence(head.prediction, head.confidence,
                                                              truth)}
        else:
            predicted = np.where(np.isfinite(head.prediction), head.prediction, 0.0)
            out[name] = continuous_errors(predicted, truth)
    return out


def mean_uncertainty(maps: ViewMaps, head: str, table_height_margin: float = 0.01) -> float:
    """Mean selection score over rendered pixels above the table (the map's doubt on objects)."""
    surface = maps.surface
    objects = surface.valid & (np.nan_to_num(surface.height, nan=-1.0) > table_height_margin)
    if not objects.any():
        return float("nan")
    return float(maps.heads[head].score[objects].mean())


def score_heldout(simulator: SimulatorFacilities, field_net: PropertyField, scene: Scene,
                  width: int,
                  table_classes: dict[str, int], table: TableModel | None = None,
                  refine_iterations: int = 0) -> dict[str, Any]:
    """Scores from the simulator's fixed cameras, views the field never trained on ({} when
    it has none), averaged over them."""
    cameras = simulator.evaluation_cameras()
    if not cameras:
        return {}
    scores: dict[str, list[float]] = {}
    for camera in cameras:
        frame = simulator.capture(camera)
        view = ScanView(np.zeros(7), frame, -1, simulator.ground_truth(frame))
        maps = render_view_maps(field_net, view, width, scene.table.height, table_classes,
                                table=table, refine_iterations=refine_iterations)
        for head, values in score_view(maps, scene, field_net.specs, width).items():
            for key, value in values.items():
                scores.setdefault(f"{head}.{key}", []).append(value)
    out: dict[str, Any] = {k: float(np.nanmean(v)) for k, v in scores.items()}
    out["views"] = len(cameras)
    return out
