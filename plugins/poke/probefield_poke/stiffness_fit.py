"""The stiffness a press measured: the least-squares slope of force against displacement.

Only samples after contact onset enter the fit, and the line has its own intercept, so
neither a late onset estimate nor a sensor offset biases the slope. This is the classifier
of the reference implementation (slope above 1000 N/m means rigid), made robust to noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from probefield_sdk import InvalidReading, NoContact, SaturatedReading
from probefield_sdk.signals import ContactOnset, detect_contact

Floats = NDArray[np.float64]


@dataclass(frozen=True)
class StiffnessFit:
    """The fitted line and what it was fitted on, for the label's detail."""

    slope_n_per_m: float
    intercept_n: float
    r2: float
    contact_index: int
    n_contact: int
    onset_displacement_m: float
    peak_force_n: float
    contact: ContactOnset
    #: The tool travelled less than the position resolution while the force built up, so
    #: the slope is a lower bound (peak force / resolution), not a fit; `r2` is then 0.
    lower_bound: bool = False


def check_press_channels(displacement: Floats, force: Floats) -> None:
    """Raise InvalidReading unless both channels are equal-length, finite, non-empty 1-D."""
    displacement = np.asarray(displacement)
    force = np.asarray(force)
    if displacement.ndim != 1 or force.ndim != 1:
        raise InvalidReading(
            f"displacement and force must be 1-D, got shapes {displacement.shape} and "
            f"{force.shape}"
        )
    if displacement.size == 0 or force.size == 0:
        raise InvalidReading("the trace holds no samples")
    if displacement.size != force.size:
        raise InvalidReading(
            f"{displacement.size} displacement samples but {force.size} force samples"
        )
    bad = ~(np.isfinite(displacement) & np.isfinite(force))
    if np.any(bad):
        raise InvalidReading(
            f"{int(bad.sum())} of {bad.size} samples are NaN or infinite "
            f"(first at index {int(np.argmax(bad))})"
        )


def _clipped(displacement: Floats, force: Floats, samples: int) -> bool:
    """True when the trace ends on a flat top at its maximum while the tool kept moving.

    Real force signals are noisy; several identical maximal samples in a row at the end
    mean the sensor clipped, and a slope fitted through them would be too low.
    """
    if force.size < samples:
        return False
    top = float(force.max())
    at_top = np.abs(force - top) <= 1e-9 * max(1.0, abs(top))
    tail = int(np.argmin(at_top[::-1])) if not np.all(at_top) else at_top.size
    if tail < samples:
        return False
    return float(np.ptp(displacement[-tail:])) > 1e-6


def stiffness_from_trace(
    displacement: Floats,
    force: Floats,
    *,
    free_travel: float,
    contact_force: float = 0.3,
    noise_sigmas: float = 4.0,
    contact_samples: int = 3,
    min_fit_samples: int = 4,
    clip_samples: int = 5,
    position_resolution: float = 0.0,
) -> StiffnessFit:
    """Fit the slope (N/m) of `force` against `displacement` after contact onset.

    `displacement` is the tool travel along the press direction (m), `force` the contact
    force opposing it (N); `free_travel` bounds the leading free motion the noise is
    estimated from. Raises NoContact when the force never rose, SaturatedReading when the
    sensor clipped, InvalidReading when the data cannot give a slope.

    A rigid tool on a rigid surface of a stiff arm indents it by micrometres, below what the
    arm's measured position resolves (`position_resolution`, m); a slope fitted there is of
    encoder noise and drift, as likely negative as positive. Such a press is reported as
    what it does show: at least peak force / resolution stiff (`lower_bound`).
    """
    check_press_channels(displacement, force)
    displacement = np.asarray(displacement, dtype=float)
    force = np.asarray(force, dtype=float)
    contact = detect_contact(
        force, displacement, free_travel=free_travel, floor=contact_force,
        noise_sigmas=noise_sigmas, sustain=contact_samples,
    )
    if contact.index is None:
        raise NoContact(
            f"no contact within {float(np.ptp(displacement)):.4f} m of travel: the force "
            f"never stayed above {contact.threshold:.3f} N"
        )
    x = displacement[contact.index:]
    f = force[contact.index:] - contact.baseline
    if x.size < min_fit_samples:
        raise InvalidReading(
            f"contact lasted {x.size} samples, fewer than the {min_fit_samples} a slope needs; "
            "press more slowly"
        )
    if _clipped(x, f, clip_samples):
        raise SaturatedReading(
            f"the force stayed at its maximum {float(f.max()) + contact.baseline:.3f} N while "
            "the tool moved: the sensor clipped"
        )
    travel = float(np.ptp(x))
    if position_resolution > 0.0 and travel < position_resolution:
        peak = float(f.max())
        return StiffnessFit(
            slope_n_per_m=peak / position_resolution, intercept_n=0.0, r2=0.0,
            contact_index=contact.index, n_contact=int(x.size),
            onset_displacement_m=float(x[0]), peak_force_n=peak, contact=contact,
            lower_bound=True,
        )
    dx = x - x.mean()
    sxx = float(dx @ dx)
    if sxx <= 1e-14:
        raise InvalidReading("the tool did not move during contact; no slope to fit")
    slope = float(dx @ (f - f.mean())) / sxx
    intercept = float(f.mean() - slope * x.mean())
    if slope <= 0.0:
        raise InvalidReading(
            f"force falls with displacement after contact (slope {slope:.1f} N/m): the "
            "surface gave way or the tool slipped"
        )
    residual = f - (slope * x + intercept)
    total = float(((f - f.mean()) ** 2).sum())
    r2 = 1.0 - float(residual @ residual) / total if total > 0.0 else 0.0
    return StiffnessFit(
        slope_n_per_m=slope,
        intercept_n=intercept,
        r2=float(np.clip(r2, 0.0, 1.0)),
        contact_index=contact.index,
        n_contact=int(x.size),
        onset_displacement_m=-intercept / slope,
        peak_force_n=float(f.max()),
        contact=contact,
    )
