"""One rule from a mode id to every other name a mode package needs.

Users type the mode id (`--mode hardness-tap`); pip needs a distribution name, Python an
importable package name and the field a property name. Deriving all of them from the id
with one function means an author never picks (and never has to reconcile) three spellings:

    hardness-tap -> distribution probefield-hardness-tap, package probefield_hardness_tap,
                    property hardness_tap, entry point hardness-tap
"""

from __future__ import annotations

import re
from dataclasses import dataclass

#: What a manifest accepts as a mode id (api 1.x). Underscores stay accepted so that
#: manifests written before the naming rule keep loading.
MODE_ID_PATTERN = r"^[a-z][a-z0-9_\-]*$"
#: The longest mode id a manifest accepts.
MODE_ID_MAX_LENGTH = 40
#: What a new mode id should look like: lower-case words of a-z and 0-9 joined by single
#: hyphens (`hardness-tap`, `poke-graded`). A subset of `MODE_ID_PATTERN`.
NEW_MODE_ID_PATTERN = r"^[a-z][a-z0-9]*(?:-[a-z0-9]+)*$"

_NEW_ID = re.compile(NEW_MODE_ID_PATTERN)


@dataclass(frozen=True)
class ModeNames:
    """The names of a one-mode package, all derived from its mode id."""

    mode_id: str
    #: pip's name, `probefield-<id>`; also the entry point's distribution in `probefield plugins`.
    distribution: str
    #: the importable package, `probefield_<id with '-' as '_'>`; the entry point names it.
    package: str
    #: the scene property the mode maps unless the author renames it (`<id with '_'>`).
    property: str
    #: a human title for `probefield modes`.
    title: str

    @property
    def entry_point(self) -> str:
        """The entry point's name in `probefield.modes`: the id itself."""
        return self.mode_id


def mode_names(mode_id: str) -> ModeNames:
    """The names of the package that ships mode `mode_id`; ValueError says how to fix the id."""
    if not _NEW_ID.match(mode_id) or len(mode_id) > MODE_ID_MAX_LENGTH:
        hint = ""
        suggestion = re.sub(r"[^a-z0-9]+", "-", mode_id.lower()).strip("-")
        if suggestion and suggestion != mode_id and _NEW_ID.match(suggestion):
            hint = f"; try {suggestion!r}"
        raise ValueError(
            f"mode name {mode_id!r} must be lower-case words of a-z and 0-9 joined by single "
            f"hyphens, starting with a letter, at most {MODE_ID_MAX_LENGTH} characters "
            f"(e.g. 'hardness-tap'){hint}"
        )
    snake = mode_id.replace("-", "_")
    return ModeNames(
        mode_id=mode_id,
        distribution=f"probefield-{mode_id}",
        package=f"probefield_{snake}",
        property=snake,
        title=mode_id.replace("-", " ").capitalize(),
    )
