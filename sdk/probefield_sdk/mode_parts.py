"""Turning a registered manifest into live parts, on first use only."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError

from probefield_sdk.errors import validation_problems
from probefield_sdk.manifest import ModeManifest
from probefield_sdk.parts import (
    FeasibilityRule,
    LabelConverter,
    NoSettings,
    Primitive,
    Sensor,
)
from probefield_sdk.registry import ModeRegistry


class ModeSettingsError(ValueError):
    """A run config gave settings the mode does not accept."""


@dataclass
class ModeParts:
    """A mode ready to act: its manifest, validated settings and instantiated parts."""

    manifest: ModeManifest
    settings: BaseModel
    sensor: Sensor
    primitive: Primitive
    feasibility: FeasibilityRule
    converter: LabelConverter


def settings_model(registry: ModeRegistry, manifest: ModeManifest) -> type[BaseModel]:
    if manifest.settings is None:
        return NoSettings
    model = registry.resolve(manifest.settings, "settings")
    if not (isinstance(model, type) and issubclass(model, BaseModel)):
        raise TypeError(
            f"mode {manifest.id!r}: settings {manifest.settings!r} is not a pydantic model class"
        )
    return model


def build_mode(
    registry: ModeRegistry, mode_id: str, settings: Mapping[str, Any] | None = None
) -> ModeParts:
    """Import the mode's parts and build them with its settings (defaults overridden)."""
    manifest = registry.get(mode_id).manifest
    model = settings_model(registry, manifest)
    try:
        validated = model.model_validate(dict(settings or {}))
    except ValidationError as exc:
        problems = validation_problems(exc, top="")
        raise ModeSettingsError(f"settings of mode {mode_id!r}: {problems}") from exc

    def make(role: str) -> Any:
        factory = registry.resolve(getattr(manifest, role), role)
        if not callable(factory):
            raise TypeError(f"mode {mode_id!r}: {role} {getattr(manifest, role)!r} is not callable")
        return factory(validated)

    return ModeParts(
        manifest=manifest,
        settings=validated,
        sensor=make("sensor"),
        primitive=make("primitive"),
        feasibility=make("feasibility"),
        converter=make("converter"),
    )
