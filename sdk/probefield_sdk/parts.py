"""The four runtime parts of a mode and the data that flows between them.

    target --primitive(robot, sensor)--> Trace --converter--> Label
    SurfaceMaps --feasibility--> per-pixel bool mask

Each manifest reference names a factory (usually the class itself) that the host calls
with the mode's settings object, so one package can ship several tunings of a part.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from pydantic import BaseModel, ConfigDict

from probefield_sdk.geometry import BoolArray, FloatArray, InteractionTarget, Pose, SurfaceMaps
from probefield_sdk.manifest import CategoricalLabels, ContinuousLabels
from probefield_sdk.robot import RobotContext


class NoSettings(BaseModel):
    """Settings of a mode that has no tunables."""

    model_config = ConfigDict(extra="forbid")


@dataclass(frozen=True)
class ReadingSpec:
    """What a sensor returns, declared without hardware attached."""

    name: str
    shape: tuple[int, ...]
    unit: str
    description: str = ""
    channels: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.channels is not None and len(self.channels) != int(np.prod(self.shape)):
            raise ValueError(
                f"ReadingSpec {self.name!r}: {len(self.channels)} channel names for shape "
                f"{self.shape}"
            )


@dataclass
class Trace:
    """The raw record of one interaction, kept whole in the run record.

    `channels` holds arrays by name, `units` their units; `meta` holds scalars and strings
    (stop reason, tool, timings). Converters read only the trace, so a recorded trace can
    be re-labelled later with another converter.

    `mode` is the id of the mode the trace was taken under. The host sets it after the
    primitive returns (whatever the primitive wrote is replaced), because a primitive only
    receives its settings and the same primitive may serve several modes (`poke` and
    `poke-graded`, or a shared part). A primitive may leave it empty.
    """

    mode: str = ""
    channels: dict[str, FloatArray] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def add(self, name: str, values: FloatArray, unit: str) -> None:
        self.channels[name] = np.asarray(values, dtype=float)
        self.units[name] = unit

    def require(self, *names: str) -> None:
        """Raise KeyError naming the missing channels, so converter bugs read clearly."""
        missing = [n for n in names if n not in self.channels]
        if missing:
            raise KeyError(
                f"trace of mode {self.mode!r} lacks channels {missing}; has {sorted(self.channels)}"
            )

    def summary(self) -> dict[str, Any]:
        """Small JSON-able digest (shape, range, unit per channel) for logs and records."""
        out: dict[str, Any] = {"meta": dict(self.meta)}
        for name, values in self.channels.items():
            finite = values[np.isfinite(values)] if values.size else values
            out[name] = {
                "shape": list(values.shape),
                "unit": self.units.get(name, ""),
                "min": float(finite.min()) if finite.size else None,
                "max": float(finite.max()) if finite.size else None,
            }
        return out


@dataclass(frozen=True)
class Label:
    """A measurement turned into a training target for the field.

    `value` is a class index for categorical spaces, a number in the space's unit for
    continuous ones. `confidence` in [0, 1] weights the label's loss. `detail` carries the
    intermediate quantities (fitted slope, peak force) worth showing a person.
    """

    value: int | float
    confidence: float = 1.0
    detail: dict[str, Any] = field(default_factory=dict)


def check_label(space: CategoricalLabels | ContinuousLabels, label: Label) -> None:
    """Raise ValueError when `label` is not a valid member of `space`."""
    if not (0.0 <= float(label.confidence) <= 1.0) or math.isnan(float(label.confidence)):
        raise ValueError(f"label confidence {label.confidence!r} is outside [0, 1]")
    if isinstance(space, CategoricalLabels):
        if isinstance(label.value, bool) or not isinstance(label.value, (int, np.integer)):
            raise ValueError(f"categorical label value must be a class index, got {label.value!r}")
        if not 0 <= int(label.value) < len(space.classes):
            raise ValueError(
                f"class index {label.value} is outside 0..{len(space.classes) - 1} "
                f"({space.classes})"
            )
        return
    value = float(label.value)
    if not math.isfinite(value) or not space.contains(value):
        raise ValueError(
            f"value {label.value!r} {space.unit} is outside [{space.minimum}, {space.maximum}]"
        )


@runtime_checkable
class Sensor(Protocol):
    """Reads one measurement from the robot; declares its reading up front."""

    spec: ReadingSpec

    def read(self, robot: RobotContext) -> FloatArray:
        """One reading shaped `spec.shape`; raises SensorFault when it cannot be trusted."""
        ...


@runtime_checkable
class Primitive(Protocol):
    """Approach and act at a target (and back off, for a primitive that touches); returns
    everything it recorded. The host's next transfer leaves from where it left the arm."""

    def execute(self, robot: RobotContext, target: InteractionTarget, sensor: Sensor) -> Trace:
        ...


@runtime_checkable
class ApproachingPrimitive(Primitive, Protocol):
    """A primitive that says where it will first put which tool (api 1.1, optional).

    The host checks IK and a collision-free transfer to that pose for every candidate
    pixel before choosing one, so the robot is not sent to targets the primitive cannot
    reach. Primitives without it are checked at 5 cm along the normal with `poke_tip`.
    """

    def approach_pose(self, target: InteractionTarget) -> tuple[Pose, str]:
        """(first tool pose of `execute`, the tool frame it names)."""
        ...


@runtime_checkable
class FeasibilityRule(Protocol):
    """Which pixels of a view this mode could act on, vectorised over the image."""

    def __call__(self, maps: SurfaceMaps) -> BoolArray:
        ...


@runtime_checkable
class LabelConverter(Protocol):
    """Turns a raw trace into a label; raises SensorFault when the trace is unusable."""

    def convert(self, trace: Trace) -> Label:
        ...
