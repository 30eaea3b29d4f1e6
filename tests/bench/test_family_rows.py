"""A bench over generated scenes: one row per family, its mean with a 95 % interval over
scenes and seeds, readings scored against the truth, and the families' targets."""

from __future__ import annotations

import numpy as np
import pytest

from probefield.bench.grid import Cell
from probefield.bench.summary import markdown_table, table_rows, targets


def _metrics(final: float, at10: float, right: int = 9, of: int = 10) -> dict:
    curve = [{"interactions": i, "miou": at10 if i <= 10 else final} for i in range(31)]
    return {"status": "finished", "interactions": 30, "miou": final, "curve": curve,
            "noi_0.9": {"material": 12}, "heads": {"material": {}},
            "failures": {"collision": 1, "no_ik": 1},
            "readings": {"material": {"n": of, "accuracy": right / of, "interior_n": of,
                                      "interior_accuracy": right / of}}}


def test_generated_scenes_are_one_row_per_family_with_an_interval():
    results = {Cell(f"gen:material:{n}", "entropy", 0, "spectro"): _metrics(0.90 + 0.01 * n, 0.8)
               for n in range(5)}
    results |= {Cell(f"gen:material:{n}", "random", 0, "spectro"): _metrics(0.85, 0.6 + 0.01 * n)
                for n in range(5)}
    results[Cell("material-objects", "entropy", 0, "spectro")] = _metrics(0.97, 0.9)
    rows = {(r["scene"], r["strategy"]): r for r in table_rows(results)}
    assert set(rows) == {("gen:material", "entropy"), ("gen:material", "random"),
                         ("material-objects", "entropy")}  # public scenes keep their rows
    family = rows["gen:material", "entropy"]
    assert family["scenes"] == 5 and family["final"] == pytest.approx(0.92)
    # t(0.975, 4) * std / sqrt(5) of 0.90 .. 0.94
    assert family["final_ci95"] == pytest.approx(2.776 * np.std([.90, .91, .92, .93, .94],
                                                                 ddof=1) / np.sqrt(5), rel=1e-3)
    assert family["readings_right"] == pytest.approx(0.9)
    assert family["failed"] == pytest.approx(2.0)
    table = markdown_table(list(rows.values()))
    assert "| gen:material | spectro | entropy | 5 (5 scenes) |" in table
    assert "0.920 [0.900, 0.940]" in table
    verdicts = {name: passed for name, passed, _ in targets(list(rows.values()), None, None)}
    assert verdicts["gen:material: entropy mIoU >= 0.91 (mean over its scenes)"] is True
    assert verdicts["gen:material: entropy above random at 10, 95 % intervals apart"] is True
    assert verdicts["gen:material entropy: spectrometer labels right away from boundaries "
                    ">= 95%"] is False  # 9 of 10


def test_overlapping_intervals_do_not_count_as_entropy_ahead():
    results = {Cell(f"gen:rigidity:{n}", "entropy", 0, "poke"): _metrics(0.9, 0.70 + 0.05 * n)
               for n in range(4)}
    results |= {Cell(f"gen:rigidity:{n}", "random", 0, "poke"): _metrics(0.9, 0.68 + 0.05 * n)
                for n in range(4)}
    verdicts = {name: passed for name, passed, _ in targets(table_rows(results), None, None)}
    assert verdicts["gen:rigidity: entropy above random at 10, 95 % intervals apart"] is False
    # a bench of generated scenes only has no verdict, not even n/a, on the public scenes
    assert not any(name.startswith(("rigidity-mix", "material-objects", "laundry-pile"))
                   for name in verdicts)
