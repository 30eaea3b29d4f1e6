"""How a generated scene is named wherever a scene is: `gen:FAMILY:N`, and for the bench
ranges `gen:FAMILY:A-B` (both ends included)."""

from __future__ import annotations

import re

PREFIX = "gen:"
_ONE = re.compile(r"^gen:(?P<family>[a-z]+):(?P<seed>\d+)$")
_RANGE = re.compile(r"^gen:(?P<family>[a-z]+):(?P<first>\d+)-(?P<last>\d+)$")
#: The most scenes one range may name (a typo such as 0-19999 should not queue a day).
MAX_RANGE = 1000


def is_generated(name: object) -> bool:
    return isinstance(name, str) and name.startswith(PREFIX)


def parse(name: str) -> tuple[str, int]:
    """(family, seed) of `gen:FAMILY:N`; a ValueError says what the form is."""
    match = _ONE.match(name)
    if match is None:
        raise ValueError(f"generated scene {name!r}: write gen:FAMILY:N (e.g. gen:material:3), "
                         "N a seed >= 0")
    return match["family"], int(match["seed"])


def expand(names: list[str]) -> list[str]:
    """Scene names with every `gen:FAMILY:A-B` replaced by its scenes A..B."""
    out: list[str] = []
    for name in names:
        match = _RANGE.match(name)
        if match is None:
            out.append(name)
            continue
        first, last = int(match["first"]), int(match["last"])
        if last < first or last - first + 1 > MAX_RANGE:
            raise ValueError(f"scene range {name!r}: give A-B with A <= B and at most "
                             f"{MAX_RANGE} scenes")
        out += [f"gen:{match['family']}:{seed}" for seed in range(first, last + 1)]
    return out


def file_stem(family: str, seed: int) -> str:
    """The scene's `name` and file stem (scene names allow no colon)."""
    return f"gen-{family}-{seed}"
