"""Where a guarded move first touched something, judged against its own free-motion noise.

A wrench estimate has an offset and a noise level that change from pose to pose, so a
fixed threshold either misses light contacts or fires on noise. A guarded move starts a
standoff away from the surface, and that first stretch of free motion shows both; the
threshold is set from it, with an absolute floor for signals that are (nearly) noiseless.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: Scale from the median absolute deviation to the standard deviation of Gaussian noise.
MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True)
class ContactOnset:
    """The contact sample (None when there was none) and the threshold that found it."""

    index: int | None
    baseline: float
    noise: float
    threshold: float
    free_samples: int


def first_sustained(mask: NDArray[np.bool_], length: int) -> int | None:
    """Start of the first run of `length` True samples, or of a True run ending the trace.

    A run that reaches the end of the trace counts: a stiff contact can end a guarded move
    on its force limit before `length` samples have passed.
    """
    mask = np.asarray(mask, dtype=bool)
    if mask.size == 0:
        return None
    length = max(1, int(length))
    padded = np.concatenate([mask, np.ones(length - 1, dtype=bool)]).astype(int)
    runs = np.convolve(padded, np.ones(length, dtype=int), mode="valid") == length
    hits = np.flatnonzero(runs[: mask.size] & mask)
    return int(hits[0]) if hits.size else None


def detect_contact(
    force: NDArray[np.float64],
    displacement: NDArray[np.float64],
    *,
    free_travel: float,
    floor: float,
    noise_sigmas: float,
    sustain: int,
    min_free_samples: int = 5,
    free_samples: int | None = None,
) -> ContactOnset:
    """First sample where `force` rises clearly above its free-motion level and stays there.

    The free part is the leading run of samples with `displacement <= free_travel`, or,
    when the caller knows where contact came (`free_samples`: a guarded approach that
    stopped at its first contact), exactly its first `free_samples` samples. The known
    count is the safer where the surface may be nearer than `free_travel`: a contact
    inside it would otherwise count as free motion, and a tool pressing a heavy object
    barely advances, so its rising force fills the free part and lifts the threshold
    above the contact itself. With fewer than `min_free_samples` free samples the
    sensor's zero is trusted instead.
    """
    force = np.asarray(force, dtype=float)
    displacement = np.asarray(displacement, dtype=float)
    if free_samples is not None:
        free = np.arange(force.size) < free_samples
    else:
        free = np.cumprod(displacement <= free_travel).astype(bool)
    n_free = int(free.sum())
    if n_free >= min_free_samples:
        sample = force[free]
        baseline = float(np.median(sample))
        noise = float(MAD_TO_SIGMA * np.median(np.abs(sample - baseline)))
    else:
        baseline, noise = 0.0, 0.0
    threshold = baseline + max(floor, noise_sigmas * noise)
    index = first_sustained(force > threshold, sustain)
    return ContactOnset(index, baseline, noise, threshold, n_free)
