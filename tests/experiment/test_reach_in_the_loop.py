"""`reach` in the real loop: each choice is told where the head was already read, so a
reading is not sent back to surface an earlier one settled, and, while the arm waits at the
interaction view, where the tool is (waiting overhead it is not: test_overhead_wait.py)."""

from __future__ import annotations

import json

import numpy as np
from small_runs import small_run

from probefield.selection.reach import ReachStrategy


def test_reach_knows_the_readings_so_far_and_where_the_tool_is(tmp_path, monkeypatch):
    seen: list[tuple[int, np.ndarray]] = []
    scores = ReachStrategy.scores

    def spying(self, view_maps):
        if not seen or seen[-1][0] != id(view_maps["entropy"]):
            seen.append((id(view_maps["entropy"]), np.asarray(view_maps["measured"]).copy()))
            assert np.shape(view_maps["tool_point"]) == (3,)
        return scores(self, view_maps)

    monkeypatch.setattr(ReachStrategy, "scores", spying)
    metrics, _ = small_run(tmp_path / "reach", strategy="reach", interactions=3,
                           **{"scan.overhead_view": False})
    # all three read: before 24e670c the third went to a soft block's far edge, drawn by
    # the depth holes round it, and slipped
    assert metrics["status"] == "finished" and metrics["successes"] == 3
    lines = (tmp_path / "reach" / "interactions.jsonl").read_text().splitlines()
    entries = [json.loads(line) for line in lines]
    counts = [len(measured) for _, measured in seen]
    assert counts[0] == 0 and counts[-1] == 2  # the third choice knows both readings
    assert np.allclose(seen[-1][1], [e["point"] for e in entries[:2]])
