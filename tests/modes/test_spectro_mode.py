"""The spectro mode: conformance, classification, calibration, geometry, primitive, drivers."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from probefield_sdk import (
    InteractionTarget,
    InvalidReading,
    SaturatedReading,
    SensorFault,
    SensorTimeout,
    Trace,
)
from probefield_sdk.mode_parts import ModeSettingsError, build_mode
from probefield_sdk.registry import ModeRegistry
from probefield_sdk.testing import FakeRobot, ModeConformance, box_on_table_view
from probefield_spectro import MANIFEST
from probefield_spectro.__main__ import main as cli
from probefield_spectro.bands import CHANNEL_LETTERS, MAX_COUNT, WAVELENGTHS_NM
from probefield_spectro.calibrate import calibrate
from probefield_spectro.calibration_data import (
    CalibrationDataError,
    read_calibration_csv,
    shipped_csv,
    write_calibration_csv,
)
from probefield_spectro.converter import MaterialConverter
from probefield_spectro.feasibility import FacingFlatSurface, chord_clearance, spot_radius_m
from probefield_spectro.hardware import UART_CHANNEL_ORDER, AS7265xI2C, AS7265xUart
from probefield_spectro.make_calibration import calibration_rows
from probefield_spectro.materials import MATERIALS
from probefield_spectro.primitive import HoverAndRead
from probefield_spectro.sensor import SpectrometerSensor
from probefield_spectro.settings import SpectroSettings
from probefield_spectro.simulate import expected_counts, simulate_reading


def spectro_trace(material: str, n: int = 5, seed: int = 7, gain: float = 1.0) -> Trace:
    rng = np.random.default_rng(seed)
    trace = Trace(mode="spectro")
    trace.add("counts", np.stack([simulate_reading(material, rng, gain) for _ in range(n)]),
              "counts")
    trace.add("wavelength_nm", np.array(WAVELENGTHS_NM, dtype=float), "nm")
    return trace


class TestSpectroConformance(ModeConformance):
    plugin = "probefield_spectro"

    def example_traces(self) -> list[Trace]:
        return [spectro_trace("cardboard"), spectro_trace("metal", n=1)]


# -- manifest ------------------------------------------------------------------------


def test_manifest_declares_material_classes_with_table_background() -> None:
    space = MANIFEST.label_space
    assert MANIFEST.id == "spectro" and MANIFEST.property == "material"
    assert space.kind == "categorical" and space.background == "table"
    assert space.classes == list(MATERIALS) and MANIFEST.loss == "cross_entropy"
    assert MANIFEST.needs == ["spectrometer"]


def test_importing_the_plugin_does_not_import_scikit_learn() -> None:
    code = "import sys, probefield_spectro; print('sklearn' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# -- classification ------------------------------------------------------------------


def held_out_swatch_readings(material: str, count: int, seed: int) -> np.ndarray:
    """Readings of `count` new swatches of `material` (colours and finishes the shipped
    calibration never saw), as the honest simulator models a scene's objects."""
    from probefield_spectro.make_calibration import swatch_reading

    rng = np.random.default_rng(seed)
    return np.stack([swatch_reading(material, rng) for _ in range(count)])


def test_readings_of_unseen_colours_are_classified_as_their_material() -> None:
    """The held-out figure docs/simulation.md reports: about 95 % over all materials.
    White ceramic is the hardest: its dyes move the visible bands, and its NIR differs
    from cotton's by a few percent of slope."""
    model = MaterialConverter().model
    per_material = {}
    for material in MATERIALS:
        readings = held_out_swatch_readings(material, 40, 1234 + MATERIALS.index(material))
        per_material[material] = np.mean([p == material for p in model.predict(readings)])
    assert np.mean(list(per_material.values())) >= 0.9, per_material
    assert min(per_material.values()) >= 0.7, per_material


@pytest.mark.parametrize("material", MATERIALS)
def test_ideal_readings_in_the_materials_own_colour_are_classified_as_it(material: str) -> None:
    rng = np.random.default_rng(1234 + MATERIALS.index(material))
    readings = np.stack(
        [simulate_reading(material, rng, gain=rng.uniform(0.8, 1.2)) for _ in range(50)]
    )
    predicted = MaterialConverter().model.predict(readings)
    accuracy = np.mean([p == material for p in predicted])
    assert accuracy >= 0.9, f"{material}: {accuracy:.2f}, predicted {set(predicted)}"


def test_converter_gives_class_index_and_calibrated_probability() -> None:
    label = MaterialConverter().convert(spectro_trace("wool"))
    assert label.value == MATERIALS.index("wool")
    assert label.detail["material"] == "wool"
    assert 0.5 < label.confidence <= 1.0
    assert label.confidence == pytest.approx(max(label.detail["probabilities"].values()), abs=1e-4)
    assert sum(label.detail["probabilities"].values()) == pytest.approx(1.0, abs=1e-3)


def test_classifier_corrects_counts_with_the_dark_and_white_references() -> None:
    data = read_calibration_csv(shipped_csv())
    reference = MaterialConverter().model.pipeline.named_steps["reference"]
    assert np.allclose(reference.transform(data.dark[None]), 0.0)
    assert np.allclose(reference.transform(data.white[None]), 1.0)


def test_converter_refuses_a_trace_with_a_nan_reading() -> None:
    trace = spectro_trace("wood")
    trace.channels["counts"][2, 4] = np.nan
    with pytest.raises(InvalidReading, match="NaN"):
        MaterialConverter().convert(trace)


# -- calibration ---------------------------------------------------------------------


def test_shipped_calibration_regenerates_byte_for_byte(tmp_path: Path) -> None:
    path = write_calibration_csv(tmp_path / "again.csv", calibration_rows())
    assert path.read_bytes() == shipped_csv().read_bytes()


def test_calibrate_reports_cross_validated_accuracy_and_saves_a_usable_model(
    tmp_path: Path,
) -> None:
    report = calibrate(shipped_csv(), out_path=tmp_path / "model.pkl")
    assert report.accuracy >= 0.9 and report.folds == 5
    assert set(report.per_material_recall) == set(MATERIALS)
    assert report.readings == 360 * len(MATERIALS)
    converter = MaterialConverter(SpectroSettings(model_path=tmp_path / "model.pkl"))
    assert converter.convert(spectro_trace("ceramic")).detail["material"] == "ceramic"


def test_cli_calibrate_prints_the_accuracy(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli(["calibrate", str(shipped_csv())]) == 0
    assert "cross-validated accuracy" in capsys.readouterr().out


def test_user_calibration_csv_setting_trains_on_that_file(tmp_path: Path) -> None:
    rows = calibration_rows(seed=5, per_material=15, materials=("wood", "metal"))
    csv_path = write_calibration_csv(tmp_path / "mine.csv", rows)
    converter = MaterialConverter(SpectroSettings(calibration_csv=csv_path))
    assert converter.model.classes == ("metal", "wood")
    assert converter.convert(spectro_trace("metal")).value == MATERIALS.index("metal")


def test_a_missing_calibration_file_is_a_settings_error_before_any_run(
    mode_registry: ModeRegistry, register_mode: Callable[..., list[str]]
) -> None:
    register_mode("probefield_spectro")
    with pytest.raises(ModeSettingsError, match="calibration_csv"):
        build_mode(mode_registry, "spectro", {"calibration_csv": "/no/such/readings.csv"})


def _write(tmp_path: Path, lines: list[str]) -> Path:
    path = tmp_path / "readings.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def _good_lines() -> list[str]:
    lines = shipped_csv().read_text().splitlines()
    keep = ("_dark", "_white", "wood", "metal")
    return lines[:1] + [ln for ln in lines[1:] if ln.split(",")[0] in keep]


def test_bad_count_names_file_line_column_and_fix(tmp_path: Path) -> None:
    lines = _good_lines()
    cells = lines[2].split(",")
    cells[7] = "lots"  # the 560nm column
    lines[2] = ",".join(cells)
    path = _write(tmp_path, lines)
    with pytest.raises(CalibrationDataError) as err:
        read_calibration_csv(path)
    message = str(err.value)
    assert str(path) in message and "line 3" in message and "'560nm'" in message
    assert "'lots'" in message and "raw counts" in message


def _rename_first_header(lines: list[str]) -> list[str]:
    return [lines[0].replace("material", "label"), *lines[1:]]


def _wrong_band(lines: list[str]) -> list[str]:
    return [lines[0].replace("940nm", "950nm"), *lines[1:]]


def _unknown_material(lines: list[str]) -> list[str]:
    return [*lines, "granite" + lines[-1][lines[-1].index(","):]]


def _no_white(lines: list[str]) -> list[str]:
    return [ln for ln in lines if not ln.startswith("_white")]


def _five_wood(lines: list[str]) -> list[str]:
    wood = [ln for ln in lines if ln.startswith("wood,")]
    return [ln for ln in lines if not ln.startswith("wood,")] + wood[:5]


def _short_row(lines: list[str]) -> list[str]:
    return [*lines, "wood,1,2"]


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (_rename_first_header, "line 1, column 1"),
        (_wrong_band, "unknown columns ['950nm']"),
        (_unknown_material, "unknown material 'granite'"),
        (_no_white, "no '_white' row"),
        (_five_wood, "too few readings {'wood': 5}"),
        (_short_row, "3 cells, the header has 19"),
    ],
)
def test_bad_csv_is_reported_with_where_and_what_to_do(
    tmp_path: Path, edit: Callable[[list[str]], list[str]], expected: str
) -> None:
    path = _write(tmp_path, edit(_good_lines()))
    with pytest.raises(CalibrationDataError, match=r"readings\.csv: ") as err:
        read_calibration_csv(path)
    assert expected in str(err.value)


def test_cli_reports_a_bad_csv_without_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _write(tmp_path, ["material,410nm"])
    assert cli(["calibrate", str(path)]) == 2
    assert "missing columns" in capsys.readouterr().err


# -- sensor and simulation -----------------------------------------------------------


def test_sensor_refuses_nan_wrong_shape_and_saturated_readings() -> None:
    sensor = SpectrometerSensor()
    good = expected_counts("wood")
    assert np.array_equal(sensor.read(FakeRobot(sensors={"spectrometer": good})), good)
    with pytest.raises(InvalidReading, match="NaN"):
        sensor.read(FakeRobot(sensors={"spectrometer": np.where(np.arange(18) == 3, np.nan, 1)}))
    with pytest.raises(InvalidReading, match="shape"):
        sensor.read(FakeRobot(sensors={"spectrometer": np.ones(6)}))
    bright = simulate_reading("_white", np.random.default_rng(0), gain=2.0)
    assert bright.max() == MAX_COUNT
    with pytest.raises(SaturatedReading, match="full scale"):
        sensor.read(FakeRobot(sensors={"spectrometer": bright}))


def test_simulated_noise_scales_and_vanishes_at_zero() -> None:
    rng = np.random.default_rng(0)
    assert np.allclose(simulate_reading("metal", rng, noise=0.0),
                       np.round(expected_counts("metal")))
    spread = np.std([simulate_reading("metal", rng)[6] for _ in range(200)])
    assert 0.01 < spread / expected_counts("metal")[6] < 0.1


# -- feasibility ---------------------------------------------------------------------


def test_feasible_pixels_are_on_the_box_off_its_edges_and_face_the_camera() -> None:
    maps = box_on_table_view()
    mask = FacingFlatSurface()(maps)
    assert mask.dtype == bool and mask.shape == maps.shape and mask.any()
    assert not np.any(mask & ~maps.valid)
    assert not np.any(mask & maps.boundary)
    assert np.all(maps.height[mask] > SpectroSettings().min_height_m)
    table = maps.valid & (maps.height < 1e-3) & (maps.normals[..., 2] > 0.9)
    assert table.any() and not np.any(mask & table), "no table pixel may be feasible"
    top = maps.usable() & (maps.normals[..., 2] > 0.9) & (maps.height > 0.09)
    assert np.any(mask & top)
    strict = FacingFlatSurface(SpectroSettings(max_view_angle_deg=50.0))(maps)
    assert strict.sum() < mask.sum() and not np.any(strict & top), "top face is ~56 deg off"


def test_max_spot_outside_keeps_a_reading_where_its_whole_spot_lies_on_the_top() -> None:
    """The 4.1 cm spot takes in whatever lies under it: near a top's edge it reads the
    table too, a mixture the classifier labels as surely as a pure reading."""
    above = {"eye": (0.0, 0.001, 0.45), "height": 120, "width": 160}
    maps = box_on_table_view(box_half=(0.04, 0.04, 0.05), **above)
    strict = SpectroSettings(max_spot_outside=0.1)
    mask = FacingFlatSurface(strict)(maps)
    top = maps.valid & (maps.height > 0.09)
    assert mask.any() and not np.any(mask & ~top)
    clearance = chord_clearance(0.1) * spot_radius_m(strict)  # 1.4 cm
    xy = np.abs(maps.points[mask][:, :2])
    assert xy.max() <= 0.04 - clearance + 0.003  # within a pixel of the bound
    centre = np.linalg.norm(maps.points[..., :2], axis=-1) < 0.005
    assert np.all(mask[centre & top])
    # the default (0.5) asks nothing beyond the boundary mask: readings reach the edge
    loose = FacingFlatSurface()(maps)
    assert np.abs(maps.points[loose][:, :2]).max() > 0.04 - 0.005
    # a top narrower than the spot's clearance has no pixel to read on
    small = box_on_table_view(box_half=(0.012, 0.012, 0.05), **above)
    assert not FacingFlatSurface(strict)(small).any()


def test_curved_surfaces_are_infeasible() -> None:
    maps = box_on_table_view()
    curved = type(maps)(**{**maps.__dict__, "curvature": np.full(maps.shape, 100.0)})
    assert not FacingFlatSurface()(curved).any()
    assert FacingFlatSurface(SpectroSettings(max_curvature=200.0))(curved).any()


# -- primitive -----------------------------------------------------------------------


def test_hover_and_read_on_fake_robot_labels_the_material() -> None:
    rng = np.random.default_rng(3)
    point, normal = np.array([0.1, 0.0, 0.1]), np.array([0.0, 0.0, 1.0])
    robot = FakeRobot(surface_point=point, surface_normal=normal,
                      sensors={"spectrometer": lambda p: simulate_reading("cotton", rng)})
    settings = SpectroSettings(readings=4)
    trace = HoverAndRead(settings).execute(
        robot, InteractionTarget(point, normal), SpectrometerSensor(settings)
    )
    assert trace.mode == "spectro" and trace.channels["counts"].shape == (4, 18)
    assert trace.units["counts"] == "counts"
    assert list(trace.channels["wavelength_nm"]) == list(WAVELENGTHS_NM)
    [(tool, reading_pose)] = robot.moves  # no retreat: the host's transfer leaves from here
    assert tool == "spectrometer"
    assert np.allclose(reading_pose.position, point + SpectroSettings().standoff_m * normal)
    assert np.allclose(reading_pose.rotation[:, 2], -normal), "window must face the surface"
    assert MaterialConverter().convert(trace).value == MATERIALS.index("cotton")


def test_a_failed_reading_raises_with_the_arm_at_the_reading_pose() -> None:
    point, normal = np.zeros(3), np.array([0.0, -1.0, 0.0])
    robot = FakeRobot(surface_point=point, surface_normal=normal,
                      sensors={"spectrometer": np.full(18, np.nan)})
    with pytest.raises(InvalidReading):
        HoverAndRead().execute(robot, InteractionTarget(point, normal), SpectrometerSensor())
    [(_, where)] = robot.moves  # the host's return leaves from the reading pose
    assert np.allclose(where.position, point + SpectroSettings().standoff_m * normal)


# -- hardware drivers against fakes --------------------------------------------------


class FakeSerial:
    """Answers AT commands like an AS7265x; `None` as a reply means silence."""

    def __init__(self, replies: dict[str, str | None]) -> None:
        self.replies = replies
        self.written: list[str] = []
        self.pending = b""
        self.closed = False

    def write(self, data: bytes) -> int:
        command = data.decode().strip()
        self.written.append(command)
        reply = self.replies.get(command, "OK\r\n")
        if reply is not None:
            self.pending += reply.encode()
        return len(data)

    def read_until(self, expected: bytes = b"\n", size: int | None = None) -> bytes:
        cut = self.pending.find(expected)
        cut = len(self.pending) if cut < 0 else cut + len(expected)
        chunk, self.pending = self.pending[:cut], self.pending[cut:]
        return chunk

    def reset_input_buffer(self) -> None:
        self.pending = b""

    def close(self) -> None:
        self.closed = True


def _by_device_order(value_of: dict[str, float]) -> str:
    return ", ".join(f"{value_of[letter]:.2f}" for letter in UART_CHANNEL_ORDER)


def test_uart_driver_parses_atcdata_into_wavelength_order_with_bulbs_on() -> None:
    # ATCDATA lists the dies in turn: NIR (R-W), visible (G-L), UV (A-F)
    device_order_nm = (
        "610, 680, 730, 760, 810, 860, 560, 585, 645, 705, 900, 940, 410, 435, 460, 485, 510, 535"
    )
    fake = FakeSerial({"ATCDATA": device_order_nm + " OK\r\n"})
    with AS7265xUart(serial=fake, timeout_s=0.05, settle_s=0.0) as sensor:
        values = sensor.read()
    assert list(values) == list(WAVELENGTHS_NM)
    at = fake.written.index("ATCDATA")
    assert fake.written[at - 3:at] == ["ATLED1=100", "ATLED3=100", "ATLED5=100"]
    assert fake.written[at + 1:] == ["ATLED1=0", "ATLED3=0", "ATLED5=0"]
    assert fake.closed


def test_uart_driver_raw_counts_and_errors() -> None:
    counts = {letter: float(i) for i, letter in enumerate(CHANNEL_LETTERS)}
    fake = FakeSerial({"ATDATA": _by_device_order(counts) + " OK\n", "ATCDATA": "ERROR\n"})
    sensor = AS7265xUart(serial=fake, timeout_s=0.05, settle_s=0.0)
    assert np.array_equal(sensor.read_raw(), np.arange(18.0))
    with pytest.raises(SensorFault, match="ERROR"):
        sensor.read()
    assert fake.written[-1] == "ATLED5=0", "bulbs go off even when the read fails"
    fake.replies["ATCDATA"] = "1.0, 2.0, 3.0 OK\n"
    with pytest.raises(InvalidReading, match="3 values"):
        sensor.read()
    fake.replies["ATCDATA"] = None
    with pytest.raises(SensorTimeout, match="ATCDATA"):
        sensor.read()


def test_uart_driver_times_out_when_the_board_is_silent() -> None:
    with pytest.raises(SensorTimeout, match="'AT'"):
        AS7265xUart(serial=FakeSerial({"AT": None}), timeout_s=0.02)


class FakeQwiic:
    """The qwiic_as7265x.QwiicAS7265x calls the I2C driver makes."""

    kLedWhite, kLedIr, kLedUv = 0, 1, 2
    kMeasurementMode6ChanOneShot = 3

    def __init__(self, ready_after: int = 2) -> None:
        self.ready_after = ready_after
        self.polls = 0
        self.bulbs: set[int] = set()
        self.bulbs_during_read: set[int] = set()
        for letter, nm in zip(CHANNEL_LETTERS, WAVELENGTHS_NM, strict=True):
            setattr(self, f"get_calibrated_{letter.lower()}", self._value(float(nm)))
            setattr(self, f"get_{letter.lower()}", self._value(float(nm) * 10))

    def _value(self, v: float) -> Callable[[], float]:
        def get() -> float:
            self.bulbs_during_read |= self.bulbs
            return v
        return get

    def is_connected(self) -> bool:
        return True

    def begin(self) -> bool:
        return True

    def disable_indicator(self) -> None: ...
    def set_gain(self, gain: int) -> None: ...
    def set_integration_cycles(self, cycles: int) -> None: ...
    def set_measurement_mode(self, mode: int) -> None: ...

    def enable_bulb(self, bulb: int) -> None:
        self.bulbs.add(bulb)

    def disable_bulb(self, bulb: int) -> None:
        self.bulbs.discard(bulb)

    def data_available(self) -> bool:
        self.polls += 1
        return self.ready_after is not None and self.polls > self.ready_after


def test_i2c_driver_reads_calibrated_channels_in_wavelength_order() -> None:
    device = FakeQwiic()
    sensor = AS7265xI2C(device=device)
    assert np.array_equal(sensor.read(), np.array(WAVELENGTHS_NM, dtype=float))
    assert device.bulbs_during_read == {0, 1, 2} and not device.bulbs
    device.polls = 0
    assert np.array_equal(sensor.read_raw(), 10 * np.array(WAVELENGTHS_NM, dtype=float))


def test_i2c_driver_times_out_without_data() -> None:
    device = FakeQwiic(ready_after=None)  # type: ignore[arg-type]
    with pytest.raises(SensorTimeout):
        AS7265xI2C(device=device, timeout_s=0.02).read()
    assert not device.bulbs
