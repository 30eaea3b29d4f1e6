"""The example temperature mode: conformance, converter, sensor, feasibility, primitive."""

from __future__ import annotations

import numpy as np
import pytest

from probefield_sdk import InteractionTarget, InvalidReading, SaturatedReading, Trace
from probefield_sdk.testing import FakeRobot, ModeConformance, box_on_table_view
from probefield_temperature import MANIFEST
from probefield_temperature.converter import MeanTemperature
from probefield_temperature.feasibility import FacingSurface
from probefield_temperature.primitive import HoverAndMeasure
from probefield_temperature.sensor import IRThermometer
from probefield_temperature.settings import TemperatureSettings


def temperature_trace(values: list[float]) -> Trace:
    trace = Trace(mode="temperature")
    trace.add("temperature", np.array(values, dtype=float), "degC")
    return trace


class TestTemperatureConformance(ModeConformance):
    plugin = "probefield_temperature"

    def example_traces(self) -> list[Trace]:
        return [temperature_trace([21.0, 21.2, 20.9]), temperature_trace([95.0])]


def test_manifest_is_a_continuous_degc_mode_needing_a_thermometer() -> None:
    space = MANIFEST.label_space
    assert MANIFEST.id == "temperature" and MANIFEST.property == "temperature_c"
    assert space.kind == "continuous" and space.unit == "degC"
    assert (space.minimum, space.maximum) == (-20.0, 150.0) and MANIFEST.loss == "l1"
    assert MANIFEST.needs == ["thermometer"]


def test_label_is_the_mean_and_steady_readings_are_trusted_more() -> None:
    converter = MeanTemperature()
    steady = converter.convert(temperature_trace([36.9, 37.0, 37.1]))
    noisy = converter.convert(temperature_trace([35.0, 37.0, 39.0]))
    assert steady.value == pytest.approx(37.0) and noisy.value == pytest.approx(37.0)
    assert steady.confidence > 0.9 > 0.2 > noisy.confidence
    assert steady.detail["readings"] == 3
    half = converter.convert(temperature_trace([36.5, 37.5]))  # std 0.5 = spread_c
    assert half.confidence == pytest.approx(0.5)


@pytest.mark.parametrize(
    ("values", "error"),
    [
        ([20.0, float("nan")], InvalidReading),
        ([], InvalidReading),
        ([160.0, 170.0], SaturatedReading),
        ([-30.0], SaturatedReading),
    ],
)
def test_unusable_traces_raise_the_sdk_errors(values: list[float], error: type) -> None:
    with pytest.raises(error):
        MeanTemperature().convert(temperature_trace(values))


def test_hover_over_a_42_degree_surface_gives_a_42_degree_label() -> None:
    rng = np.random.default_rng(0)
    point, normal = np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, 1.0])
    robot = FakeRobot(surface_point=point, surface_normal=normal,
                      sensors={"thermometer": lambda p: [42.0 + rng.normal(0.0, 0.05)]})
    settings = TemperatureSettings(readings=6)
    trace = HoverAndMeasure(settings).execute(
        robot, InteractionTarget(point, normal), IRThermometer(settings)
    )
    assert trace.mode == "temperature" and trace.channels["temperature"].shape == (6,)
    [(tool, hover)] = robot.moves  # no retreat: the host's transfer leaves from here
    assert tool == "thermometer"
    assert np.allclose(hover.position, point + TemperatureSettings().standoff_m * normal)
    assert np.allclose(hover.rotation[:, 2], -normal), "the lens must look at the surface"
    label = MeanTemperature(settings).convert(trace)
    assert label.value == pytest.approx(42.0, abs=0.1) and label.confidence > 0.9


def test_nan_from_the_thermometer_is_an_invalid_reading_with_the_arm_left_to_the_host() -> None:
    point, normal = np.zeros(3), np.array([1.0, 0.0, 0.0])
    robot = FakeRobot(surface_point=point, surface_normal=normal,
                      sensors={"thermometer": [float("nan")]})
    with pytest.raises(InvalidReading):
        HoverAndMeasure().execute(robot, InteractionTarget(point, normal), IRThermometer())
    assert len(robot.moves) == 1


def test_sensor_refuses_values_at_the_end_of_its_range() -> None:
    with pytest.raises(SaturatedReading):
        IRThermometer().read(FakeRobot(sensors={"thermometer": [380.0]}))


def test_feasible_pixels_face_the_camera_off_edges_and_above_the_table() -> None:
    maps = box_on_table_view()
    mask = FacingSurface()(maps)
    assert mask.dtype == bool and mask.shape == maps.shape and mask.any()
    assert not np.any(mask & ~maps.usable())
    assert np.all(maps.height[mask] > 0.005)
    cos_view = np.sum(maps.normals * -maps.view_directions, axis=-1)
    assert np.all(cos_view[mask] >= np.cos(np.deg2rad(60.0)))
    assert not FacingSurface(TemperatureSettings(max_view_angle_deg=30.0))(maps).any()


def test_the_example_readme_walks_through_every_module_and_hook():
    from pathlib import Path

    import probefield_temperature

    package = Path(probefield_temperature.__file__).parent
    readme = (package.parent / "README.md").read_text()
    for module in sorted(package.glob("*.py")):
        assert module.name in readme, f"README.md does not explain {module.name}"
    hooks = [name for name in dir(probefield_temperature) if name.startswith("register_")]
    assert hooks
    for hook in hooks:
        assert f"def {hook}(" in readme, f"README.md does not show the {hook} hook"
