"""A small push run end to end: pushes move the box, and the arm never knocks it on the
way to the next push (the field's mesh lags the moved box; the planner also keeps clear of
the capture taken right after each push)."""

from __future__ import annotations

import math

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
