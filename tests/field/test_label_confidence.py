"""A label's confidence decides how far it moves a trained map: a doubtful reading that
contradicts what the field knows about an object shifts it less than a sure one.

The field is trained the way the loop trains it on tiny-test: geometry from two views,
the table labelled at `training.table_confidence`, one confident measurement per box put
on every view that sees it (`label_placement.anchor`, as the loop places and replays
measurements). Then one contradicting measurement on the soft box, same seed, same steps,
once at low and once at high confidence.
"""

from __future__ import annotations

import copy
import threading

import numpy as np
import pytest
import torch
from tiny_views import capture_tiny_test, intrinsics

from probefield.camera.scan_view import ScanView, measured_point
from probefield.experiment.label_placement import anchor
from probefield.experiment.run_config import TrainingSchedule
from probefield.field.config import preset
from probefield.field.heads import HeadSpec
from probefield.field.trainer import FieldTrainer
from probefield.field.views import render_view

CLASSES = ("table", "soft", "rigid")
STEPS = 150


@pytest.fixture(scope="module")
def scene():
    return capture_tiny_test()


def centre(mask: np.ndarray) -> tuple[int, int]:
    vs, us = np.nonzero(mask)
    best = np.argmin((vs - vs.mean()) ** 2 + (us - us.mean()) ** 2)
    return int(us[best]), int(vs[best])


def trained(scene) -> tuple[FieldTrainer, list[ScanView]]:
    """A field trained on the scan and one confident reading per box."""
    frames, truth, owner = scene
    torch.manual_seed(0)
    trainer = FieldTrainer(preset("default", threads=2),
                           [HeadSpec("rigidity", "categorical", CLASSES)], seed=0, downsample=1)
    views = []
    for frame in frames:
        keyframe = trainer.add_frame(frame.rgb, frame.depth, frame.pose, intrinsics(frame),
                                     force_keyframe=True)
        views.append(ScanView(np.zeros(7), frame, keyframe.index))
    trainer.train(iterations=250)
    table = TrainingSchedule().table_confidence
    for view, own in zip(views, owner, strict=True):
        trainer.add_mask_label(view.keyframe, own == -2, "rigidity", 0, confidence=table)
    for index in (0, 1):
        u, v = centre(owner[0] == index)
        anchor(trainer, views, measured_point(frames[0], u, v), "rigidity",
               int(truth[0][v, u]), 1.0)
    trainer.train(iterations=250)
    return trainer, views


def clone(trainer: FieldTrainer) -> FieldTrainer:
    """The trainer as it stands, weights, optimiser, keyframes and random streams alike,
    so both confidences start from the same field (its lock and stop event are new)."""
    lock, stop = trainer.lock, trainer._stop
    trainer.lock, trainer._stop = None, None  # type: ignore[assignment]
    try:
        twin = copy.deepcopy(trainer)
    finally:
        trainer.lock, trainer._stop = lock, stop
    twin.lock, twin._stop = threading.RLock(), threading.Event()
    return twin


def belief(trainer: FieldTrainer, scene, index: int, cls: int) -> float:
    """Mean probability of class `cls` over box `index`'s pixels in the first view."""
    frames, _, owner = scene
    frame = frames[0]
    k = frame.intrinsics
    view = render_view(trainer.field, frame.pose, k.width, k.height, intrinsics(frame),
                       depth=frame.depth)
    pixels = (owner[0] == index) & view.valid
    return float(view.probabilities["rigidity"][..., cls][pixels].mean())


@pytest.fixture(scope="module")
def moved(scene) -> dict[float, tuple[float, float]]:
    """Per confidence of the contradicting label: the soft box's belief in its true
    class before and after."""
    frames, truth, owner = scene
    box = next(i for i in (0, 1) if CLASSES[int(np.bincount(truth[0][owner[0] == i])
                                                 .argmax())] == "soft")
    true_cls, wrong = CLASSES.index("soft"), CLASSES.index("rigid")
    u, v = centre(owner[0] == box)
    point = measured_point(frames[0], u + 3, v + 2)  # beside the first reading
    base, views = trained(scene)
    out = {}
    for confidence in (0.1, 1.0):
        trainer = clone(base)
        before = belief(trainer, scene, box, true_cls)
        assert anchor(trainer, views, point, "rigidity", wrong, confidence), "not placed"
        trainer.train(iterations=STEPS)
        out[confidence] = (before, belief(trainer, scene, box, true_cls))
    return out


def test_the_trained_field_starts_from_the_same_belief(moved):
    (low_before, _), (high_before, _) = moved[0.1], moved[1.0]
    assert low_before == pytest.approx(high_before, abs=1e-6)
    assert low_before > 0.8, "the field did not learn the box's class to begin with"


def test_a_doubtful_contradiction_moves_the_map_less_than_a_sure_one(moved):
    low = moved[0.1][0] - moved[0.1][1]
    high = moved[1.0][0] - moved[1.0][1]
    assert high > 0.15, f"a sure contradicting label hardly moved the map ({high:.3f})"
    assert low < 0.6 * high, f"low confidence moved it {low:.3f}, high {high:.3f}"
