"""Finding installed mode plugins and loading each on its own.

Discovery reads entry points of the `probefield.modes` group and imports only the modules
they name (manifests and hook implementations); mode parts stay unimported until a run
needs them, so listing modes never pulls in torch, mujoco or hardware SDKs.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from probefield.plugin_host.preferences import PluginPreferences, load_preferences
from probefield.plugin_host.switches import PluginSwitches
from probefield_sdk.registry import ModeRegistry

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "probefield.modes"

#: The SDK api the core is built against; manifests of api 1.0 .. 1.<minor> load.
HOST_API = "1.5"


@dataclass(frozen=True)
class FoundPlugin:
    """An installed entry point and the distribution that declared it."""

    entry_point: metadata.EntryPoint
    distribution: str | None
    version: str | None

    @property
    def name(self) -> str:
        return self.entry_point.name


def installed_plugins(group: str = ENTRY_POINT_GROUP) -> list[FoundPlugin]:
    """Entry points of `group`, one per (distribution, name), sorted by name."""
    found: dict[tuple[str | None, str], FoundPlugin] = {}
    for entry_point in metadata.entry_points(group=group):
        dist = getattr(entry_point, "dist", None)
        name = dist.metadata["Name"] if dist is not None else None
        version = dist.version if dist is not None else None
        found.setdefault((name, entry_point.name), FoundPlugin(entry_point, name, version))
    return sorted(found.values(), key=lambda p: (p.name, p.distribution or ""))


def _allowed(plugin: FoundPlugin, switches: PluginSwitches, prefs: PluginPreferences) -> str | None:
    """Why the plugin is not to be loaded, or None."""
    names = {plugin.name, plugin.distribution or ""}
    if switches.allow is not None and not names & switches.allow:
        return "not in PROBEFIELD_PLUGINS"
    if names & set(prefs.disabled):
        return "disabled (probefield plugins enable NAME to load it again)"
    return None


def load_plugins(
    *,
    switches: PluginSwitches | None = None,
    preferences: PluginPreferences | None = None,
    plugins: list[FoundPlugin] | None = None,
    preferences_file: Path | None = None,
) -> ModeRegistry:
    """Load every allowed plugin into a fresh registry; broken ones are recorded, not raised.

    One warning line names the broken plugins and the `probefield doctor` command; with
    `PROBEFIELD_STRICT_PLUGINS=1` the first failure is raised instead.
    """
    switches = switches or PluginSwitches.from_environment()
    prefs = preferences if preferences is not None else load_preferences(preferences_file)
    registry = ModeRegistry(host_api=HOST_API, strict=switches.strict, preferred=prefs.prefer)
    _add_builtins(registry)
    for plugin in installed_plugins() if plugins is None else plugins:
        why_not = _allowed(plugin, switches, prefs)
        if why_not:
            registry.add_disabled(
                plugin.name, distribution=plugin.distribution, version=plugin.version, why=why_not
            )
            continue
        registry.load_entry_point(
            plugin.entry_point, distribution=plugin.distribution, version=plugin.version
        )
    broken = registry.broken()
    if broken:
        listed = ", ".join(f"{r.name} ({r.status} at {r.stage})" for r in broken)
        log.warning(
            "%d plugin(s) not usable: %s; run 'probefield doctor' for the reasons and fixes",
            len(broken),
            listed,
        )
    return registry


def _add_builtins(registry: ModeRegistry) -> None:
    """The core's own parts (its strategies), through the same hooks as any plugin's; the
    plugin switches do not apply to them: they are part of the host."""
    from probefield.selection import builtin_plugin

    try:
        version: str | None = metadata.version("probefield")
    except metadata.PackageNotFoundError:  # run from a source tree without installing
        version = None
    registry.add_plugin(builtin_plugin.NAME, builtin_plugin, distribution="probefield",
                        version=version, host=True)


_shared: ModeRegistry | None = None


def shared_registry() -> ModeRegistry:
    """The process-wide registry: discovery runs once, every command reuses it."""
    global _shared
    if _shared is None:
        _shared = load_plugins()
    return _shared


def reset_shared_registry() -> None:
    """Forget the process-wide registry (after changing preferences, or in tests)."""
    global _shared
    _shared = None
