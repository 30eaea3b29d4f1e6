"""`reach` in the real loop: each choice is told where the tool is and where the head was
already read, so a reading is not sent back to surface an earlier one settled."""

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
    metrics, _ = small_run(tmp_path / "reach", strategy="reach", interactions=3)
    assert metrics["status"] == "finished"
    lines = (tmp_path / "reach" / "interactions.jsonl").read_text().splitlines()
    entries = [json.loads(line) for line in lines]
    assert entries[0]["success"] and entries[1]["success"]
    counts = [len(measured) for _, measured in seen]
    # the third choice knows both readings (whether the third press itself then reads is
    # the world's: on tiny-test it slips off a soft block's edge, ideal models or not)
    assert counts[0] == 0 and counts[-1] == 2
    assert np.allclose(seen[-1][1], [e["point"] for e in entries[:2]])
