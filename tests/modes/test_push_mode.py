"""The push mode: stiction as the peak force before an object starts sliding."""

from __future__ import annotations

import dataclasses
from importlib import metadata

import numpy as np
import pytest
from numpy.typing import NDArray
from pydantic import ValidationError

from probefield_push import PUSH_MANIFEST
from probefield_push.converter import StictionConverter
from probefield_push.feasibility import SideFaceRule
from probefield_push.primitive import PushPrimitive
from probefield_push.settings import PushSettings
from probefield_push.slip_stop import SlipStop
from probefield_push.stiction_estimate import SlipCriteria, stiction_from_trace
from probefield_sdk import (
    API_VERSION,
    InteractionFailed,
    InteractionTarget,
    InvalidReading,
    MotionTrace,
    NoContact,
    SaturatedReading,
    SensorFault,
    SurfaceMaps,
    Trace,
    check_label,
)
from probefield_sdk.sensors import WrenchSensor
from probefield_sdk.testing import FakeRobot, ModeConformance, box_on_table_view

STANDOFF = 0.03
STEP = 1e-5  # m per sample: 5 mm/s at 500 Hz


class TestPushConformance(ModeConformance):
    plugin = "probefield_push"
    expected = {"sliding_box": (2.7, 3.3)}  # the fake box's stiction is 3 N


def push_trace(
    *,
    stiction: float = 4.0,
    kinetic: float | None = 0.6,
    spring: float = 2000.0,
    contact_at: float = STANDOFF,
    travel: float = 0.06,
    max_force: float = 20.0,
    noise: float = 0.02,
    seed: int = 0,
) -> Trace:
    """A push through a spring onto an object that breaks away at `stiction`.

    After breakaway the force falls to `kinetic` x stiction; `kinetic=None` never slides.
    """
    rng = np.random.default_rng(seed)
    x = np.arange(1, round(travel / STEP) + 1) * STEP
    f = spring * np.clip(x - contact_at, 0.0, None)
    stop_reason = "travel_limit"
    if kinetic is not None:
        slid = np.flatnonzero(f >= stiction)
        if slid.size:
            f[slid[0]:] = kinetic * stiction
            end = slid[0] + 40
            x, f = x[:end], f[:end]
            stop_reason = "condition"
    over = np.flatnonzero(f >= max_force)
    if over.size:
        x, f = x[: over[0] + 1], f[: over[0] + 1]
        stop_reason = "force_limit"
    trace = Trace(mode="push")
    trace.add("displacement", x, "m")
    trace.add("force", f + rng.normal(0.0, noise, f.size), "N")
    trace.add("time", x / 0.005, "s")
    trace.meta.update(standoff=STANDOFF, max_force=max_force, stop_reason=stop_reason)
    return trace


# -- manifest and packaging ------------------------------------------------------------


def test_manifest_declares_a_scene_changing_stiction_force() -> None:
    assert PUSH_MANIFEST.id == "push"
    assert PUSH_MANIFEST.api_version == API_VERSION
    assert PUSH_MANIFEST.property == "stiction"
    space = PUSH_MANIFEST.label_space
    assert (space.kind, space.unit, space.minimum, space.maximum) == ("continuous", "N", 0, 50)
    assert space.background is None
    assert PUSH_MANIFEST.loss == "l1"
    assert PUSH_MANIFEST.changes_scene
    assert PUSH_MANIFEST.needs == ["wrench"]
    assert PushSettings.mode_id == PUSH_MANIFEST.id


def test_entry_point_names_the_package_module() -> None:
    points = {ep.name: ep.value for ep in metadata.entry_points(group="probefield.modes")}
    assert points.get("push") == "probefield_push"


def test_settings_reject_unknown_keys_and_inconsistent_limits() -> None:
    assert PushSettings().tool == "push_tip"
    with pytest.raises(ValidationError):
        PushSettings(max_forse=10.0)  # type: ignore[call-arg]
    with pytest.raises(ValidationError):
        PushSettings(max_force=80.0)  # above the label range: could never be labelled
    with pytest.raises(ValidationError):
        PushSettings(min_height=0.2, max_height=0.1)
    with pytest.raises(ValidationError):
        PushSettings(slide_travel=0.05, max_travel=0.03)


# -- converter on synthetic traces ------------------------------------------------------


def test_rise_then_drop_gives_the_peak_force() -> None:
    label = StictionConverter(PushSettings()).convert(push_trace(stiction=4.0))
    check_label(PUSH_MANIFEST.label_space, label)
    assert label.value == pytest.approx(4.0, rel=0.05)
    assert label.detail["onset"] == "drop"
    assert label.detail["drop_ratio"] == pytest.approx(0.4, abs=0.05)
    assert label.confidence > 0.8


def _near_face_trace(free_samples: bool) -> Trace:
    """The heavy end of push-heavy-box: the face was 1.2 cm off, under half the 3 cm
    standoff, and the tool barely advanced (0.1 mm) while the force rose to 10 N, so most
    samples within half the standoff are contact; then the box slid at that force."""
    rng = np.random.default_rng(0)
    approach = np.arange(1, 1201) * STEP                      # free, to 12 mm
    press = 0.012 + np.linspace(0.0, 1e-4, 1600)               # the stall: force builds
    slide = press[-1] + np.arange(1, 1000) * STEP              # the box moves
    x = np.concatenate([approach, press, slide])
    f = np.concatenate([np.zeros(approach.size), np.linspace(0.0, 10.0, press.size),
                        np.full(slide.size, 10.0)]) + rng.normal(0.0, 0.02, x.size)
    trace = Trace(mode="push")
    trace.add("displacement", x, "m")
    trace.add("force", f, "N")
    trace.meta.update(standoff=STANDOFF, max_force=20.0, stop_reason="condition",
                      free_samples=approach.size if free_samples else None)
    return trace


def test_a_face_nearer_than_half_the_standoff_is_read_from_where_the_approach_touched(
) -> None:
    """The primitive records how many approach samples came before contact; without that
    count the contact inside half the standoff passed for free motion, set the threshold at
    18 N, above the 10 N the box took, and the push read as no contact (gen:stiction and
    push-heavy-box pushes at the heavy end)."""
    label = StictionConverter(PushSettings()).convert(_near_face_trace(free_samples=True))
    assert label.value == pytest.approx(10.0, rel=0.05)
    with pytest.raises(NoContact):
        StictionConverter(PushSettings()).convert(_near_face_trace(free_samples=False))


def test_a_jolt_at_contact_is_not_taken_for_breakaway() -> None:
    """A spike within a few samples of contact, then the real build-up to breakaway."""
    trace = push_trace(stiction=4.0)
    force = trace.channels["force"]
    contact = int(np.argmax(force > 0.2))
    force[contact : contact + 4] += [0.6, 1.2, 1.6, 0.8]
    label = StictionConverter(PushSettings()).convert(trace)
    assert label.value == pytest.approx(4.0, rel=0.05)
    stop = SlipStop(np.array([1.0, 0.0, 0.0]), free_travel=0.5 * STANDOFF,
                    criteria=PushSettings().slip_criteria())
    x = trace.channels["displacement"]
    early = MotionTrace(np.arange(contact + 12) * 0.002, np.stack(
        [x[: contact + 12], np.zeros(contact + 12), np.zeros(contact + 12)], 1),
        np.zeros((contact + 12, 3)), np.zeros((contact + 12, 6)))
    early.wrench[:, 0] = -force[: contact + 12]
    assert not stop(early)  # the online stop does not fire on the jolt either


def test_sensor_offset_is_removed_from_the_stiction() -> None:
    trace = push_trace(stiction=1.0)
    trace.channels["force"] += 1.5
    label = StictionConverter(PushSettings()).convert(trace)
    assert label.value == pytest.approx(1.0, rel=0.05)


def test_force_that_stops_rising_counts_as_sliding_with_less_confidence() -> None:
    flat = push_trace(stiction=3.0, kinetic=1.0)
    flat.channels["displacement"] = np.arange(1, 6001) * STEP
    force = np.clip(2000.0 * (flat.channels["displacement"] - STANDOFF), 0.0, 3.0)
    flat.channels["force"] = force + np.random.default_rng(1).normal(0.0, 0.02, force.size)
    stalled = StictionConverter(PushSettings()).convert(flat)
    dropped = StictionConverter(PushSettings()).convert(push_trace(stiction=3.0))
    assert stalled.detail["onset"] == "stall"
    assert stalled.value == pytest.approx(3.0, rel=0.05)
    assert stalled.confidence < dropped.confidence


def test_push_that_only_reaches_the_force_limit_raises_saturated() -> None:
    trace = push_trace(kinetic=None, max_force=20.0)
    assert trace.meta["stop_reason"] == "force_limit"
    with pytest.raises(SaturatedReading):
        StictionConverter(PushSettings()).convert(trace)


def test_push_that_never_slides_below_the_limit_is_a_sensor_fault() -> None:
    trace = push_trace(kinetic=None, spring=200.0)  # a soft object squashed, not moved
    with pytest.raises(SensorFault) as failure:
        StictionConverter(PushSettings()).convert(trace)
    assert failure.value.reason == "no_slip"
    assert not isinstance(failure.value, SaturatedReading)


def test_trace_without_contact_raises_no_contact() -> None:
    with pytest.raises(NoContact):
        StictionConverter(PushSettings()).convert(push_trace(contact_at=1.0))


def test_nan_or_empty_trace_raises_invalid_reading() -> None:
    trace = push_trace()
    trace.channels["displacement"][10] = np.inf
    with pytest.raises(InvalidReading):
        StictionConverter(PushSettings()).convert(trace)
    empty = Trace(mode="push")
    empty.add("displacement", np.zeros(0), "m")
    empty.add("force", np.zeros(0), "N")
    with pytest.raises(InvalidReading):
        StictionConverter(PushSettings()).convert(empty)


def test_noise_alone_is_neither_contact_nor_sliding() -> None:
    x = np.arange(1, 3001) * STEP
    noise = np.random.default_rng(2).normal(0.0, 0.1, x.size)
    estimate = stiction_from_trace(x, noise, free_travel=0.5 * STANDOFF, criteria=SlipCriteria())
    assert estimate.contact.index is None
    assert estimate.onset is None


def test_stop_condition_fires_only_after_the_drop() -> None:
    trace = push_trace(stiction=2.0, noise=0.0)
    direction = np.array([1.0, 0.0, 0.0])
    x, f = trace.channels["displacement"], trace.channels["force"]
    stop = SlipStop(direction, free_travel=0.5 * STANDOFF, criteria=PushSettings().slip_criteria())
    peak = int(np.argmax(f))

    def motion(n: int) -> MotionTrace:
        wrench = np.zeros((n, 6))
        wrench[:, 0] = -f[:n]
        pos = np.outer(x[:n], direction)
        return MotionTrace(np.arange(n) * 0.002, pos, pos, wrench)

    assert not stop(motion(peak + 1))
    assert not stop(motion(peak + 3))
    assert stop(motion(peak + 1 + PushSettings().drop_samples))
    assert stop.fired is not None and stop.fired.peak_index == peak


# -- feasibility on the synthetic box view -------------------------------------------


def face_masks(maps: SurfaceMaps) -> dict[str, NDArray[np.bool_]]:
    usable = maps.usable()
    in_band = (maps.height >= 0.01) & (maps.height <= 0.15)
    return {
        "+x": usable & in_band & (maps.normals[..., 0] > 0.99),
        "-y": usable & in_band & (maps.normals[..., 1] < -0.99),
        "top": maps.valid & (maps.normals[..., 2] > 0.99) & (maps.height > 0.09),
        "table": maps.valid & (maps.height < 1e-6),
        "low": maps.valid & (np.abs(maps.normals[..., 2]) < 0.1) & (maps.height < 0.01),
    }


def test_feasibility_accepts_the_visible_side_faces_only() -> None:
    maps = box_on_table_view()
    mask = SideFaceRule(PushSettings(edge_margin=0.0))(maps)
    faces = face_masks(maps)
    assert faces["-y"].sum() > 20  # the front face; +x is seen nearly edge-on, a thin strip
    for name in ("+x", "-y"):
        assert mask[faces[name]].all(), name
    assert mask.sum() == (faces["+x"] | faces["-y"]).sum()
    for name in ("top", "table", "low"):
        assert not mask[faces[name]].any(), name
    assert not mask[~maps.usable()].any()


def test_feasibility_keeps_pushes_away_from_a_faces_ends() -> None:
    """The front face is 16 cm long (x in +-8 cm): its middle stays, its last cm goes."""
    maps = box_on_table_view(96, 128)
    mask = SideFaceRule(PushSettings())(maps)
    front = face_masks(maps)["-y"]
    x = maps.points[..., 0]
    assert mask[front & (np.abs(x) <= 0.05)].all()
    assert not mask[front & (np.abs(x) >= 0.07)].any()
    assert front[np.abs(x) >= 0.07].sum() > 10  # the ends are in view, and refused
    assert not mask[~(front | face_masks(maps)["+x"])].any()


def test_feasibility_refuses_a_normal_that_turns_away_from_its_face() -> None:
    """As a field renders a rounded corner: the push would cross the face at a slant."""
    maps = box_on_table_view(96, 128)
    front = face_masks(maps)["-y"]
    x = maps.points[..., 0]
    strip = front & (np.abs(x) <= 0.004)  # a crease a few pixels wide

    def turned(deg: float) -> NDArray[np.bool_]:
        a = np.radians(deg)
        normals = maps.normals.copy()
        normals[strip] = [np.sin(a), -np.cos(a), 0.0]
        return SideFaceRule(PushSettings())(dataclasses.replace(maps, normals=normals))

    assert turned(5.0)[strip].all()  # the noise of a fitted normal
    assert not turned(30.0)[strip].any()
    assert turned(30.0)[front & (np.abs(x) > 0.04) & (np.abs(x) <= 0.05)].all()


def cylinder_view(radius: float = 0.0375, height: float = 0.10, px: float = 0.003
                  ) -> SurfaceMaps:
    """An upright cylinder seen head-on along +x by an orthographic camera."""
    y = np.arange(-0.06, 0.06 + 1e-9, px)
    z = np.arange(height, 0.0, -px)
    yy, zz = np.meshgrid(y, z)
    hit = np.abs(yy) < radius
    theta = np.arcsin(np.clip(yy / radius, -1.0, 1.0))
    points = np.stack([-radius * np.cos(theta), yy, zz], axis=-1)
    normals = np.stack([-np.cos(theta), np.sin(theta), np.zeros_like(yy)], axis=-1)
    return SurfaceMaps(depth=np.where(hit, 1.0 + points[..., 0], 0.0), points=points,
                       normals=np.where(hit[..., None], normals, 0.0),
                       curvature=np.where(hit, 1.0 / radius, 0.0), valid=hit,
                       camera_position=np.array([-1.0, 0.0, 0.05]))


def test_feasibility_accepts_a_cylinder_where_the_push_points_through_its_axis() -> None:
    maps = cylinder_view()
    mask = SideFaceRule(PushSettings())(maps)
    y, height = maps.points[..., 1], maps.height
    band = maps.valid & (height >= 0.02) & (height <= 0.08)
    assert mask[band & (np.abs(y) <= 0.005)].all()
    assert not mask[band & (np.abs(y) >= 0.03)].any()  # the flanks, seen at a slant


def test_feasibility_rejects_faces_turned_away_from_the_camera() -> None:
    maps = box_on_table_view()
    face = face_masks(maps)["-y"]
    normals = maps.normals.copy()
    normals[face] = [0.0, 1.0, 0.0]  # as if this were the hidden back face
    mask = SideFaceRule(PushSettings())(dataclasses.replace(maps, normals=normals))
    assert not mask[face].any()


# -- primitive on the fake robot ----------------------------------------------------------

FRONT = InteractionTarget(point=(0.08, 0.0, 0.05), normal=(1.0, 0.0, 0.0))


def push(robot: FakeRobot, settings: PushSettings, target: InteractionTarget = FRONT) -> Trace:
    return PushPrimitive(settings).execute(robot, target, WrenchSensor(settings))


def side_robot(**kwargs: float) -> FakeRobot:
    return FakeRobot(surface_point=FRONT.point, surface_normal=FRONT.normal, **kwargs)


def test_push_on_fake_robot_measures_its_stiction() -> None:
    settings = PushSettings(standoff=0.01)
    robot = side_robot(stiffness=2000.0, stiction=2.0, force_noise=0.01)
    trace = push(robot, settings)
    label = StictionConverter(settings).convert(trace)
    check_label(PUSH_MANIFEST.label_space, label)
    assert trace.mode == "push"
    assert trace.meta["stop_reason"] == "condition"
    assert label.value == pytest.approx(2.0, rel=0.05)
    assert label.detail["onset"] == "drop"
    assert label.confidence > 0.7
    assert {"displacement", "force", "time", "wrench"} <= set(trace.channels)


def test_push_stops_soon_after_the_object_slides() -> None:
    settings = PushSettings(standoff=0.01)
    trace = push(side_robot(stiffness=2000.0, stiction=2.0), settings)
    label = StictionConverter(settings).convert(trace)
    x = trace.channels["displacement"]
    assert x[-1] - x[label.detail["peak_index"]] < 1e-3
    assert x[-1] < settings.standoff + settings.max_travel - 0.01


def test_push_approaches_horizontally_and_retreats() -> None:
    settings = PushSettings(standoff=0.01)
    tilted = InteractionTarget(point=FRONT.point, normal=(1.0, 0.0, 0.2))
    robot = side_robot(stiffness=2000.0, stiction=1.0)
    trace = push(robot, settings, tilted)
    assert len(robot.moves) == 2  # approach, then retreat after the guarded moves
    (tool_in, approach), (tool_out, retreat) = robot.moves
    assert tool_in == tool_out == "push_tip"
    np.testing.assert_allclose(approach.position, [0.09, 0.0, 0.05])
    pitch = np.radians(settings.tool_pitch_deg)  # the rod points down, the push is level
    np.testing.assert_allclose(
        approach.rotation[:, 2], [-np.cos(pitch), 0.0, -np.sin(pitch)], atol=1e-12
    )
    np.testing.assert_allclose(trace.meta["push_direction"], [-1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(retreat.position, approach.position)


def test_push_starts_from_rest_in_contact_and_keeps_the_impact_apart() -> None:
    robot = side_robot(stiffness=2000.0, stiction=1.0)
    trace = push(robot, PushSettings(standoff=0.01))
    touch = trace.channels["touch_force"]
    assert touch.max() >= PushSettings().touch_force  # the approach ended on touch
    main = trace.channels["force"]
    free = int((touch < PushSettings().contact_force).cumprod().sum())
    # the main channels hold the free approach, then the push from rest: no impact samples
    np.testing.assert_array_equal(main[:free], touch[:free])
    assert main.size > free and np.all(np.diff(trace.channels["time"]) > 0)


def test_push_on_an_immovable_object_raises_saturated() -> None:
    settings = PushSettings(standoff=0.01, max_force=10.0)
    trace = push(side_robot(stiffness=2000.0, stiction=100.0), settings)
    assert trace.meta["stop_reason"] == "force_limit"
    with pytest.raises(SaturatedReading):
        StictionConverter(settings).convert(trace)


def test_push_refuses_a_horizontal_surface() -> None:
    top = InteractionTarget(point=(0.0, 0.0, 0.1), normal=(0.0, 0.0, 1.0))
    with pytest.raises(InteractionFailed):
        push(FakeRobot(surface_point=top.point), PushSettings(), top)
