"""The conformance kit's fault matrix: the mode run under every fault of `FAULTS`, through
the host's own `perform` and sensor guard, on a fresh fake robot each time.

For each fault the kit checks what a run would record: the interaction fails with the
fault's reason (no label slips through from a NaN reading or a hung sensor), and the next
interaction, with the same guarded sensor, labels again (a hung read does not block it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from probefield_sdk.geometry import InteractionTarget
from probefield_sdk.interaction import InteractionResult, perform
from probefield_sdk.mode_parts import ModeParts
from probefield_sdk.robot import GuardedMove, MotionTrace
from probefield_sdk.sensor_guard import GuardedSensor
from probefield_sdk.testing.faults import FAULTS, FaultInjector, MidMotion

#: The sensor timeout (s) the kit's hang uses: it checks the guard, not the manifest's
#: figure, and must not wait `sensor_timeout_s` (10 s by default) for every mode.
KIT_TIMEOUT_S = 0.2


@dataclass
class FaultOutcome:
    """What the host made of one injected fault, and of the interaction after it."""

    fault: str
    expected: str
    faulty: InteractionResult
    after: InteractionResult

    @property
    def recorded(self) -> bool:
        return self.faulty.label is None and self.faulty.reason == self.expected

    def describe(self) -> str:
        got = (f"labelled {self.faulty.label.value!r}" if self.faulty.label is not None
               else f"failed {self.faulty.reason}: {self.faulty.failure[1]}"
               if self.faulty.failure else "no outcome")
        return f"{self.fault}: expected {self.expected}, {got}"


@dataclass
class DryRun:
    """A clean interaction, watched: what the fault checks need to know of the mode."""

    result: InteractionResult
    #: Where the mid-motion fault goes: `guarded_move` for a primitive that makes one (a
    #: contact mode), `move_to` for one that only moves there (a hovering sensor).
    mid_motion: MidMotion
    #: Reads through the sensor the primitive was given, and reads of the robot's sensors
    #: the primitive made itself, past the host's guard.
    sensor_reads: int = 0
    direct_reads: int = 0


class _Watched:
    """The robot and sensor of a dry run, counting guarded moves and reads."""

    def __init__(self, robot: Any, sensor: Any) -> None:
        self.robot, self.sensor = robot, sensor
        self.guarded_moves = self.sensor_reads = self.direct_reads = 0
        self._in_sensor = False

    # the sensor's side
    @property
    def spec(self) -> Any:
        return self.sensor.spec

    def read(self, robot: Any) -> Any:
        self.sensor_reads += 1
        self._in_sensor = True
        try:
            return self.sensor.read(robot)
        finally:
            self._in_sensor = False

    # the robot's side
    def __getattr__(self, name: str) -> Any:
        return getattr(self.robot, name)

    @property
    def capabilities(self) -> frozenset[str]:
        return self.robot.capabilities

    def guarded_move(self, move: GuardedMove) -> MotionTrace:
        self.guarded_moves += 1
        return self.robot.guarded_move(move)

    def read_wrench(self) -> Any:
        self.direct_reads += not self._in_sensor
        return self.robot.read_wrench()

    def read_sensor(self, name: str) -> Any:
        self.direct_reads += not self._in_sensor
        return self.robot.read_sensor(name)


def dry_run(parts: ModeParts, target: InteractionTarget, robot: Callable[[], Any]) -> DryRun:
    """One clean interaction on `robot()`, watched."""
    watched = _Watched(robot(), parts.sensor)
    guard = GuardedSensor(watched, parts.manifest.sensor_timeout_s, parts.manifest.id)
    result = perform(parts, guard, watched, target)
    return DryRun(result, "guarded_move" if watched.guarded_moves else "move_to",
                  watched.sensor_reads, watched.direct_reads)


def run_fault(parts: ModeParts, fault: str, target: InteractionTarget,
              robot: Callable[[], Any], mid_motion: MidMotion) -> FaultOutcome:
    """Interaction 1 with `fault`, interaction 2 without, as a run would have them."""
    injector = FaultInjector(fault, on_interaction=1, mid_motion=mid_motion)
    faulty = injector.wrap(parts)
    timeout = KIT_TIMEOUT_S if fault == "sensor_hangs" else parts.manifest.sensor_timeout_s
    sensor = GuardedSensor(faulty.sensor, timeout, parts.manifest.id)
    try:
        first = perform(faulty, sensor, robot(), target)
        second = perform(faulty, sensor, robot(), target)
    finally:
        injector.release()
    assert injector.fired, (
        f"mode {parts.manifest.id!r}: fault {fault!r} never went off: the "
        f"{FAULTS[fault].part} was not used in the interaction"
    )
    return FaultOutcome(fault, FAULTS[fault].reason, first, second)


def check_faults(parts: ModeParts, target: InteractionTarget, robot: Callable[[], Any],
                 watched: DryRun | None = None) -> dict[str, FaultOutcome]:
    """Every fault of `FAULTS` on a fresh `robot()` at `target`, where the mode labels;
    an AssertionError names the faults the host would not record as expected.

    `watched` (a `dry_run`, made here when not given) says where the mid-motion fault goes
    and whether the primitive reads its sensor: the sensor faults are left out for one
    that never does (its measurement is the guarded move's own trace), and one that reads
    the robot's sensors itself, past the guard, fails."""
    mode_id = parts.manifest.id
    watched = watched or dry_run(parts, target, robot)
    assert watched.result.label is not None, (
        f"mode {mode_id!r}: the fault checks need a surface it labels, got "
        f"{watched.result.failure}"
    )
    assert not watched.direct_reads, (
        f"mode {mode_id!r}: the primitive read the robot's sensors itself "
        f"({watched.direct_reads} reads past the `sensor` it is given): the host guards only "
        "that sensor (time limit, shape, NaN), so read through it"
    )
    names = [n for n, f in FAULTS.items() if f.part != "sensor" or watched.sensor_reads]
    outcomes = {n: run_fault(parts, n, target, robot, watched.mid_motion) for n in names}
    wrong = [o.describe() for o in outcomes.values() if not o.recorded]
    assert not wrong, (
        f"mode {mode_id!r}: the host would not record these faults as it should: "
        + "; ".join(wrong)
        + ". A part must let a fault propagate (raise an InteractionFailed of its own or "
        "let the sensor's exception through), not label around it"
    )
    stuck = [f"{o.fault}: {o.after.failure}" for o in outcomes.values() if o.after.label is None]
    assert not stuck, (
        f"mode {mode_id!r}: after these faults the next interaction gave no label: "
        + "; ".join(stuck)
    )
    return outcomes
