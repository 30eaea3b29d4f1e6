"""The honest spectrometer (docs/simulation.md): a reading integrates the sensor's spot,
which grows with standoff and mixes what lies under it; each object's spectrum follows its
own colour in the visible and its material in the NIR; `ideal` gives the axis alone."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from world_queries import reach_along_x, scene_object, top_centre

from probefield.sim.sim_robot import SimRobot
from probefield.sim.surface_probe import probe_surface
from probefield_sdk import Pose, Trace
from probefield_sdk.simulation import SpotHit, SurfaceSample
from probefield_spectro.converter import MaterialConverter
from probefield_spectro.materials import MATERIALS
from probefield_spectro.simulate import noisy_counts
from probefield_spectro.simulated_sensor import FIELD_OF_VIEW_DEG, spot_signal
from probefield_spectro.surface_spectra import object_reflectance

DOWN = np.array([0.0, 0.0, -1.0])
UP = np.array([0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def objects(build_robot) -> SimRobot:
    return build_robot("material-objects")


def spot_at(robot: SimRobot, point: np.ndarray, standoff: float) -> Counter:
    """Share of the spot's light on each object, the spectrometer `standoff` above."""
    robot.move_to(Pose.approaching(point + standoff * UP, DOWN), tool="spectrometer")
    surface = probe_surface(robot.world, "spectrometer", FIELD_OF_VIEW_DEG)
    assert surface is not None
    shares: Counter = Counter()
    for hit in surface.spot:
        shares[hit.object] += hit.weight
    return shares


def test_the_spot_grows_with_standoff_and_takes_in_the_table_beside_an_edge(objects):
    obj = scene_object(objects.world, "wood-block")
    near_edge = top_centre(objects.world, "wood-block") + [reach_along_x(obj) - 0.012, 0, 0]
    close, far = spot_at(objects, near_edge, 0.015), spot_at(objects, near_edge, 0.055)
    assert close["wood-block"] == pytest.approx(1.0)
    # 4.1 cm across at 5.5 cm (+-20.5 deg): the spot reaches 8 mm past the edge
    assert far["table"] > 0.05 and far["wood-block"] > 0.5


def readings(spot: tuple[SpotHit, ...], seed: int, count: int = 5) -> Trace:
    rng = np.random.default_rng(seed)
    counts = np.stack([noisy_counts(spot_signal(spot), rng) for _ in range(count)])
    return Trace(channels={"counts": counts})


def hit(name: str, material: str, weight: float, colour=None) -> SpotHit:
    return SpotHit(object=name, material=material, distance_m=0.055, incidence_deg=0.0,
                   weight=weight, colour=colour)


def dithered(weights: list[float], colour, seed: int, material: str = "wood") -> Trace:
    """Readings of spots moved apart (`dither_m`): reading i sees `weights[i]` of the
    object and the rest of the table."""
    rng = np.random.default_rng(seed)
    table = (0.45, 0.36, 0.28)
    counts = []
    for w in weights:
        spot = (hit("block", material, w, colour),) if w >= 1.0 else (
            hit("block", material, w, colour), hit("table", "table", 1.0 - w, table))
        counts.append(noisy_counts(spot_signal(spot), rng))
    return Trace(channels={"counts": np.stack(counts),
                           "offset_m": np.zeros((len(weights), 3))})


def test_spots_moved_across_a_boundary_read_with_less_confidence_than_the_object():
    """One 50/50 spot reads as surely as the object (its 18 bands fit one material's
    curve to 0.3-2.5 %: benchmarks/spectro_mixtures.py); spots moved 1 cm apart across
    the boundary disagree, and the label says so."""
    converter = MaterialConverter()
    wood = (0.79, 0.63, 0.42)
    pure = [converter.convert(dithered([1.0] * 5, wood, seed)) for seed in range(10)]
    # centre on the edge; the ring's spots 1 cm inside, 1 cm outside and two along it
    mixed = [converter.convert(dithered([0.5, 0.85, 0.5, 0.15, 0.5], wood, seed))
             for seed in range(10)]
    assert all(label.detail["material"] == "wood" for label in pure)
    assert np.mean([p.detail["agreement"] for p in pure]) > 0.95
    # measured: 0.58 against 0.91
    assert np.mean([m.confidence for m in mixed]) < np.mean([p.confidence for p in pure]) - 0.2


@pytest.mark.parametrize("name", ["wood-block", "cardboard-box"])
def test_a_dithered_reading_at_an_edge_keeps_the_objects_class(objects, registry,
                                                                       name):
    from probefield_sdk import InteractionTarget
    from probefield_sdk.mode_parts import build_mode
    from probefield_spectro.primitive import HoverAndRead
    from probefield_spectro.settings import SpectroSettings

    mode = build_mode(registry, "spectro")
    primitive = HoverAndRead(SpectroSettings(dither_m=0.01))
    obj = scene_object(objects.world, name)
    top = top_centre(objects.world, name)
    labels = {}
    for where, point in (("centre", top), ("edge", top + [reach_along_x(obj) - 0.004, 0, 0])):
        trace = primitive.execute(objects, InteractionTarget(point, UP), mode.sensor)
        assert trace.channels["offset_m"].shape == (5, 3)
        labels[where] = mode.converter.convert(trace)
    assert labels["centre"].detail["material"] == obj.material
    # 4 mm inside the edge the spots, 4 cm across and moved 1 cm, still read mostly the top
    # and the table beside it dimly: the label stays the object's, no surer than at the
    # centre, less sure by how much of the table the spots take in (wood-block 0.90 ->
    # 0.75, cardboard-box 0.94 -> 0.94 in one run)
    assert labels["edge"].detail["material"] == obj.material
    assert labels["edge"].confidence <= labels["centre"].confidence + 0.02


def test_dither_offsets_lie_on_a_ring_in_the_surface_plane():
    from probefield_spectro.primitive import dither_offsets

    normal = np.array([0.3, -0.2, 0.93])
    offsets = dither_offsets(normal, 5, 0.01)
    assert np.allclose(offsets[0], 0.0)
    assert np.allclose(np.linalg.norm(offsets[1:], axis=1), 0.01)
    assert np.allclose(offsets @ (normal / np.linalg.norm(normal)), 0.0)
    assert np.allclose(dither_offsets(normal, 5, 0.0), 0.0)


def test_two_plastics_of_different_colours_differ_in_the_visible_not_in_the_nir():
    red = object_reflectance("plastic", np.array([0.8, 0.1, 0.1]))
    blue = object_reflectance("plastic", np.array([0.1, 0.2, 0.8]))
    visible, nir = slice(0, 10), slice(13, 18)  # 410-645 nm, 760-940 nm
    assert np.max(np.abs(red[visible] - blue[visible])) > 0.1
    np.testing.assert_allclose(red[nir], blue[nir], rtol=1e-9)
    assert MATERIALS.index("plastic") >= 0


class Recording:
    """A sensor model that keeps what the simulator handed it."""

    field_of_view_deg = FIELD_OF_VIEW_DEG

    def __init__(self) -> None:
        self.seen: list[SurfaceSample | None] = []

    def read(self, surface, rng):
        self.seen.append(surface)
        return np.zeros(18)


@pytest.mark.parametrize("ideal", [False, True], ids=["honest", "ideal"])
def test_the_ideal_switch_hands_the_sensor_its_axis_alone(build_robot, ideal):
    robot = build_robot("material-objects", ideal=ideal)
    recording = Recording()
    robot.sensors["spectrometer"] = recording
    point = top_centre(robot.world, "wood-block")
    robot.move_to(Pose.approaching(point + 0.055 * UP, DOWN), tool="spectrometer")
    robot.read_sensor("spectrometer")
    surface = recording.seen[-1]
    assert surface is not None and surface.object == "wood-block"
    if ideal:
        assert surface.spot == () and surface.colour is None
    else:
        assert len(surface.spot) > 20 and surface.colour is not None
        assert sum(h.weight for h in surface.spot) == pytest.approx(1.0)
