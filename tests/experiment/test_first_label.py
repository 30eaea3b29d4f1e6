"""A class's first label should show on its object at once: the measure of it (issue 21).
The small run's check that it does, on tiny-test, is in `test_run_record.py` (its fixture
is made once per module)."""

from __future__ import annotations

import numpy as np
import pytest

from probefield.evaluation.first_label import region_iou

SOFT, RIGID, TABLE = 2, 1, 0


def _scene() -> np.ndarray:
    """Two soft objects apart and one rigid, on the table, 20 x 30 pixels."""
    truth = np.full((20, 30), TABLE)
    truth[2:8, 2:8] = SOFT  # the one labelled
    truth[2:8, 20:26] = SOFT  # another soft one, not labelled yet
    truth[12:18, 10:16] = RIGID
    return truth


def test_the_object_shown_in_full_and_nothing_else_scores_one():
    truth = _scene()
    prediction = np.full_like(truth, RIGID)
    prediction[2:8, 2:8] = SOFT
    assert region_iou(prediction, truth, 4, 4, SOFT) == pytest.approx(1.0)


def test_the_other_object_of_the_class_is_neither_owed_nor_wrong():
    truth = _scene()
    prediction = np.full_like(truth, RIGID)
    prediction[2:8, 2:8] = SOFT
    prediction[2:8, 20:26] = SOFT  # right, though no label was read there
    assert region_iou(prediction, truth, 4, 4, SOFT) == pytest.approx(1.0)


def test_a_label_not_yet_spread_and_one_spilled_onto_the_table_score_low():
    truth = _scene()
    dot = np.full_like(truth, RIGID)
    dot[4:6, 4:6] = SOFT  # only round the read spot: 4 of 36 pixels
    assert region_iou(dot, truth, 4, 4, SOFT) == pytest.approx(4 / 36)
    spilled = np.full_like(truth, SOFT)  # soft everywhere: the table and the rigid too
    other = int(((truth != SOFT) & (truth >= 0)).sum())
    assert region_iou(spilled, truth, 4, 4, SOFT) == pytest.approx(36 / (36 + other))


def test_a_spot_whose_truth_is_another_class_is_not_scored():
    truth = _scene()
    assert region_iou(np.zeros_like(truth), truth, 15, 12, SOFT) is None
    assert region_iou(np.zeros_like(truth), truth, 40, 4, SOFT) is None

