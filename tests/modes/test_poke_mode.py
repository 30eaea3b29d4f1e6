"""The poke mode: rigidity from the slope of force against displacement."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from importlib import metadata

import numpy as np
import pytest
from pydantic import ValidationError

from probefield_poke import POKE_MANIFEST
from probefield_poke.converter import RigidityConverter
from probefield_poke.feasibility import TopSurfaceRule
from probefield_poke.graded import GRADED_POKE_MANIFEST
from probefield_poke.primitive import PokePrimitive
from probefield_poke.settings import GradedPokeSettings, PokeSettings
from probefield_poke.stiffness_fit import stiffness_from_trace
from probefield_sdk import (
    API_VERSION,
    GuardedMove,
    InteractionTarget,
    InvalidReading,
    NoContact,
    SaturatedReading,
    Trace,
    check_label,
)
from probefield_sdk.sensors import WrenchSensor
from probefield_sdk.testing import FakeRobot, ModeConformance, box_on_table_view

STANDOFF = 0.05


class TestPokeConformance(ModeConformance):
    plugin = "probefield_poke"
    expected = {"rigid_block": "rigid", "soft_spring": "soft"}


class TestGradedPokeConformance(ModeConformance):
    plugin = "probefield_poke.graded"
    # the fake soft spring (300 N/m) sits on the graded threshold: only rigid is certain
    expected = {"rigid_block": "rigid"}


def press_trace(
    stiffness: float,
    *,
    contact_at: float = STANDOFF,
    travel: float = 0.07,
    step: float = 2e-5,
    max_force: float = 15.0,
    noise: float = 0.05,
    offset: float = 0.0,
    seed: int = 0,
) -> Trace:
    """A press onto a linear spring surface sampled like a guarded move."""
    rng = np.random.default_rng(seed)
    x = np.arange(1, round(travel / step) + 1) * step
    f = stiffness * np.clip(x - contact_at, 0.0, None)
    stop_reason = "travel_limit"
    over = np.flatnonzero(f >= max_force)
    if over.size:
        x, f = x[: over[0] + 1], f[: over[0] + 1]
        stop_reason = "force_limit"
    trace = Trace(mode="poke")
    trace.add("displacement", x, "m")
    trace.add("force", f + offset + rng.normal(0.0, noise, f.size), "N")
    trace.add("time", x / 0.01, "s")
    trace.meta.update(standoff=STANDOFF, stop_reason=stop_reason)
    return trace


def label_name(label_value: int, graded: bool = False) -> str:
    space = GRADED_POKE_MANIFEST.label_space if graded else POKE_MANIFEST.label_space
    return space.classes[label_value]


# -- manifest and packaging ------------------------------------------------------------


def test_manifest_declares_rigidity_classes_with_table_background() -> None:
    assert POKE_MANIFEST.id == "poke"
    assert POKE_MANIFEST.api_version == API_VERSION
    assert POKE_MANIFEST.property == "rigidity"
    assert POKE_MANIFEST.label_space.classes == ["table", "rigid", "soft"]
    assert POKE_MANIFEST.label_space.background == "table"
    assert POKE_MANIFEST.loss == "cross_entropy"
    assert POKE_MANIFEST.needs == ["wrench"]
    assert not POKE_MANIFEST.changes_scene


def test_graded_space_keeps_the_indices_of_the_plain_classes() -> None:
    plain = POKE_MANIFEST.label_space.classes
    graded = GRADED_POKE_MANIFEST.label_space.classes
    assert graded[: len(plain)] == plain
    assert graded[len(plain):] == ["medium"]


def test_settings_classes_match_their_manifests() -> None:
    assert PokeSettings.mode_id == POKE_MANIFEST.id
    assert PokeSettings.label_space == POKE_MANIFEST.label_space
    assert GradedPokeSettings.mode_id == GRADED_POKE_MANIFEST.id
    assert GradedPokeSettings.label_space == GRADED_POKE_MANIFEST.label_space


def test_entry_points_name_the_plugin_modules() -> None:
    points = {ep.name: ep.value for ep in metadata.entry_points(group="probefield.modes")}
    assert points.get("poke") == "probefield_poke"
    assert points.get("poke-graded") == "probefield_poke.graded"


def test_each_plugin_module_registers_one_mode(register_mode: Callable[..., list[str]]) -> None:
    assert register_mode("probefield_poke") == ["poke"]
    assert register_mode("probefield_poke.graded") == ["poke-graded"]


def test_settings_reject_unknown_keys_and_bad_thresholds() -> None:
    assert PokeSettings().rigid_threshold == 1000.0
    assert PokeSettings().tool == "poke_tip"
    with pytest.raises(ValidationError):
        PokeSettings(rigid_treshold=500.0)  # type: ignore[call-arg]
    with pytest.raises(ValidationError):
        GradedPokeSettings(soft_threshold=2000.0, rigid_threshold=1000.0)
    with pytest.raises(ValidationError):
        PokeSettings(contact_force=20.0, max_force=15.0)


def test_sensor_declares_a_six_channel_wrench() -> None:
    spec = WrenchSensor(PokeSettings()).spec
    assert spec.shape == (6,)
    assert spec.channels == ("fx", "fy", "fz", "tx", "ty", "tz")
    robot = FakeRobot()
    assert WrenchSensor(PokeSettings()).read(robot).shape == (6,)


# -- converter on synthetic traces ------------------------------------------------------


@pytest.mark.parametrize(("stiffness", "expected"), [(300.0, "soft"), (20000.0, "rigid")])
def test_spring_trace_gives_its_class_and_slope(stiffness: float, expected: str) -> None:
    label = RigidityConverter(PokeSettings()).convert(press_trace(stiffness))
    check_label(POKE_MANIFEST.label_space, label)
    assert label_name(int(label.value)) == expected
    assert label.detail["slope_n_per_m"] == pytest.approx(stiffness, rel=0.03)
    assert label.detail["r2"] > 0.95
    assert label.confidence > 0.7


def test_sensor_offset_does_not_change_the_slope() -> None:
    plain = RigidityConverter(PokeSettings()).convert(press_trace(300.0))
    biased = RigidityConverter(PokeSettings()).convert(press_trace(300.0, offset=2.5))
    assert label_name(int(biased.value)) == "soft"
    assert biased.detail["slope_n_per_m"] == pytest.approx(plain.detail["slope_n_per_m"], rel=0.02)
    assert biased.detail["baseline_n"] == pytest.approx(2.5, abs=0.05)


@pytest.mark.parametrize(
    ("stiffness", "expected"), [(100.0, "soft"), (600.0, "medium"), (20000.0, "rigid")]
)
def test_graded_converter_separates_medium(stiffness: float, expected: str) -> None:
    label = RigidityConverter(GradedPokeSettings()).convert(press_trace(stiffness))
    check_label(GRADED_POKE_MANIFEST.label_space, label)
    assert label_name(int(label.value), graded=True) == expected


def test_threshold_is_a_setting() -> None:
    label = RigidityConverter(PokeSettings(rigid_threshold=200.0)).convert(press_trace(300.0))
    assert label_name(int(label.value)) == "rigid"


def test_confidence_falls_near_the_threshold() -> None:
    converter = RigidityConverter(PokeSettings())
    near = converter.convert(press_trace(1100.0))
    far = converter.convert(press_trace(20000.0))
    assert label_name(int(near.value)) == "rigid"
    assert near.confidence < 0.3 < 0.7 < far.confidence


def test_fit_finds_contact_near_the_true_onset() -> None:
    trace = press_trace(2000.0, noise=0.02)
    fit = stiffness_from_trace(
        trace.channels["displacement"], trace.channels["force"], free_travel=0.5 * STANDOFF
    )
    onset_x = trace.channels["displacement"][fit.contact_index]
    assert STANDOFF <= onset_x <= STANDOFF + 0.5e-3
    assert fit.onset_displacement_m == pytest.approx(STANDOFF, abs=0.2e-3)


def test_trace_without_contact_raises_no_contact() -> None:
    with pytest.raises(NoContact):
        RigidityConverter(PokeSettings()).convert(press_trace(300.0, contact_at=1.0))


def test_nan_trace_raises_invalid_reading() -> None:
    trace = press_trace(300.0)
    trace.channels["force"][1200] = np.nan
    with pytest.raises(InvalidReading):
        RigidityConverter(PokeSettings()).convert(trace)


def test_empty_or_incomplete_trace_raises_invalid_reading() -> None:
    empty = Trace(mode="poke")
    empty.add("displacement", np.zeros(0), "m")
    empty.add("force", np.zeros(0), "N")
    with pytest.raises(InvalidReading):
        RigidityConverter(PokeSettings()).convert(empty)
    with pytest.raises(InvalidReading, match="force"):
        partial = Trace(mode="poke")
        partial.add("displacement", np.linspace(0.0, 0.07, 100), "m")
        RigidityConverter(PokeSettings()).convert(partial)


def test_clipped_force_raises_saturated_reading() -> None:
    trace = press_trace(300.0, noise=0.02)
    force = trace.channels["force"]
    force[-200:] = np.max(force)  # the sensor stuck at its range while the tool moved on
    with pytest.raises(SaturatedReading):
        RigidityConverter(PokeSettings()).convert(trace)


def test_contact_too_short_to_fit_raises_invalid_reading() -> None:
    trace = press_trace(20000.0, step=5e-4, noise=0.0)  # 10 N per sample
    with pytest.raises(InvalidReading, match="press more slowly"):
        RigidityConverter(PokeSettings()).convert(trace)


def _stalled_press(settings: PokeSettings, seed: int = 0) -> Trace:
    """Free travel, then a rigid contact: the force builds to the limit while the measured
    position only jitters and drifts back by some 20 um (as on a stiff arm)."""
    rng = np.random.default_rng(seed)
    free = np.arange(1, 2001) * 2e-5
    n = 400
    held = free[-1] - np.linspace(0.0, 2e-5, n) + rng.normal(0.0, 3e-6, n)
    x = np.concatenate([free, held])
    f = np.concatenate([np.zeros(free.size), np.linspace(0.0, settings.max_force, n)])
    trace = Trace(mode="poke")
    trace.add("displacement", x, "m")
    trace.add("force", f + rng.normal(0.0, 0.05, f.size), "N")
    trace.add("time", np.arange(x.size) * 1e-3, "s")
    trace.meta.update(standoff=STANDOFF, stop_reason="force_limit")
    return trace


def test_a_press_the_arm_cannot_resolve_is_rigid_by_its_lower_bound() -> None:
    settings = PokeSettings()
    label = RigidityConverter(settings).convert(_stalled_press(settings))
    assert label_name(int(label.value)) == "rigid"
    assert label.detail["lower_bound"] is True
    assert label.detail["slope_n_per_m"] >= 0.9 * settings.max_force / 1e-4
    assert label.confidence > 0.9
    # fitting the jitter instead gives a slope of noise (here negative): no label at all
    with pytest.raises(InvalidReading, match="force falls"):
        RigidityConverter(PokeSettings(position_resolution=0.0)).convert(
            _stalled_press(settings))


def _tipping_press() -> Trace:
    """A press on a light rigid object that tips away (the shape of a generated rigidity
    scene's 68 g mesh, pressed near its rim): the force climbs to ~2.4 N, holds while the
    object rolls, falls back as it slips off, and the tip then stalls on the table."""
    rng = np.random.default_rng(3)
    x = np.concatenate([np.linspace(0.0, 0.026, 1300), np.linspace(0.026, 0.0285, 150),
                        np.linspace(0.0285, 0.036, 400), np.linspace(0.036, 0.0535, 800),
                        np.full(700, 0.0535)])
    f = np.concatenate([np.zeros(1300), np.linspace(0.0, 2.4, 150), np.full(400, 2.1),
                        np.linspace(0.3, 0.0, 800), np.linspace(0.0, 14.5, 700)])
    trace = Trace(mode="poke")
    trace.add("displacement", x + rng.normal(0.0, 2e-6, x.size), "m")
    trace.add("force", f + rng.normal(0.0, 0.02, f.size), "N")
    trace.add("time", np.arange(x.size) * 2e-3, "s")
    trace.meta.update(standoff=STANDOFF, stop_reason="force_limit")
    return trace


def test_a_press_on_an_object_that_tips_away_is_no_reading() -> None:
    # the line through plateau, fall and stall is no stiffness: it read a rigid object soft
    old = RigidityConverter(PokeSettings(min_r2=0.0)).convert(_tipping_press())
    assert label_name(int(old.value)) == "soft" and old.detail["r2"] < 0.5
    with pytest.raises(InvalidReading, match="slid or tipped"):
        RigidityConverter(PokeSettings()).convert(_tipping_press())


def _leaning_press(stiffness: float, lean_deg: float, offset: tuple[float, float, float]
                   = (0.0, 0.0, 0.0)) -> Trace:
    """A spring press whose contact force leans `lean_deg` from the press axis (down), as
    the tool's wrench records it, on a sensor with a constant `offset`."""
    trace = press_trace(stiffness, noise=0.0)
    axial = trace.channels["force"]
    lean = np.deg2rad(lean_deg)
    wrench = np.zeros((axial.size, 6))
    wrench[:, 0] = axial * np.tan(lean)
    wrench[:, 2] = axial  # the surface pushes the tool up: positive z, as the SDK reads it
    wrench[:, :3] += offset
    trace.add("wrench", wrench, "N, N m")
    trace.meta["press_direction"] = [0.0, 0.0, -1.0]
    return trace


def test_a_press_that_slid_off_the_top_onto_a_side_is_no_reading() -> None:
    # a rigid side the tool slides along reads the arm's compliance, below the threshold
    with pytest.raises(InvalidReading, match="leaned 45 deg"):
        RigidityConverter(PokeSettings()).convert(_leaning_press(800.0, 45.0))
    kept = RigidityConverter(PokeSettings(max_reaction_lean_deg=None)).convert(
        _leaning_press(800.0, 45.0))
    assert label_name(int(kept.value)) == "soft"


def test_a_press_on_a_tilted_top_reads_and_records_its_lean() -> None:
    # a sensor offset leans nothing: it is taken off before contact
    label = RigidityConverter(PokeSettings()).convert(
        _leaning_press(20000.0, 18.0, offset=(3.0, -2.0, 0.5)))
    assert label_name(int(label.value)) == "rigid"
    assert label.detail["reaction_lean_deg"] == pytest.approx(18.0, abs=0.5)
    assert RigidityConverter(PokeSettings()).convert(press_trace(300.0)).detail[
        "reaction_lean_deg"] is None  # no wrench recorded: kept, and said so


def test_the_lean_limit_cannot_be_below_the_steepest_top() -> None:
    with pytest.raises(ValidationError, match="max_reaction_lean_deg"):
        PokeSettings(max_tilt_deg=30.0, max_reaction_lean_deg=25.0)


def test_a_noisy_spring_press_still_reads() -> None:
    # R^2 stays far above min_r2 for a linear spring under ten times the sensor noise
    label = RigidityConverter(PokeSettings()).convert(press_trace(300.0, noise=0.5))
    assert label_name(int(label.value)) == "soft"


def test_a_resolvable_press_is_fitted_not_bounded() -> None:
    label = RigidityConverter(PokeSettings()).convert(press_trace(300.0))
    assert label.detail["lower_bound"] is False and label_name(int(label.value)) == "soft"


# -- feasibility on the synthetic box view -------------------------------------------


def test_feasibility_accepts_the_box_top_only() -> None:
    maps = box_on_table_view()
    mask = TopSurfaceRule(PokeSettings())(maps)
    usable = maps.usable()
    top = usable & (maps.normals[..., 2] > 0.99) & (maps.height > 0.09)
    sides = maps.valid & (np.abs(maps.normals[..., 2]) < 0.1)
    table = maps.valid & (maps.height < 1e-6)
    assert top.sum() > 20
    assert mask[top].all()
    assert not mask[sides].any()
    assert not mask[table].any()
    assert not mask[~usable].any()


def test_feasibility_bounds_the_tilt_of_the_normal() -> None:
    maps = box_on_table_view()
    top = maps.usable() & (maps.normals[..., 2] > 0.99) & (maps.height > 0.09)
    for tilt_deg, accepted in ((10.0, True), (30.0, False)):
        tilt = np.deg2rad(tilt_deg)
        normals = maps.normals.copy()
        normals[top] = [np.sin(tilt), 0.0, np.cos(tilt)]
        tilted = dataclasses.replace(maps, normals=normals)
        assert TopSurfaceRule(PokeSettings())(tilted)[top].all() == accepted


# -- primitive on the fake robot ----------------------------------------------------------

TOP = InteractionTarget(point=(0.0, 0.0, 0.1), normal=(0.0, 0.0, 1.0))


def poke(robot: FakeRobot, settings: PokeSettings, target: InteractionTarget = TOP) -> Trace:
    return PokePrimitive(settings).execute(robot, target, WrenchSensor(settings))


@pytest.mark.parametrize(("stiffness", "expected"), [(300.0, "soft"), (20000.0, "rigid")])
def test_poke_on_fake_robot_labels_the_surface(stiffness: float, expected: str) -> None:
    settings = PokeSettings(standoff=0.02)
    robot = FakeRobot(
        surface_point=TOP.point, surface_normal=TOP.normal, stiffness=stiffness,
        force_noise=0.03,
    )
    trace = poke(robot, settings)
    label = RigidityConverter(settings).convert(trace)
    assert trace.mode == "poke"
    assert label_name(int(label.value)) == expected
    assert label.detail["slope_n_per_m"] == pytest.approx(stiffness, rel=0.05)
    assert trace.meta["stop_reason"] == ("travel_limit" if expected == "soft" else "force_limit")
    assert {"displacement", "force", "time", "wrench"} <= set(trace.channels)
    assert trace.channels["wrench"].shape == (trace.channels["force"].size, 6)


class _CountingRobot(FakeRobot):
    """A fake robot that keeps every guarded move it was asked for."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.guarded: list[tuple[GuardedMove, str]] = []

    def guarded_move(self, move: GuardedMove):
        motion = super().guarded_move(move)
        self.guarded.append((move, motion.stop_reason))
        return motion


def test_poke_descends_faster_to_where_the_slow_press_starts() -> None:
    """The standoff keeps the transfer clear of a misplaced surface; travelling all of it
    at press speed cost seconds of every poke, so the tool descends to `press_from` first."""
    settings = PokeSettings()  # standoff 5 cm, press from 3 cm
    robot = _CountingRobot(surface_point=TOP.point, surface_normal=TOP.normal,
                           stiffness=300.0, force_noise=0.03)
    trace = poke(robot, settings)
    (descent, stopped), (press, _) = robot.guarded
    assert stopped == "travel_limit"
    assert descent.speed == settings.descent_speed > settings.press_speed == press.speed
    assert descent.distance == pytest.approx(0.02)
    assert press.distance == pytest.approx(0.03 + settings.max_depth)
    assert trace.meta["standoff"] == pytest.approx(0.03)  # the converter's free travel
    label = RigidityConverter(settings).convert(trace)
    assert label_name(int(label.value)) == "soft"
    assert label.detail["slope_n_per_m"] == pytest.approx(300.0, rel=0.05)


def test_a_descent_that_meets_the_surface_early_presses_from_the_standoff() -> None:
    """A surface 3.5 cm above where the map has it is met on the way down: the tool goes
    back up and presses the whole standoff slowly, so the reading is still a clean press."""
    settings = PokeSettings()
    higher = InteractionTarget(point=(0.0, 0.0, 0.135), normal=(0.0, 0.0, 1.0))
    robot = _CountingRobot(surface_point=higher.point, surface_normal=higher.normal,
                           stiffness=20000.0, force_noise=0.03)
    trace = poke(robot, settings)
    (descent, stopped), (press, _) = robot.guarded
    assert stopped == "force_limit" and descent.max_force == settings.descent_force
    assert press.distance == pytest.approx(settings.standoff + settings.max_depth)
    assert len(robot.moves) == 3  # approach, back up after the descent, retreat
    assert trace.meta["standoff"] == settings.standoff
    label = RigidityConverter(settings).convert(trace)
    assert label_name(int(label.value)) == "rigid"


@pytest.mark.parametrize(("stiffness", "expected"), [(600.0, "soft"), (2500.0, "rigid")])
def test_a_press_that_meets_the_surface_in_its_first_half_still_reads(
        stiffness: float, expected: str) -> None:
    """The free first half of a press gives the force's baseline and noise; a top the map
    had 2.5 cm low is met 5 mm into it, and the contact must not be taken for the baseline."""
    settings = PokeSettings(standoff=0.03, press_from=0.03)
    robot = FakeRobot(surface_point=(0.0, 0.0, 0.125), surface_normal=TOP.normal,
                      stiffness=stiffness, force_noise=0.03, compliant_arm=True)
    label = RigidityConverter(settings).convert(poke(robot, settings))
    assert label_name(int(label.value)) == expected
    assert label.detail["onset_displacement_m"] == pytest.approx(0.005, abs=0.001)
    assert label.detail["baseline_n"] == pytest.approx(0.0, abs=0.05)


def test_a_noisy_sensor_keeps_the_whole_free_window() -> None:
    """A real arm's force estimate is noisier than the simulator's: its free motion must
    still count as free, so the noise is measured and not mistaken for contact."""
    settings = PokeSettings()
    robot = FakeRobot(surface_point=TOP.point, surface_normal=TOP.normal, stiffness=600.0,
                      force_noise=0.15, compliant_arm=True)
    label = RigidityConverter(settings).convert(poke(robot, settings))
    assert label_name(int(label.value)) == "soft"
    assert label.detail["noise_n"] == pytest.approx(0.15, rel=0.25)
    assert label.detail["onset_displacement_m"] == pytest.approx(0.03, abs=0.003)


def test_poke_approaches_along_the_normal_and_retreats() -> None:
    settings = PokeSettings(standoff=0.02)
    robot = FakeRobot(surface_point=TOP.point, surface_normal=TOP.normal)
    trace = poke(robot, settings)
    assert len(robot.moves) == 2  # approach, then retreat after the guarded move
    (tool_in, approach), (tool_out, retreat) = robot.moves
    assert tool_in == tool_out == "poke_tip"
    np.testing.assert_allclose(approach.position, [0.0, 0.0, 0.12])
    np.testing.assert_allclose(approach.rotation[:, 2], [0.0, 0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(retreat.position, approach.position)
    assert trace.meta["tool"] == "poke_tip"
    assert trace.meta["settings"]["standoff"] == 0.02
    assert trace.channels["force"].max() >= settings.max_force


def test_poke_that_finds_nothing_raises_no_contact() -> None:
    settings = PokeSettings(standoff=0.02)
    robot = FakeRobot(surface_point=(0.0, 0.0, 0.0), surface_normal=(0.0, 0.0, 1.0))
    trace = poke(robot, settings)  # the map put the surface 10 cm above the real one
    assert trace.meta["stop_reason"] == "travel_limit"
    with pytest.raises(NoContact):
        RigidityConverter(settings).convert(trace)
