"""The temperature mode's tunables; a run config overrides any of them by name."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class TemperatureSettings(BaseModel):
    """Where to hold the thermometer, how often to read, how much spread to trust."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    standoff_m: float = Field(
        default=0.05, gt=0.0, le=0.2,
        description="Lens-to-surface distance. The thermometer sits beside the probe rod, 3 cm "
        "behind its tip, so 5 cm keeps the tip 2 cm clear; with a 5 degree field of view the "
        "spot is about 4 mm across, well inside one object.",
    )
    readings: int = Field(default=5, ge=1, le=100, description="Readings per interaction.")
    max_view_angle_deg: float = Field(
        default=60.0, gt=0.0, le=90.0,
        description="Largest angle between surface normal and the direction to the camera; "
        "grazing views give poor normals.",
    )
    min_height_m: float = Field(
        default=0.005, ge=0.0, description="Only points this far above the table top."
    )
    spread_c: float = Field(
        default=0.5, gt=0.0,
        description="Reading standard deviation (degC) at which confidence falls to 0.5.",
    )
