"""The query rule: entropy, boundary suppression, picking, and the table prior."""

from __future__ import annotations

import numpy as np
import pytest

from probefield.maps.table_model import restrict_table_class
from probefield.maps.uncertainty import normalised_entropy
from probefield.selection.entropy_selector import (
    clip_high,
    gaussian_smooth,
    pick_best,
)


def test_entropy_is_zero_when_certain_and_one_when_uniform():
    p = np.array([[[1.0, 0.0, 0.0], [1 / 3, 1 / 3, 1 / 3], [0.5, 0.5, 0.0]]])
    e = normalised_entropy(p)
    assert e[0, 0] == pytest.approx(0.0, abs=1e-9)
    assert e[0, 1] == pytest.approx(1.0)
    assert e[0, 2] == pytest.approx(np.log(2) / np.log(3))


def test_clipping_zeroes_values_above_the_fraction_of_the_maximum():
    score = np.array([[1.0, 0.8, 0.6, 0.1]])
    np.testing.assert_allclose(clip_high(score, 0.7), [[0.0, 0.0, 0.6, 0.1]])


def test_gaussian_smoothing_prefers_broad_regions_over_thin_ridges():
    score = np.zeros((120, 160))
    score[:, 40] = 1.0  # a one-pixel boundary ridge
    score[50:90, 100:140] = 0.6  # a broad uncertain object
    smooth = gaussian_smooth(score)
    r, c = pick_best(smooth, np.ones_like(score, bool))
    assert 100 <= c < 140 and 50 <= r < 90


def test_pick_respects_the_mask_and_reports_nothing_left():
    score = np.arange(12.0).reshape(3, 4)
    allowed = np.ones((3, 4), bool)
    allowed[2, 3] = False
    assert pick_best(score, allowed) == (2, 2)
    assert pick_best(score, np.zeros((3, 4), bool)) is None


def test_ties_are_broken_at_random_not_at_the_first_pixel():
    picks = {pick_best(np.zeros((10, 10)), np.ones((10, 10), bool), np.random.default_rng(s))
             for s in range(20)}
    assert len(picks) > 5


def test_table_class_is_ruled_out_above_the_table_plane():
    p = np.array([[[0.9, 0.05, 0.05], [0.9, 0.05, 0.05]]])
    heights = np.array([[0.0, 0.05]])  # on the table, 5 cm above it
    probs, entropy = restrict_table_class(p, heights, table_class=0)
    np.testing.assert_allclose(probs[0, 0], p[0, 0])
    np.testing.assert_allclose(probs[0, 1], [0.0, 0.5, 0.5])
    assert entropy[0, 1] == pytest.approx(1.0)  # undecided between the two object classes
    assert entropy[0, 0] < 0.5


def test_the_papers_absolute_clip_differs_from_the_relative_one_on_a_sure_map():
    from probefield.selection.entropy_selector import clip_above

    sure = np.array([[0.5, 0.4, 0.2, 0.1]])  # nowhere above 0.7: the paper clips nothing
    np.testing.assert_allclose(clip_above(sure, 0.7), sure)
    np.testing.assert_allclose(clip_high(sure, 0.7), [[0.0, 0.0, 0.2, 0.1]])
    unsure = np.array([[1.0, 0.9, 0.75, 0.6]])
    np.testing.assert_allclose(clip_above(unsure, 0.7), [[0.0, 0.0, 0.0, 0.6]])


def test_the_papers_rules_are_strategies_of_their_own():
    from probefield.plugin_host import shared_registry
    from probefield.selection.strategies import known_strategies, make_strategy

    registry = shared_registry()
    assert {"paper-clip", "paper-gaussian"} <= set(known_strategies(registry))
    clip = make_strategy("paper-clip", registry)
    allowed = np.ones((1, 4), bool)
    # on a map unsure only at 0.75-1.0 the best unclipped pixel is the 0.6 one
    assert clip.choose({"entropy": np.array([[1.0, 0.9, 0.75, 0.6]])}, allowed,
                       np.random.default_rng(0)) == (0, 3)
    clip.for_mode(type("M", (), {"boundary_readings": True})())  # its rule, whatever the mode
    assert clip.suppression == "clip" and clip.clip == "absolute"
    assert make_strategy("paper-gaussian", registry).suppression == "gaussian"
    with pytest.raises(ValueError, match="relative"):
        make_strategy("entropy", registry, clip="sideways")
