"""What registering a plugin means: validation, rollback, shared parts, api range."""

from __future__ import annotations

import pytest

from probefield.plugin_host import PluginPreferences, load_plugins
from probefield.plugin_host.switches import PluginSwitches
from probefield_sdk import hookimpl
from probefield_sdk.registry import ModeRegistry, PluginLoadError, UnknownMode


def _manifest(mode_id: str, **changes) -> dict:
    base = dict(
        api_version="1.0", id=mode_id, title=mode_id, property="hardness",
        label_space=dict(kind="continuous", unit="N", minimum=0.0, maximum=5.0), loss="l1",
        sensor="probefield_sdk.testing:FakeRobot", primitive="probefield_sdk.testing:FakeRobot",
        feasibility="probefield_sdk.testing:FakeRobot",
        converter="probefield_sdk.testing:FakeRobot",
    )
    return {**base, **changes}


class TwoModesSecondBad:
    @hookimpl
    def register_modes(self, register):
        register(_manifest("fine"))
        register(_manifest("broken", loss="cross_entropy"))


def test_a_bad_second_mode_rolls_back_the_whole_plugin():
    registry = ModeRegistry()
    record = registry.add_plugin("twomodes", TwoModesSecondBad())
    assert record.status == "failed" and record.stage == "manifest"
    assert "fine" not in registry.modes()
    assert registry.pm.get_plugin("twomodes") is None


def test_strict_registry_raises_with_the_stage_and_fix():
    with pytest.raises(PluginLoadError, match="stage manifest"):
        ModeRegistry(strict=True).add_plugin("twomodes", TwoModesSecondBad())


def test_minor_api_newer_than_host_is_incompatible_older_is_fine():
    class Newer:
        @hookimpl
        def register_modes(self, register):
            register(_manifest("newer", api_version="1.9"))

    class Older:
        @hookimpl
        def register_modes(self, register):
            register(_manifest("older", api_version="1.0"))

    registry = ModeRegistry(host_api="1.2")
    assert registry.add_plugin("newer", Newer()).status == "incompatible"
    assert registry.add_plugin("older", Older()).status == "ok"
    assert "1.0 to 1.2" in registry.plugins["newer"].error


def test_reference_to_missing_module_fails_at_references_stage():
    class Dangling:
        @hookimpl
        def register_modes(self, register):
            register(_manifest("dangle", converter="not_a_module_xyz:Convert"))

    record = ModeRegistry().add_plugin("dangling", Dangling())
    assert (record.status, record.stage) == ("failed", "references")
    assert "not_a_module_xyz" in record.error


def test_shared_sensor_is_usable_by_another_plugins_mode():
    class Shares:
        @hookimpl
        def register_sensors(self, register):
            register("wrench", "probefield_sdk.testing:FakeRobot", "the arm's wrench estimate")

    class Uses:
        @hookimpl
        def register_modes(self, register):
            register(_manifest("user", sensor="wrench"))

    registry = ModeRegistry()
    registry.add_plugin("uses", Uses())
    assert registry.modes() == {} and registry.plugins["uses"].status == "failed"
    registry.add_plugin("shares", Shares())
    assert "user" in registry.modes() and registry.plugins["uses"].status == "ok"
    from probefield_sdk.testing import FakeRobot

    assert registry.resolve("wrench", "sensor") is FakeRobot


def test_unknown_mode_lists_the_known_ones():
    class One:
        @hookimpl
        def register_modes(self, register):
            register(_manifest("alpha"))

    registry = ModeRegistry()
    registry.add_plugin("one", One())
    with pytest.raises(UnknownMode, match="known modes: alpha"):
        registry.get("beta")


def test_allow_list_and_empty_allow_list(site):
    site.add_mode("probefield-keepme", "keepme", mode_id="keepme")
    site.add_mode("probefield-dropme", "dropme", mode_id="dropme")
    only = load_plugins(switches=PluginSwitches(allow=frozenset({"keepme"})))
    assert "keepme" in only.modes() and "dropme" not in only.modes()
    assert only.plugins["dropme"].status == "disabled"
    none = load_plugins(switches=PluginSwitches.from_environment({"PROBEFIELD_PLUGINS": ""}))
    assert none.modes() == {}
    assert all(r.status == "disabled" for name, r in none.plugins.items()
               if name != "probefield")  # the host's own strategies are not a switch's


def test_persisted_disable_list_is_honoured(site):
    site.add_mode("probefield-keepme", "keepme", mode_id="keepme")
    site.add_mode("probefield-dropme", "dropme", mode_id="dropme")
    registry = load_plugins(
        switches=PluginSwitches(), preferences=PluginPreferences(disabled=["probefield-dropme"])
    )
    assert "dropme" not in registry.modes() and "keepme" in registry.modes()
    assert registry.plugins["dropme"].status == "disabled"


def test_strict_environment_switch():
    switches = PluginSwitches.from_environment({"PROBEFIELD_STRICT_PLUGINS": "1"})
    assert switches.strict and switches.allow is None
