"""The one error every config file raises: scene, run config and robot cell alike."""

from __future__ import annotations


class ConfigError(ValueError):
    """A config file or value cannot be used.

    The message has one line per problem, `FILE: yaml.path.to.field: what is wrong`, so a
    user can fix every problem of a file in one go, and the CLI prints it as it is.
    """
