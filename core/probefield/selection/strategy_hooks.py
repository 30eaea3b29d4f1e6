"""A strategy as the loop drives it: `choose`, plus the optional lifecycle methods a
strategy may define, looked up once when a run starts.

A strategy is any object with ``choose(view_maps, allowed, rng) -> (row, col) | None``.
It may also define (the built-in segment baseline uses every one; a third party's
strategy can do the same, the loop does not know who wrote it):

- ``single_view: bool`` (attribute): choose in the first scan view only.
- ``for_mode(manifest)``: called once per mode it serves, before the first choice.
- ``views_changed(images, tried_pixels)``: the query views are new (re-scan, resume);
  `images` holds the first view's ``rgb`` and ``depth`` at selection resolution and
  `tried_pixels` where the mode already acted there.
- ``forget(row, col)``: a proposed pixel was not taken (infeasible), it may come again.
- ``label_region(pixel) -> bool mask | None``: the region (selection resolution) a reading
  at `pixel` labels besides its pixel.
- ``propagated_map(images, readings, fill) -> label image | None``: the strategy's own
  map from its readings ({pixel: value}), scored beside the field's (`propagated_*`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

Pixel = tuple[int, int]


class StrategyHooks:
    """Wraps a strategy; every optional method is a no-op where the strategy lacks it."""

    def __init__(self, strategy: Any) -> None:
        if not callable(getattr(strategy, "choose", None)):
            raise TypeError(f"{type(strategy).__name__} has no choose(view_maps, allowed, rng)")
        self.strategy = strategy
        self.single_view = bool(getattr(strategy, "single_view", False))
        self._for_mode = getattr(strategy, "for_mode", None)
        self._views_changed = getattr(strategy, "views_changed", None)
        self._forget = getattr(strategy, "forget", None)
        self._label_region = getattr(strategy, "label_region", None)
        self._propagated_map = getattr(strategy, "propagated_map", None)

    def choose(self, view_maps: Mapping[str, NDArray], allowed: NDArray[np.bool_],
               rng: np.random.Generator) -> Pixel | None:
        return self.strategy.choose(view_maps, allowed, rng)

    def for_mode(self, manifest: Any) -> None:
        if self._for_mode is not None:
            self._for_mode(manifest)

    @property
    def observes_views(self) -> bool:
        """It wants `views_changed` (so the loop need not make its images otherwise)."""
        return self._views_changed is not None

    def views_changed(self, images: Mapping[str, NDArray], tried: Sequence[Pixel]) -> None:
        if self._views_changed is not None:
            self._views_changed(images, list(tried))

    def forget(self, row: int, col: int) -> None:
        if self._forget is not None:
            self._forget(row, col)

    def label_region(self, pixel: Pixel) -> NDArray[np.bool_] | None:
        return None if self._label_region is None else self._label_region(pixel)

    @property
    def propagates(self) -> bool:
        return self._propagated_map is not None

    def propagated_map(self, images: Mapping[str, NDArray], readings: Mapping[Pixel, Any],
                       fill: Any) -> NDArray | None:
        if self._propagated_map is None:
            return None
        return self._propagated_map(images, readings, fill)
