"""The paper's query rule: act where the rendered property map is most uncertain (the map's
entropy is `maps.uncertainty.normalised_entropy`).

Entropy peaks on object boundaries (where two confident classes meet), which are the worst
places to poke; so high values are suppressed first, by clipping (the paper's default) or
by Gaussian smoothing, and the best remaining pixel is chosen.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

#: Gaussian kernel of the paper at 640x480; scaled with image width.
KERNEL_AT_640 = 41


def clip_high(score: NDArray, fraction: float = 0.7) -> NDArray[np.float64]:
    """Set values above `fraction` of the maximum to zero (boundary suppression by clipping,
    relative: some pixels are always clipped, however sure or unsure the whole map is)."""
    score = np.asarray(score, dtype=float)
    top = float(np.nanmax(score)) if np.isfinite(score).any() else 0.0
    return np.where(score > fraction * top, 0.0, score)


def clip_above(score: NDArray, threshold: float = 0.7) -> NDArray[np.float64]:
    """Set values above `threshold` itself to zero: the paper's rule as its text states it
    ("setting values above a threshold to zero", threshold 0.7, on the normalised entropy
    of the maps here). Unlike `clip_high` it clips nothing in a map that is sure
    everywhere, and everything in one that is unsure everywhere (the first query, before
    any label, then falls to the tie-break)."""
    score = np.asarray(score, dtype=float)
    return np.where(score > threshold, 0.0, score)


def gaussian_smooth(score: NDArray, kernel_at_640: int = KERNEL_AT_640) -> NDArray[np.float64]:
    """Blur so thin boundary ridges lose to broad uncertain regions (kernel scales with width)."""
    score = np.nan_to_num(np.asarray(score, dtype=np.float64))
    k = max(3, round(kernel_at_640 * score.shape[1] / 640) | 1)
    return cv2.GaussianBlur(score, (k, k), 0)


def erode_min(score: NDArray, kernel_at_640: int = KERNEL_AT_640 // 2) -> NDArray[np.float64]:
    """Each pixel's lowest score within a window (kernel scaled with width).

    A pixel keeps a high value only if its whole neighbourhood is uncertain, so the thin
    entropy ridge along a class boundary vanishes while a broad unexplored region keeps
    its value. Unlike blurring, a ridge cannot pull the choice next to an object whose
    inside is already certain.
    """
    score = np.nan_to_num(np.asarray(score, dtype=np.float32))
    k = max(3, round(kernel_at_640 * score.shape[1] / 640) | 1)
    return cv2.erode(score, np.ones((k, k), np.uint8)).astype(np.float64)


def pick_best(
    score: NDArray, allowed: NDArray[np.bool_], rng: np.random.Generator | None = None
) -> tuple[int, int] | None:
    """(row, col) of the highest allowed score, ties broken at random; None if none allowed.

    Random tie-breaking matters: early on, clipping zeroes a near-uniform entropy map and
    a plain argmax would always pick the first valid pixel of the image.
    """
    masked = np.where(allowed, np.nan_to_num(score, nan=-np.inf), -np.inf)
    if not np.isfinite(masked).any():
        return None
    best = np.flatnonzero(masked >= masked.max() - 1e-9)
    rng = rng or np.random.default_rng(0)
    return divmod(int(rng.choice(best)), score.shape[1])
