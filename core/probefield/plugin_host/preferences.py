"""The user's persisted plugin choices: which plugins are disabled, who provides a mode.

Stored as YAML in the probefield config directory ($PROBEFIELD_CONFIG_DIR, else
$XDG_CONFIG_HOME/probefield, else ~/.config/probefield) so choices survive reinstalling.
"""

from __future__ import annotations

import os
from pathlib import Path

import yaml
from pydantic import BaseModel, ConfigDict, Field

from probefield.config.errors import ConfigError
from probefield.config.loading import load_yaml_model


class PreferencesError(ConfigError):
    """The preferences file exists but cannot be used; the message names file and field."""


class PluginPreferences(BaseModel):
    """Contents of plugins.yaml."""

    model_config = ConfigDict(extra="forbid")

    disabled: list[str] = Field(
        default_factory=list, description="Plugin (entry point) or distribution names not loaded."
    )
    prefer: dict[str, str] = Field(
        default_factory=dict,
        description="Mode id -> plugin name to use when several plugins register that id.",
    )


def config_dir() -> Path:
    explicit = os.environ.get("PROBEFIELD_CONFIG_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "probefield"


def preferences_path() -> Path:
    return config_dir() / "plugins.yaml"


def load_preferences(path: Path | None = None) -> PluginPreferences:
    path = path or preferences_path()
    if not path.exists():
        return PluginPreferences()
    try:
        return load_yaml_model(path, PluginPreferences, allow_empty=True,
                               error=PreferencesError)
    except PreferencesError as exc:
        raise PreferencesError(f"{exc}\n{path}: fix or delete the file (it only holds "
                               "'probefield plugins' choices)") from None


def save_preferences(preferences: PluginPreferences, path: Path | None = None) -> Path:
    """Write atomically, so an interrupted write never leaves a truncated file."""
    path = path or preferences_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump(preferences.model_dump(), sort_keys=True))
    tmp.replace(path)
    return path
