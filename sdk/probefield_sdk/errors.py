"""Failures a mode reports; the host records them and carries on with the run.

Raising one of these from a primitive, sensor or converter marks the interaction failed
with its reason, masks the point so it is not tried again, and keeps the run going.
"""

from __future__ import annotations

from typing import Any


class InteractionFailed(Exception):
    """Base of every recoverable interaction failure; `reason` is a short machine tag."""

    reason = "failed"

    def __init__(self, message: str, *, reason: str | None = None) -> None:
        super().__init__(message)
        if reason is not None:
            self.reason = reason


class MotionFailed(InteractionFailed):
    """The robot could not get there: no IK solution, a collision, a workspace limit."""

    reason = "motion"


class SensorFault(InteractionFailed):
    """The reading cannot be trusted."""

    reason = "sensor_fault"


class NoContact(SensorFault):
    """A guarded move reached its travel limit without touching anything."""

    reason = "no_contact"


class SaturatedReading(SensorFault):
    """The sensor hit the end of its range, so the true value is unknown."""

    reason = "saturated"


class SensorTimeout(SensorFault):
    """The sensor did not answer in time."""

    reason = "timeout"


class InvalidReading(SensorFault):
    """NaN, infinite or wrongly shaped data."""

    reason = "invalid_reading"


def validation_problems(exc: Any, top: str = "(top level)") -> str:
    """A pydantic ValidationError as `field.path: message; ...`, the one way the SDK names
    what is wrong in a manifest or a mode's settings (`top` where an error has no field)."""
    return "; ".join(f"{'.'.join(str(p) for p in err['loc']) or top}: {err['msg']}"
                     for err in exc.errors())
