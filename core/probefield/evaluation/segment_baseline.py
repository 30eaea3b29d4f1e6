"""The segment baseline scored as the paper scored it: its readings, not a field, as the map.

The paper's class-agnostic baselines segment the keyframe, take one reading per segment
and propagate it to the segment; that label image is what their mIoU measures (0.56 on the
laundry pile). Our `segment` strategy also feeds those labels to the field, whose map then
fills the cuts between segments and smooths across them, so it scores higher than the
paper's baseline did. Both are recorded: `miou` is the field's map like every strategy's,
`propagated_miou` is the paper's protocol. The table model's verdict (the same prior every
strategy's map gets) labels the table; what no reading reached stays unlabelled and counts
as wrong.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from probefield.camera.scan_view import ScanView
from probefield.evaluation.metrics import continuous_errors, miou
from probefield.evaluation.scoring import truth_for_head
from probefield.field.heads import HeadSpec
from probefield.maps.table_model import TableMasks
from probefield.scenes.schema import Scene
from probefield.selection.strategies import propagate
from probefield.selection.strategy_hooks import StrategyHooks

Pixel = tuple[int, int]


def readings_in_view(readings: Iterable[tuple[NDArray, Any]], view: ScanView, width: int
                     ) -> dict[Pixel, Any]:
    """{selection pixel of `view`: label value} of `readings`, (point, value) pairs.

    Each point is projected into the view's capture: a point chosen in this capture lands
    on the pixel it was chosen at (its ray), one read before a re-scan where it is now
    (nowhere if outside the image). No depth check: a young field's surface can sit a few
    centimetres off the measured one, and the reading still belongs to its pixel.
    """
    out: dict[Pixel, Any] = {}
    for point, value in readings:
        pixel = view.selection_pixel(point, width, visible=False)
        if pixel is not None:
            out[pixel] = value
    return out


def segment_images(view: ScanView, width: int) -> dict[str, NDArray]:
    """The images the segment strategy segments `view` by, as its choices see them
    (`ViewMaps.strategy_maps`), so its segments and bookkeeping stay the same."""
    return {"rgb": view.small(view.frame.rgb, width),
            "depth": view.small(view.frame.depth, width)}


def propagated_map(segments: NDArray[np.int32], readings: Mapping[Pixel, Any],
                   spec: HeadSpec, table: TableMasks | None = None,
                   table_class: int | None = None) -> NDArray:
    """The baseline's label image: each reading over its segment, the table model's
    table pixels the table class; -1 (categorical) or NaN (continuous) elsewhere."""
    values, fill = _typed(readings, spec)
    return _with_table(propagate(segments, values, fill), spec, table, table_class)


def _typed(readings: Mapping[Pixel, Any], spec: HeadSpec) -> tuple[dict[Pixel, Any], Any]:
    """The readings as the head's type, and the fill where no reading reached."""
    if spec.kind == "categorical":
        return {p: int(v) for p, v in readings.items()}, -1
    return {p: float(v) for p, v in readings.items()}, np.nan


def _with_table(labels: NDArray, spec: HeadSpec, table: TableMasks | None,
                table_class: int | None) -> NDArray:
    if spec.kind == "categorical" and table is not None and table_class is not None:
        h, w = labels.shape
        on_table = (table.table & ~table.off_table)[:h, :w]
        labels[on_table] = table_class
    return labels


def propagated_scores(strategy: StrategyHooks, view: ScanView,
                      readings: Iterable[tuple[NDArray, Any]], spec: HeadSpec,
                      scene: Scene, width: int, table: TableMasks | None = None,
                      table_class: int | None = None) -> dict[str, float]:
    """`propagated_miou` (or `propagated_l1`, `propagated_relative_error`) of the mode's
    `readings` ((point, value) pairs) spread by the strategy over `view` (its
    `propagated_map`); {} without ground truth or for a strategy that does not propagate."""
    if view.truth is None or not strategy.propagates:
        return {}
    truth = truth_for_head(scene, spec, view.truth, view.step(width))
    if truth is None:
        return {}
    values, fill = _typed(readings_in_view(readings, view, width), spec)
    spread = strategy.propagated_map(segment_images(view, width), values, fill)
    if spread is None:
        return {}
    labels = _with_table(spread, spec, table, table_class)
    if spec.kind == "categorical":
        return {"propagated_miou": miou(labels, truth)}
    errors = continuous_errors(np.nan_to_num(labels, nan=0.0), truth)
    return {f"propagated_{k}": v for k, v in errors.items()}
