"""The three kinds of config file, told apart by their fields.

`probefield config validate FILE` and `probefield run --config FILE` both need to know what
a file is before reading it as one: a scene has `objects`, a robot cell (`real.yaml`) has
`workspace`, anything else is a run config. Each kind's model and full check live with the
command (`cli/config_kinds.py`), above the packages whose models they read.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

ConfigKind = Literal["scene", "run", "cell"]
KINDS: tuple[ConfigKind, ...] = ("scene", "run", "cell")


def detect_kind(data: Mapping[str, Any]) -> ConfigKind:
    """What a file's top-level fields say it is (no field is shared between the kinds)."""
    if "objects" in data:
        return "scene"
    if "workspace" in data:
        return "cell"
    return "run"
