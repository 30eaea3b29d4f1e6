"""A small push run end to end: pushes move the box, and the arm never knocks it on the
way to the next push (the field's mesh lags the moved box; the planner also keeps clear of
the capture taken right after each push)."""

from __future__ import annotations

import math

import pytest
from small_runs import small_run

from probefield.record.run_record import RunRecord


def test_pushes_measure_stiction_and_no_transfer_knocks_the_moved_box(tmp_path) -> None:
    metrics, _ = small_run(tmp_path / "run", scene="push-heavy-box", modes=["push"],
                           interactions=3)
    entries = RunRecord.open(tmp_path / "run").interactions()
    measured = [e for e in entries if e.success and e.label is not None]
    assert len(measured) >= 2, [(e.reason, e.message) for e in entries]
    assert all(math.isfinite(e.label.value) and e.label.value > 0 for e in measured)
    contacts = metrics["contacts"]
    assert contacts["over_5n"] == 0, contacts["events"]
    assert metrics["motions"]["unplanned"] == 0


@pytest.mark.slow
def test_a_push_on_the_cylinders_gets_back_to_the_view(tmp_path) -> None:
    """The bench's push-cylinders seed 0 stopped `stuck` after its first push: from the
    pre-contact pose, just clear of the cylinder, no transfer was found; leaving along the
    tool axis first (the mirror of the approach) finds one."""
    from probefield.experiment.session import RunSession

    metrics = RunSession.prepare(overrides={
        "scene": "push-cylinders", "modes": ["push"], "interactions": 2, "seed": 0,
        "threads": 2, "training.steps_per_second": 30.0}, out=tmp_path / "run").run()
    assert metrics["status"] == "finished", metrics.get("stuck")
