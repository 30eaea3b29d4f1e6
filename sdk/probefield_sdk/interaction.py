"""One interaction as the host runs it: primitive, converter, label check, and the reason
recorded when any of them fails.

The host's loop and the test kit's conformance checks both call `perform`, so what a mode
author sees the kit make of a fault is what a run will record. Every fault of a part is a
failed interaction with a reason, never the end of the run:

    reason             when
    <its reason>       a part raised an `InteractionFailed` (a `SensorFault`: `timeout`,
                       `invalid_reading`, `no_contact`, ...; a `MotionFailed`: `collision`...)
    sensor_error       the sensor raised anything else (its traceback is kept)
    primitive_error    the primitive raised anything else, or returned no `Trace`
    converter_error    the converter raised anything else
    invalid_label      the converter's label is not in the label space (a class index out of
                       range, a value out of bounds, a NaN value or confidence)

Exceptions in `fatal` (the host's "the robot is gone") and anything not an `Exception`
(Ctrl-C) pass through.
"""

from __future__ import annotations

import logging
import traceback
from dataclasses import dataclass, replace

from probefield_sdk.errors import InteractionFailed
from probefield_sdk.geometry import InteractionTarget
from probefield_sdk.mode_parts import ModeParts
from probefield_sdk.parts import Label, Trace, check_label
from probefield_sdk.robot import RobotContext
from probefield_sdk.sensor_guard import GuardedSensor

log = logging.getLogger(__name__)


@dataclass
class InteractionResult:
    """What one interaction gave: its trace, its label, or why it failed."""

    trace: Trace | None = None
    label: Label | None = None
    #: (reason, message) when it failed; then `label` is None.
    failure: tuple[str, str] | None = None
    #: The traceback of a part that raised something other than `InteractionFailed`.
    traceback: str | None = None

    @property
    def reason(self) -> str | None:
        return self.failure[0] if self.failure else None


def perform(parts: ModeParts, sensor: GuardedSensor, robot: RobotContext,
            target: InteractionTarget, *,
            fatal: tuple[type[BaseException], ...] = ()) -> InteractionResult:
    """Run the primitive on `target` with the guarded `sensor`, convert its trace, check the
    label; a failure of any part is the result's `failure`."""
    mode_id = parts.manifest.id
    result = InteractionResult()
    try:
        trace = parts.primitive.execute(robot, target, sensor)
    except fatal:
        raise
    except InteractionFailed as exc:
        return _failed(result, exc)
    except Exception as exc:
        return _raised(result, mode_id, "sensor" if sensor.raised(exc) else "primitive", exc)
    if not isinstance(trace, Trace):
        result.failure = ("primitive_error", f"the primitive of mode {mode_id!r} returned "
                          f"{type(trace).__name__}, not a Trace; fix the mode")
        return result
    # the host says which mode a trace is of: a primitive may serve several modes
    result.trace = replace(trace, mode=mode_id)
    try:
        label = parts.converter.convert(result.trace)
    except fatal:
        raise
    except InteractionFailed as exc:
        return _failed(result, exc)
    except Exception as exc:
        return _raised(result, mode_id, "converter", exc)
    try:
        if not isinstance(label, Label):
            raise ValueError(f"the converter returned {type(label).__name__}, not a Label")
        check_label(parts.manifest.label_space, label)
    except (ValueError, TypeError) as exc:
        log.warning("mode %r: invalid label (recorded; the run goes on): %s", mode_id, exc)
        result.failure = ("invalid_label", f"mode {mode_id!r}: {exc}")
        return result
    result.label = label
    return result


def _failed(result: InteractionResult, exc: InteractionFailed) -> InteractionResult:
    result.failure = (exc.reason, str(exc))
    return result


def _raised(result: InteractionResult, mode_id: str, part: str,
            exc: Exception) -> InteractionResult:
    """The failure of a part that raised, with its traceback for the record."""
    log.error("mode %r: its %s raised %s: %s (recorded; the run goes on)", mode_id, part,
              type(exc).__name__, exc)
    result.failure = (f"{part}_error", f"the {part} of mode {mode_id!r} raised "
                      f"{type(exc).__name__}: {exc}; fix the mode (its traceback is in the "
                      "record)")
    result.traceback = "".join(traceback.format_exception(exc))
    return result

