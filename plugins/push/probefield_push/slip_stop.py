"""The condition that ends a push at the first sustained motion of the object.

Stopping at onset, not at a travel limit, keeps the scene change small: the field is
retrained on the new view after every push, and an object shoved centimetres may topple.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from probefield_push.stiction_estimate import SlipCriteria, StictionEstimate, stiction_from_trace
from probefield_sdk import MotionTrace, unit


class SlipStop:
    """A `GuardedMove.stop_on` predicate; keeps the estimate that made it fire."""

    def __init__(
        self, direction: NDArray[np.float64], *, free_travel: float, criteria: SlipCriteria,
        origin: NDArray[np.float64] | None = None,
        prefix: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    ) -> None:
        """`prefix` (displacement, force) is free motion recorded before this move, measured
        from `origin`, so the noise estimate and contact test see what the converter sees:
        the prefix, and only it, is the free part."""
        self.direction = unit(np.asarray(direction, dtype=float))
        self.free_travel = free_travel
        self.criteria = criteria
        self.origin = origin
        self.prefix = prefix or (np.zeros(0), np.zeros(0))
        self.free_samples = None if prefix is None else len(prefix[0])
        self.fired: StictionEstimate | None = None

    def __call__(self, motion: MotionTrace) -> bool:
        if len(motion) == 0:
            return False
        origin = motion.position[0] if self.origin is None else self.origin
        estimate = stiction_from_trace(
            np.concatenate([self.prefix[0], (motion.position - origin) @ self.direction]),
            np.concatenate([self.prefix[1], motion.force_against(self.direction)]),
            free_travel=self.free_travel,
            criteria=self.criteria,
            free_samples=self.free_samples,
        )
        if estimate.onset is None:
            return False
        self.fired = estimate
        return True
