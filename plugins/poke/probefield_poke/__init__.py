"""probefield mode `poke`: press a top surface and label it rigid or soft.

Only the manifest and the hook live here, so discovery imports nothing but the SDK; the
parts are named by reference and imported when a run first needs them. The graded
variant (`poke-graded`, in `probefield_poke.graded`) is a plugin of its own.
"""

from __future__ import annotations

from collections.abc import Callable

from probefield_poke.label_spaces import RIGIDITY_LABELS
from probefield_sdk import API_VERSION, ModeManifest, hookimpl

__version__ = "0.1.0"

#: The parts, shared with the graded variant, which differs only in labels and settings.
POKE_PARTS = {
    "sensor": "probefield_sdk.sensors:WrenchSensor",
    "primitive": "probefield_poke.primitive:PokePrimitive",
    "feasibility": "probefield_poke.feasibility:TopSurfaceRule",
    "converter": "probefield_poke.converter:RigidityConverter",
}

POKE_MANIFEST = ModeManifest(
    api_version=API_VERSION,
    id="poke",
    title="Poke (rigidity)",
    description="Presses the tool slowly into an upward-facing surface on a force limit, fits "
    "the slope of force against displacement after contact and labels the surface rigid "
    "(slope at or above rigid_threshold, default 1000 N/m) or soft.",
    property="rigidity",
    label_space=RIGIDITY_LABELS,
    loss="cross_entropy",
    needs=["wrench"],
    settings="probefield_poke.settings:PokeSettings",
    reading_plot=("displacement", "force"),
    **POKE_PARTS,
)


@hookimpl
def register_modes(register: Callable[[ModeManifest], None]) -> None:
    register(POKE_MANIFEST)
