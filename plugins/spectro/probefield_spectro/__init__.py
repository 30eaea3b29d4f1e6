"""probefield-spectro: classify surface material with an 18-band AS7265x spectrometer.

This module is what the `probefield.modes` entry point names. It holds the manifest and
the hook only and imports nothing heavy (no scikit-learn, no hardware SDK), because the
host imports it at discovery just to list the mode; the parts the manifest names are
imported when a run first needs them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from probefield_sdk import API_VERSION, CategoricalLabels, ModeManifest, hookimpl
from probefield_spectro.materials import BACKGROUND, MATERIALS

__version__ = "0.1.0"

MANIFEST = ModeManifest(
    api_version=API_VERSION,
    id="spectro",
    title="Spectrometer (material)",
    description=(
        "Holds an AS7265x 18-band spectrometer 5.5 cm off a flat, camera-facing surface, "
        "averages a few readings and classifies the material from its 410-940 nm "
        "reflectance shape with an RBF SVM (dark/white corrected, L2-normalised)."
    ),
    property="material",
    label_space=CategoricalLabels(classes=list(MATERIALS), background=BACKGROUND),
    loss="cross_entropy",
    needs=["spectrometer"],
    # not clean on a boundary: the AS7265x integrates a spot 4.1 cm across at its standoff,
    # and on a boundary it reads a mixture of both sides about as surely as a pure one
    # (docs/simulation.md); the entropy ridge along the map's boundaries is eroded away
    boundary_readings=False,
    sensor="probefield_spectro.sensor:SpectrometerSensor",
    primitive="probefield_spectro.primitive:HoverAndRead",
    feasibility="probefield_spectro.feasibility:FacingFlatSurface",
    converter="probefield_spectro.converter:MaterialConverter",
    settings="probefield_spectro.settings:SpectroSettings",
    reading_plot=("wavelength_nm", "counts"),
)


@hookimpl
def register_modes(register: Callable[[Any], None]) -> None:
    """Register the spectro mode's manifest."""
    register(MANIFEST)


@hookimpl
def register_simulated_sensors(register: Callable[..., None]) -> None:
    """Model of the spectrometer for the simulator (imported only when a sim run needs it)."""
    register(
        "spectrometer", "probefield_spectro.simulated_sensor:SimulatedSpectrometer",
        "AS7265x reading of the faced surface's material reflectance",
    )


@hookimpl
def register_commands(register: Callable[..., None]) -> None:
    """`probefield spectro calibrate READINGS.csv [--out MODEL]`."""
    register("spectro", "probefield_spectro.__main__:main",
             "spectrometer tools: calibrate a material classifier from labelled readings")
