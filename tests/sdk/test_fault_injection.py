"""Faults of a mode's parts: the sensor guard, the host's reasons, and the kit that shows a
mode author what a run will record for each.

The matrix itself runs for every built-in mode and the temperature example through their
`ModeConformance` classes (tests/modes); here: the guard, the reasons, and that the kit
fails a mode that labels around a fault.
"""

from __future__ import annotations

import re
import threading
import time

import numpy as np
import pytest

from probefield_poke import POKE_PARTS
from probefield_poke.label_spaces import RIGIDITY_LABELS
from probefield_sdk import (
    API_VERSION,
    InteractionTarget,
    InvalidReading,
    Label,
    ModeManifest,
    NoContact,
    ReadingSpec,
    SensorTimeout,
)
from probefield_sdk.interaction import perform
from probefield_sdk.manifest import DEFAULT_SENSOR_TIMEOUT_S
from probefield_sdk.mode_parts import build_mode
from probefield_sdk.registry import ModeRegistry
from probefield_sdk.sensor_guard import GuardedSensor
from probefield_sdk.testing import FAULTS, FakeRobot, FaultInjector, assert_mode_conforms
from probefield_sdk.testing.conformance import register_for_test

SPEC = ReadingSpec("probe", (3,), "V")


class _Sensor:
    spec = SPEC

    def __init__(self, answer=(1.0, 2.0, 3.0), hang: threading.Event | None = None) -> None:
        self.answer = answer
        self.hang = hang
        self.reads = 0

    def read(self, robot):
        self.reads += 1
        if self.hang is not None and self.reads == 1:
            self.hang.wait()
        if isinstance(self.answer, BaseException):
            raise self.answer
        return self.answer


def test_a_hung_read_times_out_and_the_next_read_is_not_blocked_by_it():
    release = threading.Event()
    guard = GuardedSensor(_Sensor(hang=release), timeout_s=0.1, mode_id="probe-mode")
    started = time.perf_counter()
    with pytest.raises(SensorTimeout, match=r"'probe-mode' did not answer within 0.1 s") as err:
        guard.read(None)
    assert err.value.reason == "timeout"
    assert time.perf_counter() - started < 1.0
    # the first read is still hung in its worker; the next one answers at once
    assert guard.read(None).tolist() == [1.0, 2.0, 3.0]
    assert guard.abandoned == 1
    release.set()


@pytest.mark.parametrize(("answer", "words"), [
    ((1.0, 2.0), "shape (2,), its spec declares (3,)"),
    ([[1.0, 2.0, 3.0]], "shape (1, 3), its spec declares (3,)"),
    ((1.0, np.nan, 3.0), "1 NaN/inf value(s) of 3"),
    ((np.inf, 0.0, 0.0), "1 NaN/inf value(s) of 3"),
    ("volts", "not numbers"),
    (None, "returned shape ()"),
])
def test_a_reading_of_the_wrong_shape_or_not_finite_is_invalid(answer, words):
    with pytest.raises(InvalidReading, match=re.escape(words)) as err:
        GuardedSensor(_Sensor(answer)).read(None)
    assert err.value.reason == "invalid_reading"


def test_what_a_sensor_raises_passes_through_and_is_known_as_the_sensors():
    fault, bug = NoContact("nothing there"), OSError("usb gone")
    for exc in (fault, bug):
        guard = GuardedSensor(_Sensor(exc))
        with pytest.raises(type(exc)) as err:
            guard.read(None)
        assert err.value is exc and guard.raised(exc)
        assert not guard.raised(RuntimeError("the primitive's own"))


def test_a_guard_refuses_a_timeout_that_is_not_positive():
    with pytest.raises(ValueError, match="positive"):
        GuardedSensor(_Sensor(), timeout_s=0)


def _poke_manifest(**changes: object) -> ModeManifest:
    return ModeManifest.model_validate({
        "api_version": API_VERSION, "id": "poke", "title": "A poke", "property": "rigidity",
        "label_space": RIGIDITY_LABELS.model_dump(), "loss": "cross_entropy",
        "needs": ["wrench"], "settings": "probefield_poke.settings:PokeSettings",
        **POKE_PARTS, **changes,
    })


def test_the_sensor_timeout_is_a_manifest_field_of_api_1_3_with_a_default():
    assert tuple(map(int, API_VERSION.split("."))) >= (1, 3)
    assert _poke_manifest().sensor_timeout_s == DEFAULT_SENSOR_TIMEOUT_S == 10.0
    assert _poke_manifest(sensor_timeout_s=0.5).sensor_timeout_s == 0.5
    for bad in (0, -1, 601):
        with pytest.raises(ValueError, match="sensor_timeout_s"):
            _poke_manifest(sensor_timeout_s=bad)
    # a manifest of an older api, without the field, still loads
    assert _poke_manifest(api_version="1.2").sensor_timeout_s == 10.0


def _poke_parts(**changes: object):
    registry = ModeRegistry(strict=True)
    register_for_test(registry, _poke_manifest(**changes))
    return build_mode(registry, "poke")


def _press(parts, injector: FaultInjector | None = None, timeout_s: float | None = None):
    """One host interaction of (injected) poke on a fresh rigid block."""
    used = injector.wrap(parts) if injector else parts
    sensor = GuardedSensor(used.sensor, timeout_s or parts.manifest.sensor_timeout_s, "poke")
    target = InteractionTarget(np.zeros(3), np.array([0.0, 0.0, 1.0]))
    return perform(used, sensor, FakeRobot.rigid_block(), target)


@pytest.mark.parametrize("fault", list(FAULTS))
def test_each_fault_gives_its_own_reason_and_no_label(fault):
    injector = FaultInjector(fault, on_interaction=None)
    try:
        result = _press(_poke_parts(), injector, timeout_s=0.2)
    finally:
        injector.release()
    assert result.label is None and result.reason == FAULTS[fault].reason, result.failure
    assert injector.fired
    raised = fault in ("sensor_raises", "converter_raises", "primitive_raises_mid_motion")
    assert (result.traceback is not None) is raised
    if raised:
        assert "injected" in result.traceback


def test_the_reasons_are_distinct_for_a_part_that_raises():
    reasons = {f.name: f.reason for f in FAULTS.values()}
    raising = [reasons[n] for n in ("sensor_raises", "converter_raises",
                                    "primitive_raises_mid_motion")]
    assert raising == ["sensor_error", "converter_error", "primitive_error"]


def test_the_mode_timeout_comes_from_the_manifest():
    parts = _poke_parts(sensor_timeout_s=0.3)
    injector = FaultInjector("sensor_hangs")
    started = time.perf_counter()
    try:
        result = _press(parts, injector)  # the manifest's timeout, not the kit's
    finally:
        injector.release()
    assert result.reason == "timeout" and "within 0.3 s" in result.failure[1]
    assert 0.25 < time.perf_counter() - started < 3.0


def test_a_primitive_that_raises_mid_motion_has_moved_the_arm_first():
    robot = FakeRobot.rigid_block()
    parts = FaultInjector("primitive_raises_mid_motion").wrap(_poke_parts())
    target = InteractionTarget(np.zeros(3), np.array([0.0, 0.0, 1.0]))
    result = perform(parts, GuardedSensor.for_mode(parts), robot, target)
    assert result.reason == "primitive_error" and "after its first guarded_move" in \
        result.failure[1]
    # poke's own `finally` took the tool back up to its pre-contact pose after the raise
    assert robot.pose.position[2] == pytest.approx(0.05)


def test_a_converter_that_returns_no_label_is_an_invalid_label():
    parts = _poke_parts()
    parts.converter.convert = lambda trace: {"value": 1}
    result = _press(parts)
    assert result.reason == "invalid_label" and "returned dict, not a Label" in result.failure[1]


def test_a_converters_value_error_is_its_own_bug_not_an_invalid_label():
    parts = _poke_parts()

    def broken(trace) -> Label:
        raise ValueError("math domain error")

    parts.converter.convert = broken
    result = _press(parts)
    assert result.reason == "converter_error" and "math domain error" in result.traceback


FORGIVING = """
import numpy as np
from probefield_poke.primitive import PokePrimitive
from probefield_sdk import SensorFault


class _Forgiving:
    def __init__(self, sensor):
        self.sensor, self.spec = sensor, sensor.spec

    def read(self, robot):
        try:
            return self.sensor.read(robot)
        except SensorFault:
            return np.zeros(6)  # labels around a reading it could not trust


class ForgivingPoke(PokePrimitive):
    def execute(self, robot, target, sensor):
        return PokePrimitive.execute(self, robot, target, _Forgiving(sensor))


class DirectPoke(PokePrimitive):
    def execute(self, robot, target, sensor):
        class Direct:  # reads the robot itself, past the host's guard
            spec = sensor.spec

            def read(self, robot):
                return robot.read_wrench()
        return PokePrimitive.execute(self, robot, target, Direct())


class BlindPoke(PokePrimitive):
    def execute(self, robot, target, sensor):
        class Zero:  # measures from the guarded move alone, reads no sensor
            spec = sensor.spec

            def read(self, robot):
                return np.zeros(6)
        return PokePrimitive.execute(self, robot, target, Zero())
"""


def test_the_kit_fails_a_mode_that_labels_around_a_sensor_fault(site):
    site.add_plugin("probefield-forgiving", "forgiving_poke", FORGIVING)
    with pytest.raises(AssertionError) as failure:
        assert_mode_conforms(_poke_manifest(primitive="forgiving_poke:ForgivingPoke"))
    message = str(failure.value)
    for fault, reason in (("sensor_nan", "invalid_reading"), ("sensor_hangs", "timeout"),
                          ("sensor_wrong_shape", "invalid_reading")):
        assert f"{fault}: expected {reason}, labelled" in message
    assert "converter_raises" not in message  # what it does not hide is recorded


def test_the_kit_fails_a_primitive_that_reads_past_the_guard(site):
    site.add_plugin("probefield-direct", "direct_poke", FORGIVING)
    with pytest.raises(AssertionError, match=r"the primitive read the robot's sensors itself "
                                             r"\(2 reads past the `sensor` it is given\)"):
        assert_mode_conforms(_poke_manifest(primitive="direct_poke:DirectPoke"))


def test_a_primitive_that_reads_no_sensor_is_spared_the_sensor_faults(site):
    site.add_plugin("probefield-blind", "blind_poke", FORGIVING)
    report = assert_mode_conforms(_poke_manifest(primitive="blind_poke:BlindPoke"))
    assert sorted(report.faults) == sorted(n for n, f in FAULTS.items() if f.part != "sensor")


def test_the_kit_reports_what_the_host_made_of_each_fault():
    report = assert_mode_conforms("probefield_poke")
    assert {name: o.faulty.reason for name, o in report.faults.items()} == {
        name: f.reason for name, f in FAULTS.items()}
    assert all(o.after.label is not None for o in report.faults.values())
