"""probefield mode `push`: push a side face until the object slides, label its stiction.

Only the manifest and the hook live here, so discovery imports nothing but the SDK; the
parts are named by reference and imported when a run first needs them.
"""

from __future__ import annotations

from collections.abc import Callable

from probefield_push.label_spaces import STICTION_LABELS
from probefield_sdk import API_VERSION, ModeManifest, hookimpl

__version__ = "0.1.0"

PUSH_MANIFEST = ModeManifest(
    api_version=API_VERSION,
    id="push",
    title="Push (stiction)",
    description="Pushes a side face horizontally and slowly until the object starts to "
    "slide, and labels the point with the peak force before sliding (N). Pushing moves "
    "the object, so the field switches to single-frame optimisation after each push.",
    property="stiction",
    label_space=STICTION_LABELS,
    loss="l1",
    changes_scene=True,
    needs=["wrench"],
    sensor="probefield_sdk.sensors:WrenchSensor",
    primitive="probefield_push.primitive:PushPrimitive",
    feasibility="probefield_push.feasibility:SideFaceRule",
    converter="probefield_push.converter:StictionConverter",
    settings="probefield_push.settings:PushSettings",
    reading_plot=("time", "force"),
)


@hookimpl
def register_modes(register: Callable[[ModeManifest], None]) -> None:
    register(PUSH_MANIFEST)
