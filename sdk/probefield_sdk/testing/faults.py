"""Faults injected into a mode's parts, to see what the host makes of each.

`FaultInjector(name).wrap(parts)` returns the mode's parts with one fault armed for one
interaction (`on_interaction`, counted by primitive executions; None: every interaction).
The wrapped parts go where the real ones would: the conformance kit runs them with the
host's own `perform` on the fake robot, `benchmarks/fault_matrix.py` in a simulated run.
Outside the armed interaction every wrapper defers to the real part.

Each fault is a `Fault` with the reason the host must record for it (`FAULTS`). A hung
sensor waits on an event (never on the robot) until `release()`, so an abandoned read
never touches the robot after the host has given up on it.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from probefield_sdk.errors import SensorFault
from probefield_sdk.geometry import FloatArray, InteractionTarget, Pose
from probefield_sdk.manifest import CategoricalLabels
from probefield_sdk.mode_parts import ModeParts
from probefield_sdk.parts import Label, LabelConverter, Primitive, Sensor, Trace
from probefield_sdk.robot import GuardedMove, MotionTrace, RobotContext

#: Where in a primitive the mid-motion fault raises: when its first guarded move returns
#: (the tool at or in the surface), or, for a primitive that makes none, its first move_to.
MidMotion = Literal["guarded_move", "move_to"]


@dataclass(frozen=True)
class Fault:
    """One way a part can go wrong, and the reason the host must record for it."""

    name: str
    part: Literal["sensor", "converter", "primitive"]
    what: str
    reason: str


FAULTS: dict[str, Fault] = {f.name: f for f in (
    Fault("sensor_fault", "sensor", "the sensor raises SensorFault", "sensor_fault"),
    Fault("sensor_raises", "sensor", "the sensor raises OSError (a driver bug)",
          "sensor_error"),
    Fault("sensor_hangs", "sensor", "a read never returns", "timeout"),
    Fault("sensor_nan", "sensor", "a reading holds NaN", "invalid_reading"),
    Fault("sensor_wrong_shape", "sensor", "a reading has one value too many",
          "invalid_reading"),
    Fault("converter_raises", "converter", "the converter raises RuntimeError",
          "converter_error"),
    Fault("label_outside_space", "converter", "the label is outside the label space",
          "invalid_label"),
    Fault("nan_confidence", "converter", "the label's confidence is NaN", "invalid_label"),
    Fault("primitive_raises_mid_motion", "primitive",
          "the primitive raises RuntimeError after the arm moved", "primitive_error"),
)}


class FaultInjector:
    """Arms fault `name` for interaction `on_interaction` of the parts it wraps."""

    def __init__(self, name: str, *, on_interaction: int | None = 1,
                 mid_motion: MidMotion = "guarded_move") -> None:
        if name not in FAULTS:
            raise ValueError(f"unknown fault {name!r}; known: {', '.join(FAULTS)}")
        self.fault = FAULTS[name]
        self.on_interaction = on_interaction
        self.mid_motion = mid_motion
        #: Primitive executions so far, and how often the fault went off.
        self.executions = 0
        self.fired = 0
        self._release = threading.Event()

    @property
    def armed(self) -> bool:
        return self.on_interaction is None or self.executions == self.on_interaction

    def fires(self, part: str) -> bool:
        """Whether `part` is to misbehave now (and count it)."""
        if self.fault.part != part or not self.armed:
            return False
        self.fired += 1
        return True

    def release(self) -> None:
        """Let hung reads return (they give NaN, which nobody reads any more)."""
        self._release.set()

    def wrap(self, parts: ModeParts) -> ModeParts:
        """The mode's parts with this fault armed; feasibility is left as it is."""
        return replace(parts, sensor=_FaultySensor(parts.sensor, self),
                       primitive=_FaultyPrimitive(parts.primitive, self),
                       converter=_FaultyConverter(parts.converter, parts, self))

    def hang(self) -> None:
        self._release.wait()


class _Delegating:
    """Passes every attribute it does not define to the real part (`approach_pose`...)."""

    def __init__(self, inner: Any, injector: FaultInjector) -> None:
        self.inner = inner
        self.injector = injector

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


class _FaultySensor(_Delegating):
    inner: Sensor

    @property
    def spec(self) -> Any:
        return self.inner.spec

    def read(self, robot: RobotContext) -> FloatArray:
        injector = self.injector
        if not injector.fires("sensor"):
            return self.inner.read(robot)
        name = injector.fault.name
        if name == "sensor_fault":
            raise SensorFault("injected: the sensor reports it cannot be trusted")
        if name == "sensor_raises":
            raise OSError("injected: the sensor's driver lost its device")
        if name == "sensor_hangs":
            injector.hang()
            return np.full(self.spec.shape, np.nan)
        reading = np.array(self.inner.read(robot), dtype=float)
        if name == "sensor_nan":
            reading.flat[0] = np.nan
            return reading
        return np.append(reading.ravel(), 0.0)  # sensor_wrong_shape


class _FaultyPrimitive(_Delegating):
    inner: Primitive

    def execute(self, robot: RobotContext, target: InteractionTarget, sensor: Sensor) -> Trace:
        injector = self.injector
        injector.executions += 1
        if injector.fires("primitive"):
            robot = _MidMotionRobot(robot, injector.mid_motion)
        return self.inner.execute(robot, target, sensor)


class _FaultyConverter(_Delegating):
    inner: LabelConverter

    def __init__(self, inner: LabelConverter, parts: ModeParts,
                 injector: FaultInjector) -> None:
        super().__init__(inner, injector)
        self.space = parts.manifest.label_space

    def convert(self, trace: Trace) -> Label:
        injector = self.injector
        if not injector.fires("converter"):
            return self.inner.convert(trace)
        name = injector.fault.name
        if name == "converter_raises":
            raise RuntimeError("injected: the converter's fit failed")
        space = self.space
        categorical = isinstance(space, CategoricalLabels)
        if name == "label_outside_space":
            if categorical:
                return Label(len(space.classes), 1.0, {"injected": name})
            return Label(space.maximum + (space.maximum - space.minimum), 1.0,
                         {"injected": name})
        valid: int | float = 0 if categorical else space.minimum
        return Label(valid, math.nan, {"injected": name})  # nan_confidence


class _MidMotionRobot:
    """The robot, raising once its first guarded move (or move_to) has returned: the
    primitive then raises with the arm where that motion left it."""

    def __init__(self, robot: RobotContext, after: MidMotion) -> None:
        self.robot = robot
        self.after = after
        self.raised = False

    def __getattr__(self, name: str) -> Any:
        return getattr(self.robot, name)

    @property
    def capabilities(self) -> frozenset[str]:
        return self.robot.capabilities

    def _maybe_raise(self, motion: str) -> None:
        if motion == self.after and not self.raised:
            self.raised = True
            raise RuntimeError(f"injected: the primitive raised right after its first "
                               f"{motion}, with the arm where it left it")

    def move_to(self, pose: Pose, *, tool: str) -> None:
        self.robot.move_to(pose, tool=tool)
        self._maybe_raise("move_to")

    def guarded_move(self, move: GuardedMove) -> MotionTrace:
        trace = self.robot.guarded_move(move)
        self._maybe_raise("guarded_move")
        return trace
