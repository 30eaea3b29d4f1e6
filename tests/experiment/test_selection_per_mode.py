"""How the loop ranks for a mode: the suppression the mode chooses, the coverage weight
over the run."""

from __future__ import annotations

import pytest

from probefield.experiment.active_mode import activate
from probefield.experiment.run_config import load_run_config
from probefield.maps.view_maps import scheduled_weight
from probefield.plugin_host import shared_registry
from probefield.scenes.loading import load_scene


class _Robot:
    capabilities = frozenset({"rgbd", "wrench", "spectrometer"})


def _strategy(mode: str, **options):
    config = load_run_config(scene="tiny-test", modes=[mode], strategy_options=options)
    active = activate(mode, config, shared_registry(), _Robot(), load_scene("tiny-test").scene)
    return active.strategy.strategy


@pytest.mark.parametrize("mode", ["spectro", "poke", "push"])
def test_a_built_in_mode_has_the_entropy_ridge_along_boundaries_eroded(mode: str) -> None:
    """None of them reads cleanly on a boundary: a poke or a push may straddle two objects,
    the spectrometer's 4 cm spot reads a mixture of both sides."""
    assert _strategy(mode).suppression == "erode"


def test_a_mode_that_reads_cleanly_on_a_boundary_keeps_the_entropy_ridge() -> None:
    from probefield.selection.strategies import EntropyStrategy

    point_reader = type("Manifest", (), {"boundary_readings": True})()
    strategy = EntropyStrategy()
    strategy.for_mode(point_reader)
    assert strategy.suppression == "none"


def test_the_run_configs_suppression_wins_over_the_modes() -> None:
    strategy = _strategy("spectro", suppression="clip", clip_fraction=0.5)
    assert (strategy.suppression, strategy.clip_fraction) == ("clip", 0.5)


def test_a_scheduled_coverage_weight_falls_from_the_first_interaction_to_the_last() -> None:
    assert scheduled_weight(0.5, None, 20, 30) == 0.5
    assert scheduled_weight(0.5, 0.2, 0, 30) == pytest.approx(0.5)
    assert scheduled_weight(0.5, 0.2, 29, 30) == pytest.approx(0.2)
    assert scheduled_weight(0.5, 0.2, 40, 30) == pytest.approx(0.2)  # resumed past the end
    assert 0.2 < scheduled_weight(0.5, 0.2, 10, 30) < 0.5


def test_a_push_on_an_end_face_leaves_the_long_side_round_the_corner_unmeasured() -> None:
    """A reading covers the surface it was taken on, not a face at right angles to it a
    centimetre away: the stiction of pushing a box lengthwise says nothing about pushing
    its side, so the side by that corner stays worth a push."""
    import numpy as np

    from probefield.maps.view_maps import coverage

    # two surface points 1 cm from an end-face push: one on that face, one round the corner
    points = np.array([[[0.48, -0.15, 0.05], [0.47, -0.145, 0.05]]])
    normals = np.array([[[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0]]])
    measured = np.array([[0.48, -0.155, 0.05]])
    measured_normal = np.array([[0.0, -1.0, 0.0]])
    by_distance = coverage(points, measured, 0.05)
    by_face = coverage(points, measured, 0.05, (measured_normal, normals, 45.0))
    assert by_distance[0, 1] < 0.1  # distance alone: the side counts as measured
    assert by_face[0, 0] == pytest.approx(by_distance[0, 0])  # the pushed face: as before
    assert by_face[0, 1] == pytest.approx(1.0)  # round the corner: not measured
    assert load_run_config(scene="tiny-test", modes=["push"]).selection.coverage_normal_deg == 45
