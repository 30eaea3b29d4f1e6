"""The manifest a mode declares before any of its code is imported.

The host reads, validates and lists a mode from its manifest alone; the heavy parts
(sensor, primitive, feasibility rule, label converter) are named by reference and imported
only when a run needs them, so discovery stays fast and a broken part cannot break listing.
"""

from __future__ import annotations

import re
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from probefield_sdk.naming import MODE_ID_MAX_LENGTH, MODE_ID_PATTERN

#: The SDK api version this package implements, "MAJOR.MINOR". A host accepts manifests of
#: the same major version whose minor version is not newer than the one it was built with.
API_VERSION = "1.5"

#: Seconds the host waits for one sensor read unless a manifest sets `sensor_timeout_s`. The
#: built-in sensors answer in milliseconds; a real spectrometer at its longest integration
#: time takes about a second.
DEFAULT_SENSOR_TIMEOUT_S = 10.0

_REF = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_][\w.]*$")
_SHARED_NAME = re.compile(r"^[a-z][a-z0-9_\-]*$")

#: Capabilities a backend may offer. Modes may name others (a third-party sensor); the host
#: then refuses the mode on any robot that does not report that name.
KNOWN_CAPABILITIES = ("wrench", "rgbd", "spectrometer", "thermometer", "gripper")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class CategoricalLabels(_Strict):
    """Discrete classes; the field learns a softmax head over them."""

    kind: Literal["categorical"] = "categorical"
    classes: list[str] = Field(min_length=2, description="Class names, index = label value.")
    background: str | None = Field(
        default=None,
        description="Class given automatically to the table plane and out-of-reach points.",
    )

    @field_validator("classes")
    @classmethod
    def _unique(cls, classes: list[str]) -> list[str]:
        dupes = sorted({c for c in classes if classes.count(c) > 1})
        if dupes:
            raise ValueError(f"class names must be unique, repeated: {dupes}")
        if any(not c.strip() for c in classes):
            raise ValueError("class names must not be empty")
        return classes

    @model_validator(mode="after")
    def _background_is_a_class(self) -> CategoricalLabels:
        if self.background is not None and self.background not in self.classes:
            raise ValueError(
                f"background {self.background!r} is not one of the classes {self.classes}"
            )
        return self

    def index(self, name: str) -> int:
        """Class index of `name`; a ValueError lists the valid names."""
        try:
            return self.classes.index(name)
        except ValueError:
            raise ValueError(f"unknown class {name!r}; expected one of {self.classes}") from None


class ContinuousLabels(_Strict):
    """A physical quantity; the field learns a value head (and its uncertainty)."""

    kind: Literal["continuous"] = "continuous"
    unit: str = Field(min_length=1, description="SI-style unit of the value, e.g. 'N'.")
    minimum: float = Field(description="Smallest value a measurement can legitimately have.")
    maximum: float = Field(description="Largest value a measurement can legitimately have.")
    background: float | None = Field(
        default=None, description="Value given automatically to the table plane, if any."
    )

    @model_validator(mode="after")
    def _ordered_range(self) -> ContinuousLabels:
        if not self.minimum < self.maximum:
            raise ValueError(f"minimum ({self.minimum}) must be below maximum ({self.maximum})")
        return self

    def contains(self, value: float) -> bool:
        return self.minimum <= value <= self.maximum


LabelSpace = Annotated[CategoricalLabels | ContinuousLabels, Field(discriminator="kind")]

LossKind = Literal["cross_entropy", "l1"]
_LOSS_FOR_KIND = {"categorical": "cross_entropy", "continuous": "l1"}


def _check_ref(value: str, *, allow_shared: bool) -> str:
    if _REF.match(value):
        return value
    if allow_shared and _SHARED_NAME.match(value):
        return value
    shared = " or the name of a part shared through a register_* hook" if allow_shared else ""
    raise ValueError(f"{value!r} is not a 'package.module:attribute' reference{shared}")


class ModeManifest(_Strict):
    """Everything the host needs to list, validate and plan a mode, without importing it."""

    api_version: str = Field(
        pattern=r"^\d+\.\d+$", description="SDK api version the mode targets, 'MAJOR.MINOR'."
    )
    id: str = Field(
        pattern=MODE_ID_PATTERN,
        max_length=MODE_ID_MAX_LENGTH,
        description="Unique mode id used on the command line and in configs; new ids are "
        "lower-case words joined by hyphens (`probefield_sdk.naming.mode_names`).",
    )
    title: str = Field(min_length=1, description="Human title, e.g. 'Poke (rigidity)'.")
    description: str = Field(default="", description="One paragraph for `probefield modes show`.")
    property: str = Field(
        pattern=r"^[a-z][a-z0-9_]*$",
        description="Scene property the mode measures (e.g. 'rigidity'); names the field head "
        "and the simulator's ground truth.",
    )
    label_space: LabelSpace
    loss: LossKind = Field(description="'cross_entropy' for categorical, 'l1' for continuous.")
    changes_scene: bool = Field(
        default=False,
        description="True when acting moves things (push): the field switches to single-frame "
        "optimisation after each interaction.",
    )
    boundary_readings: bool = Field(
        default=False,
        description="True when a reading on the edge between two regions of the map is as "
        "clean as one inside a region (a sensor that reads a point, not an area): the "
        "entropy strategy then keeps the ridge of uncertainty along the map's class "
        "boundaries, where such readings move a boundary to its true place. False (poke, "
        "push, and the spectrometer, whose 4 cm spot mixes both sides of an edge): that "
        "ridge is suppressed, since a reading there straddles two regions.",
    )
    needs: list[str] = Field(
        default_factory=list, description="Robot capabilities required, e.g. ['wrench']."
    )
    sensor: str = Field(description="Reference to the sensor factory.")
    primitive: str = Field(description="Reference to the action primitive factory.")
    feasibility: str = Field(description="Reference to the feasibility rule factory.")
    converter: str = Field(description="Reference to the label converter factory.")
    sensor_timeout_s: float = Field(
        default=DEFAULT_SENSOR_TIMEOUT_S,
        gt=0,
        le=600,
        description="Seconds one sensor read may take; a read that has not returned by then "
        "is abandoned and the interaction recorded as failed with reason 'timeout' (api 1.3).",
    )
    settings: str | None = Field(
        default=None,
        description="Reference to a pydantic model of the mode's tunables (limits, thresholds); "
        "its defaults apply unless a run config overrides them.",
    )
    reading_plot: tuple[str, str] | None = Field(
        default=None,
        description="The (x, y) channels of a reading's trace that show a person what was "
        "measured, e.g. ('displacement', 'force') for a poke; the viewer and the report "
        "plot them. None: the first 1-D channel against 'time' if the trace has one, else "
        "against its sample index (api 1.4).",
    )

    @field_validator("sensor", "primitive")
    @classmethod
    def _shareable_ref(cls, value: str) -> str:
        return _check_ref(value, allow_shared=True)

    @field_validator("feasibility", "converter", "settings")
    @classmethod
    def _module_ref(cls, value: str | None) -> str | None:
        return None if value is None else _check_ref(value, allow_shared=False)

    @field_validator("needs")
    @classmethod
    def _capability_names(cls, needs: list[str]) -> list[str]:
        bad = [n for n in needs if not _SHARED_NAME.match(n)]
        if bad:
            raise ValueError(f"capability names must be lower-case identifiers, got {bad}")
        return sorted(set(needs))

    @model_validator(mode="after")
    def _loss_matches_labels(self) -> ModeManifest:
        expected = _LOSS_FOR_KIND[self.label_space.kind]
        if self.loss != expected:
            raise ValueError(
                f"loss {self.loss!r} does not fit a {self.label_space.kind} label space; "
                f"use loss: {expected!r}"
            )
        return self

    def references(self) -> dict[str, str]:
        """The part references by role, for resolution and diagnostics."""
        refs = {
            "sensor": self.sensor,
            "primitive": self.primitive,
            "feasibility": self.feasibility,
            "converter": self.converter,
        }
        if self.settings is not None:
            refs["settings"] = self.settings
        return refs


def parse_api_version(text: str) -> tuple[int, int]:
    """'1.2' -> (1, 2); a ValueError names the bad text."""
    match = re.fullmatch(r"(\d+)\.(\d+)", text.strip())
    if not match:
        raise ValueError(f"api_version {text!r} is not 'MAJOR.MINOR'")
    return int(match.group(1)), int(match.group(2))


def api_compatible(requested: str, host: str = API_VERSION) -> bool:
    """Same major version and a minor version the host already knows."""
    req_major, req_minor = parse_api_version(requested)
    host_major, host_minor = parse_api_version(host)
    return req_major == host_major and req_minor <= host_minor
