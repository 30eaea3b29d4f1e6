"""How the loop ranks candidates for a mode: suppression chosen by the mode, and the
coverage term counted against a boundary's entropy whatever the head's class count."""

from __future__ import annotations

import numpy as np
import pytest

from probefield.experiment.active_mode import entropy_options
from probefield.experiment.view_maps import two_way_tie
from probefield.plugin_host import shared_registry
from probefield.selection.table_prior import restrict_table_class
from probefield_sdk.mode_parts import build_mode


@pytest.mark.parametrize(("mode", "suppression"), [("spectro", "none"), ("poke", "erode"),
                                                    ("push", "erode")])
def test_a_mode_that_reads_cleanly_on_a_boundary_keeps_the_entropy_ridge(
        mode: str, suppression: str) -> None:
    parts = build_mode(shared_registry(), mode)
    assert entropy_options({}, parts) == {"suppression": suppression}


def test_the_run_configs_suppression_wins_over_the_modes() -> None:
    parts = build_mode(shared_registry(), "spectro")
    assert entropy_options({"suppression": "clip", "clip_fraction": 0.5}, parts) == {
        "suppression": "clip", "clip_fraction": 0.5}


@pytest.mark.parametrize("classes", [3, 9])
def test_two_way_tie_is_the_entropy_the_map_gives_a_boundary_off_the_table(classes: int
                                                                           ) -> None:
    p = np.zeros((1, 1, classes))
    p[..., 1:3] = 0.5
    _, entropy = restrict_table_class(p, np.array([[0.05]]), table_class=0)
    assert entropy[0, 0] == pytest.approx(two_way_tie(classes, has_table=True))
    assert two_way_tie(3, has_table=True) == pytest.approx(1.0)  # soft/rigid: a tie is 1
