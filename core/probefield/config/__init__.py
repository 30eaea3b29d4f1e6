"""Config files: one YAML loader, one error shape, relative paths resolved in one place."""

from probefield.config.errors import ConfigError
from probefield.config.kinds import KINDS, ConfigKind, detect_kind
from probefield.config.loading import (
    ReferencedFileError,
    format_errors,
    load_referenced,
    load_yaml_model,
    read_yaml,
    validate_model,
)
from probefield.config.paths import ConfigPath, resolve_path

__all__ = [
    "KINDS",
    "ConfigError",
    "ConfigKind",
    "ConfigPath",
    "ReferencedFileError",
    "detect_kind",
    "format_errors",
    "load_referenced",
    "load_yaml_model",
    "read_yaml",
    "resolve_path",
    "validate_model",
]
