"""The entropy strategy's boundary suppression is chosen by the mode unless the run says."""

from __future__ import annotations

import pytest

from probefield.experiment.active_mode import entropy_options
from probefield.plugin_host import shared_registry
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
