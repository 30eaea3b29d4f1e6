"""Every bench figure the docs quote between generated markers is what its committed JSON
renders: a hand edit there, or a JSON replaced without `probefield bench docs`, fails."""

from __future__ import annotations

from pathlib import Path

import pytest

from probefield.bench import doc_sections

DOCS = Path(__file__).resolve().parents[2] / "docs"


@pytest.mark.parametrize("doc", ["results.md", "running.md"])
def test_the_generated_sections_equal_bench_report_of_their_json(doc):
    path = DOCS / doc
    text = path.read_text()
    sections = doc_sections.SECTION.findall(text)
    assert sections, f"{doc} has no generated sections"
    assert doc_sections.stale(text, path) == [], (
        f"docs/{doc} differs from its bench JSON: run `probefield bench docs docs/{doc}`")


def test_the_results_doc_quotes_the_committed_bench_with_its_force_checks():
    text = (DOCS / "results.md").read_text()
    quoted = {m["path"] for m in doc_sections.SECTION.finditer(text)}
    assert "results/results.json" in quoted
    kinds = {m["kind"] for m in doc_sections.SECTION.finditer(text)
             if m["path"] == "results/results.json"}
    assert {"run", "table", "force", "targets"} <= kinds
