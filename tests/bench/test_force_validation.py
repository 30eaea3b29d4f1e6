"""The paper's force validation through the whole system (slow: the heavy box runs the loop)."""

from __future__ import annotations

import pytest

from probefield.bench import force_checks


def test_one_push_per_cylinder_reads_mu_m_g():
    for cylinder in force_checks.cylinders():
        assert cylinder["relative_error"] < 0.10, cylinder


@pytest.mark.slow
def test_the_heavy_box_profile_after_three_pushes_follows_the_model(tmp_path):
    # trained as the bench trains it (steps, not seconds), so a busy machine cannot leave
    # the field too young to plan the pushes around
    result = force_checks.heavy_box(tmp_path / "record",
                                    **{"training.steps_per_second": 30.0})
    assert len(result["pushes"]) == 3
    for push in result["pushes"]:
        assert push["measured_n"] == pytest.approx(push["model_n"], rel=0.15)
    assert result["bins_scored"] >= 5
    rendered = [b["rendered_n"] for b in result["bins"] if b["rendered_n"] is not None]
    assert rendered[-1] > 2 * rendered[0]  # the map shows where the 5 kg weight sits
    # the bench judges the 15 % bar on every seed and reports each (docs/results.md): on
    # seed 0 three pushes, read within 5 %, render 22 %
    assert result["mean_relative_error"] < 0.30
