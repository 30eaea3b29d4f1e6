"""Generated doc sections: rendered from a bench's JSON, and a hand edit is caught."""

from __future__ import annotations

import json

from probefield.bench import doc_sections


def _bench(folder, final: float) -> None:
    curve = [{"interactions": i, "miou": final} for i in range(3)]
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "bench.json").write_text(json.dumps({
        "command": "probefield bench --seeds 1", "wall_s": 60.0,
        "environment": {"cpus": 2, "executor": "local", "threads_per_cell": 1},
        "cells": {"reused": [], "continued": [], "stale": [], "placement": {}},
        "rows": [{"scene": "tiny-test", "mode": "poke", "strategy": "entropy", "seeds": 1,
                  "metric": "miou", "final": final, "final_std": 0.0, "at_10": None,
                  "at_20": None, "noi": None, "noi_reached": 0, "false_confidence": 0.0,
                  "heldout": None, "interactions": 2.0, "wall_s": 10.0, "settings": {}}],
        "targets": [{"target": "tiny-test: a target", "passed": True, "figure": f"{final}"}],
        "runs": {"tiny-test-entropy-s0": {"scene": "tiny-test", "strategy": "entropy",
                                          "seed": 0, "mode": "poke", "settings": [],
                                          "metrics": {"miou": final, "curve": curve}}}}))


DOC = """# Results

Hand-written prose stays.

<!-- generated: results/bench.json targets -->
- PASS: typed by hand
<!-- end generated -->

<!-- generated: results/bench.json run -->
<!-- end generated -->
"""


def test_the_sections_are_rendered_from_the_json_they_name(tmp_path):
    _bench(tmp_path / "results", 0.912)
    doc = tmp_path / "results.md"
    doc.write_text(DOC)
    assert doc_sections.stale(DOC, doc) == ["results/bench.json targets",
                                            "results/bench.json run"]
    text = doc_sections.render(DOC, doc)
    assert "Hand-written prose stays." in text
    assert "- PASS: tiny-test: a target (0.912)" in text and "typed by hand" not in text
    assert "Command: `probefield bench --seeds 1` (1 min; 2 CPUs, executor local, 1 torch" in text
    assert doc_sections.stale(text, doc) == []
    _bench(tmp_path / "results", 0.5)  # a new bench: the doc is stale until rewritten
    assert doc_sections.stale(text, doc) == ["results/bench.json targets"]


def test_bench_docs_rewrites_and_check_fails_on_a_stale_doc(run_cli, tmp_path):
    _bench(tmp_path / "results", 0.912)
    doc = tmp_path / "results.md"
    doc.write_text(DOC)
    check = run_cli("bench", "docs", str(doc), "--check")
    assert check.code == 1 and "results/bench.json targets" in check.stdout
    assert doc.read_text() == DOC
    assert run_cli("bench", "docs", str(doc)).code == 0
    assert run_cli("bench", "docs", str(doc), "--check").code == 0


def test_a_section_naming_a_missing_json_says_which(run_cli, tmp_path):
    doc = tmp_path / "results.md"
    doc.write_text(DOC)
    result = run_cli("bench", "docs", str(doc))
    assert result.code == 2 and "results.md" in result.stderr and "bench.json" in result.stderr
