"""When a pushed object started to slide, and the force it took: the stiction estimate.

A position or impedance controller pushing a resting object sees the force climb until
static friction gives way; then the object moves and the force either falls (kinetic
friction below static) or stops rising while the tool keeps travelling. Either sign marks
sliding onset, and the peak force before it is the stiction. The same function decides
online when a push may stop and offline what the trace measured, so the two agree.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from probefield_sdk.signals import ContactOnset, detect_contact

Floats = NDArray[np.float64]
OnsetKind = Literal["drop", "stall"]


@dataclass(frozen=True)
class SlipCriteria:
    """What counts as contact and as sliding; see PushSettings for each field's meaning."""

    contact_force: float = 0.3
    noise_sigmas: float = 4.0
    contact_samples: int = 3
    drop_fraction: float = 0.15
    min_drop: float = 0.1
    drop_samples: int = 5
    min_rise_samples: int = 8
    slide_travel: float = 0.004
    rise_tolerance: float = 0.03


@dataclass(frozen=True)
class StictionEstimate:
    """What a push trace shows. Indices count from the start of the trace.

    `onset` is None when no sliding was seen; `peak_force` (N above the free-motion
    baseline) is then the largest force reached, a lower bound of the stiction.
    """

    contact: ContactOnset
    onset: OnsetKind | None = None
    onset_index: int | None = None
    peak_index: int | None = None
    peak_force: float = 0.0
    drop_ratio: float = 0.0
    rise_samples: int = 0


def _first_full_run(mask: NDArray[np.bool_], length: int) -> int | None:
    """Start of the first run of `length` True samples that lies wholly inside the trace."""
    length = max(1, int(length))
    if mask.size < length:
        return None
    runs = np.convolve(mask.astype(int), np.ones(length, dtype=int), mode="valid") == length
    hits = np.flatnonzero(runs)
    return int(hits[0]) if hits.size else None


def drop_onset(
    force: Floats, criteria: SlipCriteria, noise_margin: float
) -> tuple[int, int] | None:
    """(start, recognised) of the first sustained fall below the running peak, or None.

    `force` starts at contact and is baseline-free. A fall counts when it is both a
    fraction of the peak and larger than the noise, for `drop_samples` samples in a row,
    and when the peak it falls from was built up over at least `min_rise_samples`: a spike
    within a few samples of contact is the tool's jolt, not friction giving way, and the
    force climbs again after it.
    """
    running = np.maximum.accumulate(force)
    index = np.arange(force.size)
    peak_at = np.maximum.accumulate(np.where(force >= running, index, 0))
    dropped = (force < running * (1.0 - criteria.drop_fraction)) & (
        running - force > max(criteria.min_drop, noise_margin)
    ) & (peak_at >= criteria.min_rise_samples)
    start = _first_full_run(dropped, criteria.drop_samples)
    return None if start is None else (start, start + criteria.drop_samples - 1)


def stall_onset(
    force: Floats, travel: Floats, criteria: SlipCriteria, noise_margin: float
) -> int | None:
    """First sample at which the tool has moved `slide_travel` without the force rising.

    `travel` starts at contact and must not decrease (pass a running maximum). A resting
    object stops the tool or loads up the force as it is pressed; the tool covering
    millimetres at a flat force means the object is moving with it.
    """
    since = travel - travel[0]
    back = np.searchsorted(travel, travel - criteria.slide_travel, side="right") - 1
    reference = force[np.clip(back, 0, None)]
    stalled = (
        (since >= criteria.slide_travel)
        & (reference > 0.0)
        & (force <= reference * (1.0 + criteria.rise_tolerance) + noise_margin)
    )
    hits = np.flatnonzero(stalled)
    return int(hits[0]) if hits.size else None


def stiction_from_trace(
    displacement: Floats,
    force: Floats,
    *,
    free_travel: float,
    criteria: SlipCriteria | None = None,
    free_samples: int | None = None,
) -> StictionEstimate:
    """Contact, sliding onset and the peak force before it, from a push's force record.

    `displacement` is the tool travel along the push (m), `force` the contact force
    opposing it (N), both finite and of equal length; `free_travel` bounds the leading
    free motion used for the noise estimate, unless `free_samples` says how many leading
    samples were free (the push's approach knows where it touched). Never raises on a
    short or contact-free trace, since the online stop condition calls it on every partial
    trace.
    """
    criteria = criteria or SlipCriteria()
    displacement = np.asarray(displacement, dtype=float)
    force = np.asarray(force, dtype=float)
    contact = detect_contact(
        force, displacement, free_travel=free_travel, floor=criteria.contact_force,
        noise_sigmas=criteria.noise_sigmas, sustain=criteria.contact_samples,
        free_samples=free_samples,
    )
    if contact.index is None:
        return StictionEstimate(contact)
    start = contact.index
    pushed = force[start:] - contact.baseline
    travel = np.maximum.accumulate(displacement[start:])
    noise_margin = criteria.noise_sigmas * contact.noise

    candidates: list[tuple[int, OnsetKind, int]] = []
    drop = drop_onset(pushed, criteria, noise_margin)
    if drop is not None:
        candidates.append((drop[1], "drop", drop[0]))
    stall = stall_onset(pushed, travel, criteria, noise_margin)
    if stall is not None:
        candidates.append((stall, "stall", stall + 1))
    if not candidates:
        peak = int(np.argmax(pushed))
        return StictionEstimate(
            contact, peak_index=start + peak, peak_force=float(pushed[peak]),
            rise_samples=peak + 1,
        )

    recognised, kind, window = min(candidates)
    peak = int(np.argmax(pushed[:window]))
    peak_force = float(pushed[peak])
    if kind == "stall":
        # The force stayed flat while the tool moved with the object: its level over that
        # stretch is the friction, and averaging it avoids the maximum's noise bias.
        back = int(np.searchsorted(travel, travel[recognised] - criteria.slide_travel))
        peak_force = float(np.mean(pushed[back : recognised + 1]))
    after = pushed[peak + 1 : recognised + 1]
    drop_ratio = (
        float((peak_force - np.median(after)) / peak_force)
        if after.size and peak_force > 0.0
        else 0.0
    )
    return StictionEstimate(
        contact,
        onset=kind,
        onset_index=start + recognised,
        peak_index=start + peak,
        peak_force=peak_force,
        drop_ratio=max(0.0, drop_ratio),
        rise_samples=peak + 1,
    )
