"""Where a measurement goes in the field: on keyframe pixels, found by its 3D point.

A label is kept in the record as the 3D point it was measured at, not as a pixel, because
keyframes come and go (a scene-changing push keeps only the latest capture, a disturbance
re-scans, `--resume` starts from a new scan): each time, the labels are put back on
whichever keyframes then show their point unoccluded. The table is labelled from the table
model the same way on every new set of views.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Sequence

import numpy as np

from probefield.camera.scan_view import ScanView, visible_pixel
from probefield.experiment.active_mode import ActiveMode
from probefield.field.trainer import FieldTrainer
from probefield.maps.table_model import TableModel
from probefield.record.interaction import Interaction
from probefield.selection.selection_step import Selection

log = logging.getLogger(__name__)


def label_table(trainer: FieldTrainer, views: Sequence[ScanView], table: TableModel,
                modes: Iterable[ActiveMode], confidence: float) -> None:
    """The table model knows the table top: label it as each head's background, at a low
    weight (`training.table_confidence`) so it cannot outvote a measurement."""
    modes = list(modes)
    for view in views:
        mask = table.frame_masks(view.frame).table
        if not mask.any():
            continue
        for mode in modes:
            if mode.background is not None:
                try:
                    trainer.add_mask_label(view.keyframe, mask, mode.head.name,
                                           mode.background, confidence=confidence)
                except ValueError:  # only slivers of table, lost at training resolution
                    continue


def anchor(trainer: FieldTrainer, views: Sequence[ScanView], point: np.ndarray, head: str,
           target: float, confidence: float,
           skip: frozenset[int] | set[int] = frozenset()) -> list[int]:
    """Label `point` on every view (but `skip`) whose measured depth shows it; the
    keyframes labelled."""
    out = []
    for other in views:
        if other.keyframe in skip:
            continue
        pixel = visible_pixel(point, other.frame)
        if pixel is None:
            continue
        try:
            trainer.add_label(other.keyframe, *pixel, head, target, confidence)
            out.append(other.keyframe)
        except ValueError:
            continue
    return out


def place_measurement(trainer: FieldTrainer, views: Sequence[ScanView], mode: ActiveMode,
                      view: ScanView, selection: Selection, value: float, confidence: float,
                      width: int, all_views: bool) -> list[int]:
    """The measurement at its pixel, on the other views that see its point (`all_views`),
    and over the region the strategy spreads a reading to (the segment baseline: its
    segment); the keyframes labelled."""
    head = mode.head.name
    target = int(value) if mode.head.kind == "categorical" else value
    u, v = view.native_pixel(*selection.pixel, width)
    labelled = []
    try:
        trainer.add_label(view.keyframe, u, v, head, target, confidence)
        labelled.append(view.keyframe)
    except ValueError as exc:
        log.warning("label not placed on keyframe %d: %s", view.keyframe, exc)
    if all_views:
        labelled += anchor(trainer, views, selection.point, head, target, confidence,
                           skip={view.keyframe})
    region = mode.strategy.label_region(selection.pixel)
    if region is not None:
        step = view.step(width)
        mask = np.kron(region, np.ones((step, step), bool))
        h, w = view.frame.depth.shape
        full = np.zeros((h, w), bool)
        full[: mask.shape[0], : mask.shape[1]] = mask[:h, :w]
        try:
            trainer.add_mask_label(view.keyframe, full, head, target, confidence)
        except ValueError as exc:
            log.warning("region label not placed on keyframe %d: %s", view.keyframe, exc)
    return labelled


def replay_labels(trainer: FieldTrainer, views: Sequence[ScanView],
                  modes: Iterable[ActiveMode], entries: Iterable[Interaction]) -> None:
    """Put recorded measurements back on the current keyframes, by their 3D points."""
    by_mode = {m.id: m for m in modes}
    for entry in entries:
        mode = by_mode.get(entry.mode)
        if mode is None or not entry.success or entry.label is None:
            continue
        value = entry.label.value
        target = int(value) if mode.head.kind == "categorical" else float(value)
        anchor(trainer, views, entry.reading_point(), mode.head.name, target,
               float(entry.label.confidence))
