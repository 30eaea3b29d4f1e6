"""The mode author's test kit: an isolated registry, a fake robot and the conformance checks.

Installed with the SDK as a pytest plugin, so the fixtures below are available in any test
suite without imports: `mode_registry`, `register_mode`, `fake_robot`. `load_trace` reads
a recorded interaction back for a converter regression test; `FaultInjector` arms one of
`FAULTS` in a mode's parts, and `check_mode_faults` runs the mode under all of them.
"""

from probefield_sdk.testing.conformance import (
    ConformanceReport,
    ModeConformance,
    SurfaceOutcome,
    assert_mode_conforms,
    check_mode_faults,
    fake_surfaces,
    manifest_plugin,
    register_for_test,
)
from probefield_sdk.testing.fake_robot import FakeRobot
from probefield_sdk.testing.fault_checks import FaultOutcome
from probefield_sdk.testing.faults import FAULTS, Fault, FaultInjector
from probefield_sdk.testing.recorded import load_trace
from probefield_sdk.testing.synthetic_view import box_on_table_view

__all__ = [
    "FAULTS",
    "ConformanceReport",
    "FakeEntryPoint",
    "FakeRobot",
    "Fault",
    "FaultInjector",
    "FaultOutcome",
    "ModeConformance",
    "SurfaceOutcome",
    "assert_mode_conforms",
    "box_on_table_view",
    "check_mode_faults",
    "fake_surfaces",
    "load_trace",
    "manifest_plugin",
    "register_for_test",
]


class FakeEntryPoint:
    """Stands in for an installed entry point: `value` is 'module:attr' or an object."""

    def __init__(self, name: str, value: object, group: str = "probefield.modes") -> None:
        self.name = name
        self.group = group
        self._target = value
        self.value = value if isinstance(value, str) else f"{type(value).__module__}:<object>"

    def load(self) -> object:
        if isinstance(self._target, str):
            from probefield_sdk.references import resolve_reference

            module, _, attr = self._target.partition(":")
            if not attr:
                import importlib

                return importlib.import_module(module)
            return resolve_reference(self._target)
        return self._target
