"""The bench's speed figures: NoI@0.9 with its median (a run that never got there counts as
later than any), and the robot's time to mIoU 0.9, both as the issue's goals state them."""

from __future__ import annotations

from probefield.bench.grid import Cell
from probefield.bench.summary import markdown_table, table_rows


def _run(noi: int | None, seconds_per_interaction: float = 20.0) -> dict:
    curve = [{"interactions": i, "robot_s": 60.0 + seconds_per_interaction * i,
              "miou": 0.95 if noi is not None and i >= noi else 0.5} for i in range(11)]
    return {"status": "finished", "interactions": 10, "miou": curve[-1]["miou"],
            "curve": curve, "noi_0.9": {"rigidity": noi}, "heads": {"rigidity": {}}}


def _shown(run: dict, ious: list[float]) -> dict:
    shown = sum(1 for v in ious if v >= 0.5)
    run["first_label"] = {"rigidity": {"n": len(ious), "shown": shown, "iou": ious,
                                       "share": shown / len(ious)}}
    return run


def test_the_median_counts_a_run_that_never_got_there_as_the_slowest():
    results = {Cell("rigidity-mix", "entropy", 0, "poke"): _shown(_run(3), [0.8, 0.2]),
               Cell("rigidity-mix", "entropy", 1, "poke"): _shown(_run(7), [0.6]),
               Cell("rigidity-mix", "entropy", 2, "poke"): _run(None),
               Cell("rigidity-mix", "random", 0, "poke"): _run(4),
               Cell("rigidity-mix", "random", 1, "poke"): _run(None),
               Cell("rigidity-mix", "random", 2, "poke"): _run(None)}
    rows = {r["strategy"]: r for r in table_rows(results)}
    entropy, random = rows["entropy"], rows["random"]
    assert entropy["noi"] == 5.0 and entropy["noi_median"] == 7  # mean of the two reached
    assert entropy["robot_s_0.9"] == 60.0 + 20.0 * 7  # the median run's robot time
    assert random["noi_median"] is None and random["robot_s_0.9"] is None  # 2 of 3 never
    table = markdown_table([entropy, random])
    assert "| 5.0 (2/3), median 7 | 200 | 67% of 3 |" in table
    assert "| 4.0 (1/3) | - | - |" in table


def test_records_without_robot_time_leave_the_column_empty():
    old = _run(3)
    for point in old["curve"]:
        del point["robot_s"]
    row = table_rows({Cell("rigidity-mix", "entropy", 0, "poke"): old})[0]
    assert row["noi_median"] == 3 and row["robot_s_0.9"] is None
