"""From a press trace to a rigidity class, with a confidence the field can weight by.

The confidence multiplies three independent doubts: how well a line explains the contact
(R^2), how many samples the line rests on, and how far the slope is from the nearest class
threshold, measured in log space because stiffness spans orders of magnitude.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import NDArray

from probefield_poke.reaction_lean import reaction_lean_deg
from probefield_poke.settings import GradedPokeSettings, PokeSettings
from probefield_poke.stiffness_fit import StiffnessFit, stiffness_from_trace
from probefield_sdk import InvalidReading, Label, Trace
from probefield_sdk.signals import MAD_TO_SIGMA, first_sustained

log = logging.getLogger(__name__)

#: Contact samples at which the sample-count factor of the confidence reaches one half.
HALF_CONFIDENT_SAMPLES = 5.0


def class_thresholds(settings: PokeSettings) -> list[tuple[float, str]]:
    """(lower slope bound N/m, class) pairs in ascending order; the first bound is 0."""
    if isinstance(settings, GradedPokeSettings):
        return [
            (0.0, "soft"),
            (settings.soft_threshold, "medium"),
            (settings.rigid_threshold, "rigid"),
        ]
    return [(0.0, "soft"), (settings.rigid_threshold, "rigid")]


def classify(slope: float, thresholds: list[tuple[float, str]]) -> tuple[str, float]:
    """The class of `slope` and its distance (natural log) to the nearest threshold."""
    name = thresholds[0][1]
    for bound, cls in thresholds:
        if slope >= bound:
            name = cls
    bounds = [bound for bound, _ in thresholds if bound > 0.0]
    margin = min(abs(math.log(slope / bound)) for bound in bounds)
    return name, margin


def fit_confidence(fit: StiffnessFit, log_margin: float) -> float:
    """R^2 x sample support x threshold margin, each in [0, 1].

    A slope twice (or half) the threshold gives a margin factor of tanh(1) = 0.76.
    """
    support = fit.n_contact / (fit.n_contact + HALF_CONFIDENT_SAMPLES)
    margin = math.tanh(log_margin / math.log(2.0))
    quality = 1.0 if fit.lower_bound else fit.r2  # a bound has no line to fit
    return float(np.clip(quality * support * margin, 0.0, 1.0))


def press_channels(trace: Trace) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The displacement and force channels, or InvalidReading naming what is missing."""
    try:
        trace.require("displacement", "force")
    except KeyError as exc:
        raise InvalidReading(str(exc.args[0])) from None
    return (
        np.asarray(trace.channels["displacement"], dtype=float),
        np.asarray(trace.channels["force"], dtype=float),
    )


#: Leading samples (50 ms in the simulator, at 2 ms) whose median and spread are the force
#: before anything is touched.
START_SAMPLES = 25


def free_travel_before_contact(displacement: NDArray[np.float64], force: NDArray[np.float64],
                               free_travel: float, s: PokeSettings) -> float:
    """`free_travel`, or less where the force already rose within it, the way contact is
    detected (`contact_force` or `noise_sigmas` deviations over the start, for
    `contact_samples` in a row): the baseline and noise must come from free motion only. A
    press that meets the top in the first half of its travel (the map had it a centimetre
    low) would otherwise take its contact for the baseline, and read no contact."""
    if len(force) <= START_SAMPLES:
        return free_travel
    start = force[:START_SAMPLES]
    level = float(np.median(start))
    spread = float(MAD_TO_SIGMA * np.median(np.abs(start - level)))
    rise = max(s.contact_force, s.noise_sigmas * spread)
    within = displacement <= free_travel
    onset = first_sustained((np.abs(force - level) > rise) & within, s.contact_samples)
    return free_travel if onset is None else float(displacement[max(onset - 1, 0)])


class RigidityConverter:
    """Classifies a press by the stiffness fitted to its contact phase."""

    def __init__(self, settings: PokeSettings) -> None:
        self.settings = settings
        self.labels = type(settings).label_space
        self.thresholds = class_thresholds(settings)

    def convert(self, trace: Trace) -> Label:
        s = self.settings
        displacement, force = press_channels(trace)
        standoff = float(trace.meta.get("standoff", s.standoff))
        fit = stiffness_from_trace(
            displacement,
            force,
            free_travel=free_travel_before_contact(displacement, force, 0.5 * standoff, s),
            contact_force=s.contact_force,
            noise_sigmas=s.noise_sigmas,
            contact_samples=s.contact_samples,
            min_fit_samples=s.min_fit_samples,
            position_resolution=s.position_resolution,
        )
        if not fit.lower_bound and fit.r2 < s.min_r2:
            raise InvalidReading(
                f"the press is not a spring: R^2 {fit.r2:.2f} of its contact line is under "
                f"min_r2 {s.min_r2} (peak {fit.peak_force_n:.2f} N); the surface most likely "
                "slid or tipped away under the tip"
            )
        lean = reaction_lean_deg(trace, fit.contact_index)
        if lean is not None and s.max_reaction_lean_deg is not None \
                and lean > s.max_reaction_lean_deg:
            raise InvalidReading(
                f"the contact force leaned {lean:.0f} deg from the press axis, more than "
                f"max_reaction_lean_deg {s.max_reaction_lean_deg:g}: the tip slid off the "
                f"top onto a side, and its slope ({fit.slope_n_per_m:.0f} N/m) is the arm's "
                "give, not the object's stiffness"
            )
        name, log_margin = classify(fit.slope_n_per_m, self.thresholds)
        confidence = fit_confidence(fit, log_margin)
        log.debug(
            "poke: slope %.1f N/m (R^2 %.3f, %d samples) -> %s, confidence %.2f",
            fit.slope_n_per_m, fit.r2, fit.n_contact, name, confidence,
        )
        return Label(
            value=self.labels.index(name),
            confidence=confidence,
            detail={
                "class": name,
                "slope_n_per_m": fit.slope_n_per_m,
                "contact_index": fit.contact_index,
                "r2": fit.r2,
                "n_contact": fit.n_contact,
                "onset_displacement_m": fit.onset_displacement_m,
                "peak_force_n": fit.peak_force_n,
                "lower_bound": fit.lower_bound,
                "baseline_n": fit.contact.baseline,
                "noise_n": fit.contact.noise,
                "thresholds_n_per_m": [b for b, _ in self.thresholds if b > 0.0],
                "stop_reason": trace.meta.get("stop_reason"),
                "reaction_lean_deg": lean,
            },
        )
