"""The host's guard around a mode's sensor: a read that hangs or returns garbage becomes a
recorded failure instead of a stuck run or a label made from NaN.

The host (and the test kit, so a mode author sees what the host will do) hands the
primitive a `GuardedSensor` in place of the mode's own sensor:

- a read that does not return within the mode's `sensor_timeout_s` raises `SensorTimeout`
  (reason `timeout`);
- a reading that is not numeric, not of `spec.shape` or not finite raises `InvalidReading`
  (reason `invalid_reading`);
- whatever else the sensor raises passes through unchanged (a `SensorFault` keeps its own
  reason), and `raised(exc)` tells the host the sensor raised it, so a bug in a sensor is
  recorded as `sensor_error` rather than blamed on the primitive.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from probefield_sdk.errors import InvalidReading, SensorTimeout
from probefield_sdk.geometry import FloatArray
from probefield_sdk.manifest import DEFAULT_SENSOR_TIMEOUT_S
from probefield_sdk.parts import ReadingSpec, Sensor
from probefield_sdk.robot import RobotContext


@dataclass
class _Read:
    """One read in flight: its worker sets `done` once it has a value or an exception."""

    done: threading.Event = field(default_factory=threading.Event)
    value: Any = None
    error: BaseException | None = None


class GuardedSensor:
    """A mode's sensor with a time limit and a check of what it returns.

    Each read runs in a daemon worker thread of its own, and the caller waits at most
    `timeout_s` for it. A read that overruns is abandoned, not stopped (Python cannot stop
    a thread): its worker may finish later, and what it returns is dropped. The next read
    starts a fresh worker, so it is never queued behind a hung one; a sensor whose driver
    holds a lock while it hangs will, of course, still be hung on the next read, and time
    out again. `abandoned` counts the reads given up on.
    """

    def __init__(self, sensor: Sensor, timeout_s: float = DEFAULT_SENSOR_TIMEOUT_S,
                 mode_id: str = "") -> None:
        if not timeout_s > 0:
            raise ValueError(f"sensor timeout must be positive (s), got {timeout_s}")
        self.sensor = sensor
        self.timeout_s = float(timeout_s)
        self.mode_id = mode_id
        self.abandoned = 0
        self._raised: BaseException | None = None

    @classmethod
    def for_mode(cls, parts: Any) -> GuardedSensor:
        """The guard the host puts around the sensor of `parts` (a `ModeParts`), with the
        manifest's `sensor_timeout_s`."""
        return cls(parts.sensor, parts.manifest.sensor_timeout_s, parts.manifest.id)

    @property
    def spec(self) -> ReadingSpec:
        return self.sensor.spec

    def raised(self, exc: BaseException) -> bool:
        """Whether `exc` is what the sensor itself raised on the last failed read."""
        return exc is self._raised

    def read(self, robot: RobotContext) -> FloatArray:
        """The sensor's reading, checked against its spec; raises as the module says."""
        pending = _Read()

        def work() -> None:
            try:
                pending.value = self.sensor.read(robot)
            except BaseException as exc:  # handed to the caller, whatever it is
                pending.error = exc
            finally:
                pending.done.set()

        name = f"probefield-sensor-{self.mode_id or self.spec.name}"
        threading.Thread(target=work, name=name, daemon=True).start()
        if not pending.done.wait(self.timeout_s):
            self.abandoned += 1
            raise SensorTimeout(
                f"sensor {self.spec.name!r} of mode {self.mode_id!r} did not answer within "
                f"{self.timeout_s:g} s (the manifest's sensor_timeout_s); the read was "
                "abandoned"
            )
        if pending.error is not None:
            self._raised = pending.error
            raise pending.error
        return checked_reading(self.spec, pending.value, self.mode_id)


def checked_reading(spec: ReadingSpec, value: Any, mode_id: str = "") -> FloatArray:
    """`value` as a float array of `spec.shape` with only finite numbers, or InvalidReading."""
    whose = f"sensor {spec.name!r}" + (f" of mode {mode_id!r}" if mode_id else "")
    try:
        reading = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidReading(f"{whose} returned {type(value).__name__} {value!r:.80}, not "
                             "numbers") from None
    if reading.shape != tuple(spec.shape):
        raise InvalidReading(f"{whose} returned shape {reading.shape}, its spec declares "
                             f"{tuple(spec.shape)}")
    if not np.all(np.isfinite(reading)):
        bad = int(np.count_nonzero(~np.isfinite(reading)))
        raise InvalidReading(f"{whose} returned {bad} NaN/inf value(s) of {reading.size}")
    return reading
