"""The generated sections of a Markdown doc: bench figures rendered from a committed JSON.

A doc marks a section with an opening comment naming a bench's `results.json` (relative to
the doc, like a Markdown link) and what to render from it, and a closing one:

    <!-- generated: results/results.json table -->
    ...whatever `probefield bench docs` last wrote...
    <!-- end generated -->

`probefield bench docs FILE` rewrites every section from its JSON; `--check` only says
which differ, so a test can hold the docs to the data (a hand edit between the markers
fails it). What a section can hold is `KINDS`;
the JSON is a bench's `results.json`, or for `overhead` what `benchmarks/ray_overhead.py
--json` wrote.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from probefield.bench import report, summary

SECTION = re.compile(r"(<!-- generated: (?P<path>\S+) (?P<kind>[\w-]+) -->\n)"
                     r"(?P<body>.*?)(<!-- end generated -->)", re.S)


def _run_line(data: Mapping[str, Any]) -> str:
    lines = [report.command_line(data), "", report.cells_line(data) + "."]
    placement = report.placement_line(data)
    return "\n".join(lines + ([placement + "."] if placement else []))


def _overhead(data: Mapping[str, Any]) -> str:
    """`benchmarks/ray_overhead.py --json`: the same grid on both executors, back to back."""
    walls = data["wall_s"]
    verdict = "PASS" if data["passed"] else "FAIL"
    commit = f"commit {data['commit']}, " if data.get("commit") else ""
    return (f"`{data['command']}` ({commit}{data['cells']} cells, {data['cpus']} CPUs, order "
            f"{data['order']}): local {walls['local']:.0f} s, ray {walls['ray']:.0f} s, Ray's "
            f"overhead {data['overhead']:+.1%} of the local wall time ({verdict} against "
            f"{data['bar']:.0%}); every cell's scores "
            f"{'identical' if data['scores_identical'] else 'DIFFERENT'} on the two.")


#: What a generated section can hold, each rendered from one bench's data.
KINDS: dict[str, Callable[[Mapping[str, Any]], str]] = {
    "run": _run_line,
    "table": lambda data: summary.markdown_table(data["rows"]),
    "force": lambda data: summary.force_markdown(data.get("force") or {}),
    "targets": report.targets_markdown,
    "overhead": _overhead,
}


class DocSectionError(ValueError):
    """A generated section names a JSON or a kind that is not there."""


def render(text: str, doc: Path) -> str:
    """`text` (the doc at `doc`) with every generated section rendered afresh."""
    cache: dict[Path, Mapping[str, Any]] = {}

    def section(match: re.Match[str]) -> str:
        source = (doc.parent / match["path"]).resolve()
        kind = match["kind"]
        if kind not in KINDS:
            raise DocSectionError(f"{doc}: generated section {match['path']} {kind!r}: "
                                  f"unknown kind; known: {', '.join(KINDS)}")
        if source not in cache:
            try:
                cache[source] = report.load(source)
            except FileNotFoundError as exc:
                raise DocSectionError(f"{doc}: generated section: {exc}") from None
        return match[1] + KINDS[kind](cache[source]).rstrip("\n") + "\n" + match[5]

    return SECTION.sub(section, text)


def stale(text: str, doc: Path) -> list[str]:
    """The sections of the doc whose text is not what their JSON renders ('path kind')."""
    fresh = {(m["path"], m["kind"], i): m["body"]
             for i, m in enumerate(SECTION.finditer(render(text, doc)))}
    return [f"{m['path']} {m['kind']}" for i, m in enumerate(SECTION.finditer(text))
            if fresh[(m["path"], m["kind"], i)] != m["body"]]
