"""Results computed from a capture, kept while the capture lives.

The loop renders each view several times per interaction (selection, scoring, images),
and what it derives from the view's capture (the table model's masks, the surface breaks)
does not change in between. Captures are not hashable (they hold arrays), so entries are
keyed by identity and checked with a weak reference: a new capture at a recycled address
is never served an old result.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Hashable
from typing import Any, Generic, TypeVar

T = TypeVar("T")


class FrameCache(Generic[T]):
    """Up to `size` results, the oldest dropped first."""

    def __init__(self, size: int = 32) -> None:
        self.size = size
        self._entries: dict[tuple[int, Hashable], tuple[weakref.ref, T]] = {}

    def get(self, frame: Any, compute: Callable[[], T], key: Hashable = None) -> T:
        """`compute()`'s result for (`frame`, `key`), computed on the first request."""
        slot = (id(frame), key)
        hit = self._entries.get(slot)
        if hit is None or hit[0]() is not frame:
            hit = (weakref.ref(frame), compute())
            self._entries[slot] = hit
            while len(self._entries) > self.size:
                self._entries.pop(next(iter(self._entries)))
        return hit[1]
