"""What the loop tells whoever watches it (the live viewer, the rerun log), as it happens.

Every hook is called on the loop's thread and must return at once: an observer that
needs time (a mesh to extract, a browser to feed) copies what it needs and works on its
own thread. The base class does nothing, so an observer overrides only what it shows.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

import numpy as np

log = logging.getLogger(__name__)


class RunObserver:
    """No-op hooks; subclasses override the ones they need."""

    #: Whether anyone is looking now: the loop skips the work only a viewer needs (the
    #: feasible pixels, a copy of the weights beyond the snapshot's) while it is False.
    active: bool = False
    #: Whether it shows the pixels the feasibility rules kept (the live viewer does).
    wants_candidates: bool = False

    def phase(self, name: str, index: int) -> None:
        """A step starts: 'scan', 'fit', 'select', 'act', 'train', 'finished' ..."""

    def scanned(self, cameras: Sequence[tuple[np.ndarray, float, float]],
                q: np.ndarray) -> None:
        """The scan's keyframe cameras ((camera-to-world, vertical fov, aspect)) and the arm."""

    def mapped(self, field_state: dict[str, Any], low: np.ndarray, high: np.ndarray,
               index: int) -> None:
        """The field's weights (a detached copy) after interaction `index` (0: the scan),
        and the box its surface lies in."""

    def selected(self, point: np.ndarray, normal: np.ndarray, approach: np.ndarray | None,
                 candidates: np.ndarray | None, rejected: dict[str, int], index: int) -> None:
        """The target of interaction `index`: the point, its normal, the tool's position
        before it moves in, the candidates the rules kept and, per rule, what it refused."""

    def interaction(self, entry: Any, maps: Any, head: str, record_root: Any) -> None:
        """Interaction `entry` is recorded (its trace is on disk)."""

    def arm(self, q: np.ndarray) -> None:
        """The arm's joints now."""

    def close(self) -> None:
        """The run is over (finished, stopped or failed)."""


class Observers(RunObserver):
    """Several observers as one; one that raises is logged and dropped, not the run's end."""

    def __init__(self, observers: Sequence[RunObserver]) -> None:
        self.observers = list(observers)

    @property
    def active(self) -> bool:  # type: ignore[override]
        return any(o.active for o in self.observers)

    @property
    def wants_candidates(self) -> bool:  # type: ignore[override]
        return any(o.wants_candidates and o.active for o in self.observers)

    def _each(self, name: str, *args: Any) -> None:
        for observer in list(self.observers):
            try:
                getattr(observer, name)(*args)
            except Exception:
                log.exception(
                    "%s.%s failed; it sees nothing more of this run",
                    type(observer).__name__, name)
                self.observers.remove(observer)

    def phase(self, *args: Any) -> None:
        self._each("phase", *args)

    def scanned(self, *args: Any) -> None:
        self._each("scanned", *args)

    def mapped(self, *args: Any) -> None:
        self._each("mapped", *args)

    def selected(self, *args: Any) -> None:
        self._each("selected", *args)

    def interaction(self, *args: Any) -> None:
        self._each("interaction", *args)

    def arm(self, *args: Any) -> None:
        self._each("arm", *args)

    def close(self) -> None:
        self._each("close")
