"""The tunables of a push, validated before any robot moves.

The slip criteria live here with the motion limits because the online stop and the
offline converter must use the same ones; `slip_criteria()` hands them to both.
"""

from __future__ import annotations

from typing import ClassVar

from pydantic import BaseModel, ConfigDict, Field, model_validator

from probefield_push.label_spaces import STICTION_LABELS
from probefield_push.stiction_estimate import SlipCriteria


class PushSettings(BaseModel):
    """Settings of mode `push`."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    #: The mode these settings belong to; the primitive stamps it on its traces.
    mode_id: ClassVar[str] = "push"

    tool: str = Field("push_tip", min_length=1, description="Tool frame that pushes.")
    standoff: float = Field(
        0.03, gt=0.0, le=0.2,
        description="Horizontal distance (m) of the pre-contact pose from the face; the first "
        "half of it is free motion the converter learns the force noise from.",
    )
    tool_pitch_deg: float = Field(
        45.0, ge=0.0, le=80.0,
        description="Downward tilt of the tool axis from the horizontal push direction (deg).",
    )
    push_speed: float = Field(
        0.005, gt=0.0, le=0.05,
        description="Tool speed (m/s); slow, so the force builds up quasi-statically and the "
        "object is not knocked over.",
    )
    max_travel: float = Field(
        0.03, gt=0.0, le=0.15,
        description="Furthest travel (m) past the face; a push that slides stops long before.",
    )
    max_force: float = Field(
        20.0, gt=0.0, le=STICTION_LABELS.maximum,
        description="Contact force (N) that ends the push; the stiction must lie below it.",
    )
    contact_force: float = Field(
        0.08, gt=0.0,
        description="Absolute floor (N) above the free-motion baseline that counts as contact; "
        "below the lightest stiction to be measured.",
    )
    touch_force: float = Field(
        0.15, gt=0.0,
        description="Force (N) that ends the approach: the push proper then starts from rest "
        "in contact, so the arm's momentum at impact is not mistaken for stiction.",
    )
    noise_sigmas: float = Field(
        4.0, gt=0.0, description="Contact and drops need this many noise deviations."
    )
    contact_samples: int = Field(
        3, ge=1, description="Consecutive samples above threshold that confirm contact."
    )
    drop_fraction: float = Field(
        0.15, gt=0.0, lt=1.0,
        description="Fall below the running peak, as a fraction of it, that means sliding.",
    )
    min_drop: float = Field(0.1, ge=0.0, description="Smallest fall (N) that means sliding.")
    drop_samples: int = Field(
        5, ge=1, description="Consecutive fallen samples that confirm the object slid."
    )
    min_rise_samples: int = Field(
        8, ge=0, description="Samples the force must build up over after contact before a "
        "fall counts as sliding; a faster spike is the tool's jolt."
    )
    slide_travel: float = Field(
        0.004, gt=0.0,
        description="Tool travel (m) at a flat force that means the object moves with it.",
    )
    rise_tolerance: float = Field(
        0.03, ge=0.0,
        description="Relative force rise over `slide_travel` still counted as flat.",
    )
    max_tilt_deg: float = Field(
        20.0, ge=0.0, lt=90.0,
        description="Largest angle (deg) of a pushable normal from the horizontal.",
    )
    min_height: float = Field(
        0.01, ge=0.0,
        description="Lowest contact (m) above the table: the tool must clear the table top.",
    )
    max_height: float = Field(
        0.15, gt=0.0,
        description="Highest contact (m) above the table: pushing high tips objects over.",
    )
    min_view_cos: float = Field(
        0.1, ge=0.0, lt=1.0,
        description="Cosine between the normal and the direction to the camera a face needs; "
        "faces seen edge-on have unreliable normals and unobserved space in front.",
    )

    edge_margin: float = Field(
        0.02, ge=0.0, le=0.1,
        description="Distance (m) the face must go on past the contact on both sides: the "
        "tip must not slip off the end, and a field renders a box's corner rounded, so its "
        "normal turns over the last centimetre or two. 0 turns the check off.",
    )
    max_normal_turn_deg: float = Field(
        15.0, gt=0.0, lt=90.0,
        description="Largest angle (deg) between the contact's horizontal normal and the mean "
        "of its face's within `edge_margin`; a larger one is a corner the push would cross "
        "at a slant.",
    )

    @model_validator(mode="after")
    def _consistent(self) -> PushSettings:
        if not self.contact_force < self.max_force:
            raise ValueError(
                f"contact_force ({self.contact_force} N) must be below max_force "
                f"({self.max_force} N)"
            )
        if not self.min_height < self.max_height:
            raise ValueError(
                f"min_height ({self.min_height} m) must be below max_height ({self.max_height} m)"
            )
        if not self.slide_travel < self.max_travel:
            raise ValueError(
                f"slide_travel ({self.slide_travel} m) must be below max_travel "
                f"({self.max_travel} m), or a sliding object could never be recognised"
            )
        return self

    def slip_criteria(self) -> SlipCriteria:
        return SlipCriteria(
            contact_force=self.contact_force,
            noise_sigmas=self.noise_sigmas,
            contact_samples=self.contact_samples,
            drop_fraction=self.drop_fraction,
            min_drop=self.min_drop,
            drop_samples=self.drop_samples,
            min_rise_samples=self.min_rise_samples,
            slide_travel=self.slide_travel,
            rise_tolerance=self.rise_tolerance,
        )
