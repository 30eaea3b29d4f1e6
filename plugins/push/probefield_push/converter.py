"""From a push trace to a stiction force (N), with a confidence the field can weight by.

A clear fall of the force after its peak is the textbook sign of breakaway, so it earns
more confidence than a force that merely stopped rising (stiction close to kinetic
friction, or a slow creep). A push that reached the force limit without sliding only
shows that the stiction is larger than the limit, which is no value to train on.
"""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import NDArray

from probefield_push.label_spaces import STICTION_LABELS
from probefield_push.settings import PushSettings
from probefield_push.stiction_estimate import StictionEstimate, stiction_from_trace
from probefield_sdk import InvalidReading, Label, NoContact, SaturatedReading, SensorFault, Trace

log = logging.getLogger(__name__)

#: Confidence factor of an onset seen as a flat force rather than a drop.
STALL_CLARITY = 0.6
#: Samples between contact and peak at which the rise factor reaches one half.
HALF_CONFIDENT_RISE = 3.0
#: A peak this close to the force limit may have been cut off by it.
LIMIT_FRACTION = 0.98


def push_channels(trace: Trace) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Displacement and force, or InvalidReading when they are missing, empty or not finite."""
    try:
        trace.require("displacement", "force")
    except KeyError as exc:
        raise InvalidReading(str(exc.args[0])) from None
    displacement = np.asarray(trace.channels["displacement"], dtype=float)
    force = np.asarray(trace.channels["force"], dtype=float)
    if displacement.ndim != 1 or displacement.shape != force.shape:
        raise InvalidReading(
            f"displacement {displacement.shape} and force {force.shape} must be equal-length 1-D"
        )
    if displacement.size == 0:
        raise InvalidReading("the trace holds no samples")
    bad = ~(np.isfinite(displacement) & np.isfinite(force))
    if np.any(bad):
        raise InvalidReading(
            f"{int(bad.sum())} of {bad.size} samples are NaN or infinite "
            f"(first at index {int(np.argmax(bad))})"
        )
    return displacement, force


def onset_confidence(
    estimate: StictionEstimate, drop_fraction: float, noise_sigmas: float
) -> float:
    """Clarity of the onset x signal-to-noise of the peak x how well the rise was sampled."""
    if estimate.onset == "drop":
        clarity = 0.5 + 0.5 * min(1.0, estimate.drop_ratio / (2.0 * drop_fraction))
    else:
        clarity = STALL_CLARITY
    noise = noise_sigmas * estimate.contact.noise
    snr = estimate.peak_force / (estimate.peak_force + noise) if estimate.peak_force > 0 else 0.0
    rise = estimate.rise_samples / (estimate.rise_samples + HALF_CONFIDENT_RISE)
    return float(np.clip(clarity * snr * rise, 0.0, 1.0))


class StictionConverter:
    """Reads the stiction off a push: the peak force before the object started sliding."""

    def __init__(self, settings: PushSettings) -> None:
        self.settings = settings
        self.labels = STICTION_LABELS

    def convert(self, trace: Trace) -> Label:
        s = self.settings
        displacement, force = push_channels(trace)
        standoff = float(trace.meta.get("standoff", s.standoff))
        max_force = float(trace.meta.get("max_force", s.max_force))
        free = trace.meta.get("free_samples")  # the approach's samples before contact
        estimate = stiction_from_trace(
            displacement, force, free_travel=0.5 * standoff, criteria=s.slip_criteria(),
            free_samples=None if free is None else int(free),
        )
        if estimate.contact.index is None:
            raise NoContact(
                f"no contact within {float(np.ptp(displacement)):.4f} m of push: the force "
                f"never stayed above {estimate.contact.threshold:.3f} N"
            )
        raw_peak = estimate.peak_force + estimate.contact.baseline
        if estimate.onset is None:
            if trace.meta.get("stop_reason") == "force_limit" or raw_peak >= (
                LIMIT_FRACTION * max_force
            ):
                raise SaturatedReading(
                    f"the push reached {raw_peak:.2f} N (limit {max_force:.2f} N) without the "
                    "object sliding: its stiction is above the limit"
                )
            raise SensorFault(
                f"the force rose to {raw_peak:.2f} N but the object never slid within "
                f"{float(np.ptp(displacement)):.4f} m of push",
                reason="no_slip",
            )
        if not self.labels.contains(estimate.peak_force):
            raise SaturatedReading(
                f"stiction {estimate.peak_force:.2f} N is outside the label range "
                f"[{self.labels.minimum}, {self.labels.maximum}] N"
            )
        confidence = onset_confidence(estimate, s.drop_fraction, s.noise_sigmas)
        log.debug(
            "push: stiction %.3f N (%s onset at sample %s), confidence %.2f",
            estimate.peak_force, estimate.onset, estimate.onset_index, confidence,
        )
        return Label(
            value=estimate.peak_force,
            confidence=confidence,
            detail={
                "stiction_n": estimate.peak_force,
                "onset": estimate.onset,
                "onset_index": estimate.onset_index,
                "peak_index": estimate.peak_index,
                "contact_index": estimate.contact.index,
                "drop_ratio": estimate.drop_ratio,
                "rise_samples": estimate.rise_samples,
                "baseline_n": estimate.contact.baseline,
                "noise_n": estimate.contact.noise,
                "stop_reason": trace.meta.get("stop_reason"),
            },
        )
