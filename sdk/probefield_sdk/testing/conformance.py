"""The checks every mode must pass, usable from any test suite.

`assert_mode_conforms` runs them all and returns what it saw; `ModeConformance` exposes
each check as its own pytest test for a class-based suite:

    class TestMyMode(ModeConformance):
        plugin = "my_package"          # the module your entry point names
"""

from __future__ import annotations

import types
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from probefield_sdk import hookspecs
from probefield_sdk.errors import InteractionFailed
from probefield_sdk.geometry import InteractionTarget, SurfaceMaps
from probefield_sdk.manifest import CategoricalLabels, ContinuousLabels, ModeManifest
from probefield_sdk.mode_parts import ModeParts, build_mode
from probefield_sdk.parts import (
    FeasibilityRule,
    Label,
    LabelConverter,
    Primitive,
    Sensor,
    Trace,
    check_label,
)
from probefield_sdk.registry import ModeRegistry
from probefield_sdk.sensor_guard import GuardedSensor
from probefield_sdk.testing.fake_robot import FakeRobot
from probefield_sdk.testing.fault_checks import FaultOutcome, check_faults, dry_run
from probefield_sdk.testing.synthetic_view import box_on_table_view

_DEFAULT_READINGS: dict[str, Any] = {
    "spectrometer": lambda _p: np.linspace(800.0, 1600.0, 18),
    "thermometer": lambda _p: np.array([24.0]),
}

#: What a test may expect of the converter on a fake surface: a class name (categorical
#: modes) or an inclusive (low, high) range of values (continuous modes).
Expectation = str | tuple[float, float]


@dataclass
class SurfaceOutcome:
    """What the mode made of one fake surface: a label, or the failure it reported."""

    surface: str
    trace: Trace | None = None
    label: Label | None = None
    failure: InteractionFailed | None = None

    def describe(self, space: CategoricalLabels | ContinuousLabels) -> str:
        if self.label is None:
            reason = self.failure.reason if self.failure is not None else "no label"
            return f"{self.surface}: failed ({reason}: {self.failure})"
        return f"{self.surface}: {label_text(space, self.label)}"


@dataclass
class ConformanceReport:
    """What the checks observed, for authors who want to assert more."""

    mode: str
    feasible_fraction: float = 0.0
    target: InteractionTarget | None = None
    #: The trace of the first fake surface that gave a label.
    trace: Trace | None = None
    labels: list[Label] = field(default_factory=list)
    surfaces: dict[str, SurfaceOutcome] = field(default_factory=dict)
    #: Fault name -> what the host made of it (`check_mode_faults`).
    faults: dict[str, FaultOutcome] = field(default_factory=dict)


def label_text(space: CategoricalLabels | ContinuousLabels, label: Label) -> str:
    if isinstance(space, CategoricalLabels):
        return f"{space.classes[int(label.value)]!r} ({label.confidence:.2f})"
    return f"{float(label.value):.4g} {space.unit} ({label.confidence:.2f})"


def manifest_plugin(manifest: ModeManifest | dict[str, Any]) -> object:
    """Wrap a bare manifest into a plugin object, to register it without installing."""

    class _ManifestPlugin:
        @hookspecs.hookimpl
        def register_modes(self, register: Any) -> None:
            register(manifest)

    return _ManifestPlugin()


def register_for_test(
    registry: ModeRegistry, source: str | types.ModuleType | ModeManifest | dict | object,
    name: str | None = None,
) -> list[str]:
    """Register a module (by object or import path), a manifest or a plugin object."""
    if isinstance(source, str):
        import importlib

        source = importlib.import_module(source)
    if isinstance(source, (ModeManifest, dict)):
        plugin = manifest_plugin(source)
        name = name or f"manifest:{source['id'] if isinstance(source, dict) else source.id}"
    else:
        plugin = source
        name = name or getattr(source, "__name__", type(source).__name__)
    return registry.add_plugin(name, plugin).modes


def check_feasibility(parts: ModeParts, maps: SurfaceMaps) -> np.ndarray:
    mask = parts.feasibility(maps)
    assert isinstance(mask, np.ndarray), f"feasibility rule returned {type(mask).__name__}"
    assert mask.dtype == bool, f"feasibility mask dtype is {mask.dtype}, expected bool"
    assert mask.shape == maps.shape, f"feasibility mask shape {mask.shape} != view {maps.shape}"
    assert not np.any(mask & ~maps.valid), "feasibility rule accepted pixels with no valid depth"
    return mask


def pick_target(parts: ModeParts, maps: SurfaceMaps, mask: np.ndarray) -> InteractionTarget:
    """The feasible pixel nearest the centre of the feasible region."""
    rows, cols = np.nonzero(mask)
    assert rows.size, (
        f"mode {parts.manifest.id!r}: the feasibility rule accepted no pixel of the synthetic "
        "box-on-table view (it has a table, a flat top and vertical sides)"
    )
    centre = np.array([rows.mean(), cols.mean()])
    best = int(np.argmin((rows - centre[0]) ** 2 + (cols - centre[1]) ** 2))
    r, c = int(rows[best]), int(cols[best])
    return InteractionTarget(maps.points[r, c], maps.normals[r, c], pixel=(c, r))


def fake_surfaces(parts: ModeParts, target: InteractionTarget) -> dict[str, FakeRobot]:
    """The surfaces every mode is driven on, at `target`: a rigid block, a soft spring and
    a sliding box, with the mode's sensors answering plausible readings.

    A contact mode's decision (rigid or soft, slides or holds) has one of them on each
    side, so each branch of its converter runs at least once.
    """
    sensors = {k: v for k, v in _DEFAULT_READINGS.items() if k in parts.manifest.needs}
    options: dict[str, Any] = {
        "sensors": sensors,
        "capabilities": frozenset({"wrench", "rgbd", *parts.manifest.needs}),
    }
    return {
        "rigid_block": FakeRobot.rigid_block(target.point, target.normal, **options),
        "soft_spring": FakeRobot.soft_spring(target.point, target.normal, **options),
        "sliding_box": FakeRobot.sliding_box(target.point, target.normal, **options),
    }


def fake_robot_for(parts: ModeParts, target: InteractionTarget) -> FakeRobot:
    """A rigid block at `target` with the mode's sensors."""
    return fake_surfaces(parts, target)["rigid_block"]


def checked_label(parts: ModeParts, trace: Trace, where: str) -> Label:
    """Convert `trace`; an AssertionError says which case gave a label outside the space."""
    mode_id = parts.manifest.id
    label = parts.converter.convert(trace)
    assert isinstance(label, Label), (
        f"mode {mode_id!r}: converter returned {type(label).__name__} on {where}, not a Label"
    )
    try:
        check_label(parts.manifest.label_space, label)
    except ValueError as exc:
        raise AssertionError(
            f"mode {mode_id!r}: the converter's label on {where} is not in the label space: "
            f"{exc}. The host would drop it as 'invalid_label'; map every branch of the "
            "converter to a value of the manifest's label_space"
        ) from None
    return label


def run_primitive(parts: ModeParts, robot: Any, target: InteractionTarget) -> Trace:
    """Execute the primitive with the host's guard around its sensor (a reading of the
    wrong shape or with NaN is refused) and stamp the trace with the mode id, as the host
    does."""
    trace = parts.primitive.execute(robot, target, GuardedSensor.for_mode(parts))
    assert isinstance(trace, Trace), (
        f"mode {parts.manifest.id!r}: primitive returned {type(trace).__name__}, not a Trace"
    )
    return replace(trace, mode=parts.manifest.id)


def drive_surfaces(parts: ModeParts, target: InteractionTarget,
                   robots: Mapping[str, Any]) -> dict[str, SurfaceOutcome]:
    """Run primitive and converter on each robot; every label must fit the label space.

    A part may report a failure (`InteractionFailed`: no contact, a saturated reading)
    on a surface it cannot measure, as it would in a run; but at least one surface must
    give a label, or the mode could never label anything.
    """
    outcomes: dict[str, SurfaceOutcome] = {}
    for name, robot in robots.items():
        outcome = SurfaceOutcome(name)
        try:
            outcome.trace = run_primitive(parts, robot, target)
            outcome.label = checked_label(parts, outcome.trace, f"the fake {name}")
        except InteractionFailed as exc:
            outcome.failure = exc
        outcomes[name] = outcome
    space = parts.manifest.label_space
    assert any(o.label is not None for o in outcomes.values()), (
        f"mode {parts.manifest.id!r} labelled none of the fake surfaces: "
        + "; ".join(o.describe(space) for o in outcomes.values())
    )
    return outcomes


def check_expected(parts: ModeParts, outcomes: Mapping[str, SurfaceOutcome],
                   expected: Mapping[str, Expectation]) -> None:
    """Each surface named in `expected` gave the class (or a value in the range) stated."""
    space = parts.manifest.label_space
    mode_id = parts.manifest.id
    for surface, want in expected.items():
        assert surface in outcomes, (
            f"expected names surface {surface!r}; the fake surfaces are {sorted(outcomes)}"
        )
        outcome = outcomes[surface]
        assert outcome.label is not None, (
            f"mode {mode_id!r} on the fake {outcome.describe(space)}; expected {want!r}"
        )
        if isinstance(want, str):
            assert isinstance(space, CategoricalLabels), (
                f"expected[{surface!r}] = {want!r} names a class, but mode {mode_id!r} is "
                "continuous; give a (low, high) range"
            )
            got = space.classes[int(outcome.label.value)]
            assert got == want, (
                f"mode {mode_id!r} on the fake {surface}: {got!r}, expected {want!r}"
            )
        else:
            low, high = want
            value = float(outcome.label.value)
            assert low <= value <= high, (
                f"mode {mode_id!r} on the fake {surface}: {value:.4g}, expected {low}..{high}"
            )


def check_mode_faults(parts: ModeParts, target: InteractionTarget) -> dict[str, FaultOutcome]:
    """Every injected fault (`probefield_sdk.testing.faults.FAULTS`) on the first fake
    surface the mode labels: each is recorded with its reason, the next interaction labels."""
    for name in fake_surfaces(parts, target):
        def fresh(name: str = name) -> FakeRobot:
            return fake_surfaces(parts, target)[name]

        watched = dry_run(parts, target, fresh)
        if watched.result.label is not None:
            return check_faults(parts, target, fresh, watched)
    raise AssertionError(f"mode {parts.manifest.id!r} labels none of the fake surfaces, so "
                         "the fault checks have nowhere to run")


def assert_mode_conforms(
    mode: str | types.ModuleType | ModeManifest | dict | object,
    *,
    registry: ModeRegistry | None = None,
    traces: Iterable[Trace] = (),
    robot: Any = None,
    maps: SurfaceMaps | None = None,
    surfaces: Mapping[str, Any] | None = None,
    expected: Mapping[str, Expectation] | None = None,
    faults: bool = True,
) -> ConformanceReport:
    """Run every conformance check on one mode; raise AssertionError on the first failure.

    `mode` is a mode id already in `registry`, or something to register into a fresh
    strict registry: a plugin module, its import path, a plugin object or a manifest.
    The primitive runs at a feasible pixel of `maps` on each of `surfaces` (default:
    `fake_surfaces`, a rigid block, a soft spring and a sliding box; `robot` adds one
    more, named "robot"), and every label must fit the label space; `expected` says what
    named surfaces must give. `traces` are recorded or synthetic raw traces (see
    `load_trace`) the converter must turn into valid labels. With `faults` (the default)
    the mode also runs under every injected fault (`check_mode_faults`): each must be
    recorded with its reason, and the next interaction must label.
    """
    if registry is None:
        registry = ModeRegistry(strict=True)
        ids = register_for_test(registry, mode)
        assert ids, f"{mode!r} registered no mode"
        mode_id = ids[0]
    else:
        mode_id = str(mode)
    manifest = registry.get(mode_id).manifest
    report = ConformanceReport(mode_id)

    expected_loss = "cross_entropy" if manifest.label_space.kind == "categorical" else "l1"
    assert manifest.loss == expected_loss, f"loss {manifest.loss} for {manifest.label_space.kind}"

    parts = build_mode(registry, mode_id)  # imports every reference
    for role, protocol in (
        ("sensor", Sensor), ("primitive", Primitive),
        ("feasibility", FeasibilityRule), ("converter", LabelConverter),
    ):
        assert isinstance(getattr(parts, role), protocol), (
            f"mode {mode_id!r}: {role} {type(getattr(parts, role)).__name__} does not implement "
            f"{protocol.__name__}"
        )
    assert all(int(n) > 0 for n in parts.sensor.spec.shape), "sensor spec shape must be positive"

    maps = maps or box_on_table_view()
    mask = check_feasibility(parts, maps)
    report.feasible_fraction = float(mask.mean())
    report.target = pick_target(parts, maps, mask)

    robots = dict(surfaces if surfaces is not None else fake_surfaces(parts, report.target))
    if robot is not None:
        robots["robot"] = robot
    report.surfaces = drive_surfaces(parts, report.target, robots)
    check_expected(parts, report.surfaces, expected or {})
    labelled = [o for o in report.surfaces.values() if o.label is not None]
    report.trace = labelled[0].trace
    report.labels = [o.label for o in labelled if o.label is not None]
    for number, raw in enumerate(traces, start=1):
        report.labels.append(checked_label(parts, raw, f"example trace {number}"))
    if faults:
        report.faults = check_mode_faults(parts, report.target)
    return report


class ModeConformance:
    """Subclass in a test module and set `plugin` (module or path) or `manifest`.

    Override `example_traces()` to have the converter check recorded traces too (load
    them with `load_trace`), and set `expected` to pin what the converter must say on
    each fake surface, e.g. `{"rigid_block": "rigid", "soft_spring": "soft"}`.
    """

    plugin: str | types.ModuleType | object | None = None
    manifest: ModeManifest | dict | None = None
    #: Fake surface name (`rigid_block`, `soft_spring`, `sliding_box`) -> class name or
    #: (low, high) value range the converter must give there.
    expected: dict[str, Expectation] = {}

    def _registry(self) -> tuple[ModeRegistry, str]:
        registry = ModeRegistry(strict=True)
        source = self.plugin if self.plugin is not None else self.manifest
        assert source is not None, "set `plugin` or `manifest` on the conformance class"
        ids = register_for_test(registry, source)
        assert ids, f"{source!r} registered no mode"
        return registry, ids[0]

    def example_traces(self) -> list[Trace]:
        """Recorded or synthetic traces the converter must label validly (default none).

        A recorded run keeps each interaction's trace: `load_trace(record_dir, index)`
        rebuilds it, so a trace that once broke the converter becomes a regression test.
        """
        return []

    def test_manifest_validates(self) -> None:
        registry, mode_id = self._registry()
        assert registry.get(mode_id).manifest.id == mode_id

    def test_every_reference_imports(self) -> None:
        registry, mode_id = self._registry()
        build_mode(registry, mode_id)

    def test_feasibility_mask_matches_view(self) -> None:
        registry, mode_id = self._registry()
        check_feasibility(build_mode(registry, mode_id), box_on_table_view())

    def test_mode_runs_on_fake_surfaces_and_labels_within_its_space(self) -> None:
        registry, mode_id = self._registry()
        assert_mode_conforms(mode_id, registry=registry, expected=self.expected, faults=False)

    def test_every_fault_is_recorded_with_its_reason_and_the_next_interaction_labels(
            self) -> None:
        """A sensor that raises, hangs or returns NaN or the wrong shape, a converter that
        raises or gives a label outside its space or a NaN confidence, a primitive that
        raises mid-motion: what the host records for each."""
        registry, mode_id = self._registry()
        parts = build_mode(registry, mode_id)
        maps = box_on_table_view()
        check_mode_faults(parts, pick_target(parts, maps, check_feasibility(parts, maps)))

    def test_example_traces_label_within_its_space(self) -> None:
        registry, mode_id = self._registry()
        parts = build_mode(registry, mode_id)
        for number, raw in enumerate(self.example_traces(), start=1):
            checked_label(parts, raw, f"example trace {number}")
