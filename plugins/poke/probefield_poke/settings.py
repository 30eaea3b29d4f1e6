"""The tunables of a poke, validated before any robot moves.

Limits live here rather than in the primitive so a run config can change them per scene
(a fragile object wants a lower force limit) and the run record shows what was used.
"""

from __future__ import annotations

from typing import ClassVar

from pydantic import BaseModel, ConfigDict, Field, model_validator

from probefield_poke.label_spaces import GRADED_RIGIDITY_LABELS, RIGIDITY_LABELS
from probefield_sdk import CategoricalLabels


class PokeSettings(BaseModel):
    """Settings of mode `poke`: two classes split at `rigid_threshold`."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    #: The mode these settings belong to; the primitive stamps it on its traces.
    mode_id: ClassVar[str] = "poke"
    #: The label space the converter indexes into; must match the manifest's.
    label_space: ClassVar[CategoricalLabels] = RIGIDITY_LABELS

    tool: str = Field("poke_tip", min_length=1, description="Tool frame that touches.")
    standoff: float = Field(
        0.05, gt=0.0, le=0.3,
        description="Height (m) of the pre-contact pose above the target; the first half "
        "of it is free motion the converter learns the force noise from.",
    )
    press_speed: float = Field(
        0.01, gt=0.0, le=0.05,
        description="Tool speed (m/s) of the press; slow, so contact is sampled densely and "
        "the controller does not overshoot the force limit.",
    )
    press_from: float = Field(
        0.03, gt=0.0, le=0.3,
        description="Height (m) above the target where the slow press starts; from the "
        "pre-contact pose down to it the tool descends at `descent_speed`. The tip (8 mm "
        "round) meets a surface 8 mm above the target where the map has it right; on the "
        "generated rigidity scenes 99 % of 300 presses met it within 2.7 cm of the target. "
        "A descent that meets something sooner stops and the press starts over from the "
        "full standoff. At or above `standoff`: no descent, the press starts there.",
    )
    descent_speed: float = Field(
        0.03, gt=0.0, le=0.1,
        description="Tool speed (m/s) of the descent to `press_from`: what it saves over "
        "the press speed is seconds of every poke; a stiff surface met at it gives an "
        "impact of about 450 N s/m x speed (13.5 N at 3 cm/s).",
    )
    descent_force: float = Field(
        2.0, gt=0.0,
        description="Contact force (N) that ends the descent early (something is higher "
        "than the map has it).",
    )
    max_depth: float = Field(
        0.02, gt=0.0, le=0.1, description="Furthest travel (m) past the expected surface."
    )
    max_force: float = Field(
        15.0, gt=0.0, le=60.0, description="Contact force (N) that ends the press."
    )
    rigid_threshold: float = Field(
        1000.0, gt=0.0, description="Slope (N/m) at and above which a surface is rigid."
    )
    max_tilt_deg: float = Field(
        20.0, ge=0.0, lt=90.0, description="Largest angle (deg) of a pokeable normal from up."
    )
    max_reaction_lean_deg: float | None = Field(
        35.0, gt=0.0, lt=90.0,
        description="Largest angle (deg) of the contact force from the press axis a press "
        "is kept at. A press along gravity on a top leans the reaction no further than the "
        "top is tilted (friction only tilts it back); one leaning far past `max_tilt_deg` "
        "has slid off a small or curved top onto its side, and its slope is the arm's "
        "compliance, k / tan^2(lean), not the object's (at the SDK's 800 N/m, 1630 N/m at "
        "35 deg, the rigid threshold at 42). Re-converting the 300 presses of ten generated "
        "rigidity scenes changes one: 42 deg on a fixed rigid sphere, read soft, the only "
        "labelled press past 35 deg; the right ones leaned up to 34 deg (a map normal on "
        "a small curved top is off by up to ~15 deg). None: keep every press (a trace "
        "without a wrench is always kept).",
    )
    min_height: float = Field(
        0.005, ge=0.0,
        description="Height (m) above the table a point needs to be poked; the table itself "
        "is labelled by the host.",
    )
    contact_force: float = Field(
        0.3, gt=0.0,
        description="Absolute floor (N) above the free-motion baseline that counts as contact.",
    )
    noise_sigmas: float = Field(
        4.0, gt=0.0, description="Contact needs this many noise deviations above baseline."
    )
    contact_samples: int = Field(
        3, ge=1, description="Consecutive samples above threshold that confirm contact."
    )
    min_fit_samples: int = Field(
        4, ge=3, description="Contact samples needed to fit a slope at all."
    )
    min_r2: float = Field(
        0.5, ge=0.0, lt=1.0,
        description="Least R^2 of the contact line for a press to count as a reading. A "
        "light free object that slides or tips away under the tip builds a force plateau "
        "that then falls or jumps to the table's; the line through that is no stiffness, "
        "and its slope reads soft. Generated rigidity scenes (851 presses): of 24 presses "
        "under R^2 0.5, 21 read a rigid object soft; none fell between 0.5 and 0.7; above "
        "0.7 the class was right but for springs within 10 % of the threshold. 0: keep all.",
    )
    position_resolution: float = Field(
        1e-4, ge=0.0,
        description="Travel (m) during contact below which the tool's measured position "
        "cannot resolve an indentation (a Franka's pose from its joint encoders: about "
        "0.1 mm). A press that builds its force over less travel is reported as at least "
        "peak force / this stiff instead of fitting a slope to noise; 0: always fit.",
    )

    @model_validator(mode="after")
    def _contact_below_limit(self) -> PokeSettings:
        if not self.contact_force < self.max_force:
            raise ValueError(
                f"contact_force ({self.contact_force} N) must be below max_force "
                f"({self.max_force} N), or no press can register contact"
            )
        lean = self.max_reaction_lean_deg
        if lean is not None and lean < self.max_tilt_deg:
            raise ValueError(
                f"max_reaction_lean_deg ({lean}) must be at least max_tilt_deg "
                f"({self.max_tilt_deg}): a press on the steepest admitted top leans that far"
            )
        return self


class GradedPokeSettings(PokeSettings):
    """Settings of mode `poke-graded`: soft below `soft_threshold`, medium up to rigid."""

    mode_id: ClassVar[str] = "poke-graded"
    label_space: ClassVar[CategoricalLabels] = GRADED_RIGIDITY_LABELS

    soft_threshold: float = Field(
        300.0, gt=0.0, description="Slope (N/m) below which a surface is soft, not medium."
    )

    @model_validator(mode="after")
    def _thresholds_ordered(self) -> GradedPokeSettings:
        if not self.soft_threshold < self.rigid_threshold:
            raise ValueError(
                f"soft_threshold ({self.soft_threshold} N/m) must be below rigid_threshold "
                f"({self.rigid_threshold} N/m)"
            )
        return self
