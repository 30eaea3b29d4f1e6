"""One rule names a mode's distribution, package and property from its id."""

from __future__ import annotations

import re

import pytest

from probefield_sdk import ModeManifest
from probefield_sdk.naming import MODE_ID_PATTERN, mode_names


def test_a_hyphenated_id_gives_every_name_the_package_needs():
    names = mode_names("hardness-tap")
    assert names.distribution == "probefield-hardness-tap"
    assert names.package == "probefield_hardness_tap"
    assert names.property == "hardness_tap"
    assert names.entry_point == "hardness-tap"
    assert names.title == "Hardness tap"


@pytest.mark.parametrize("mode_id", ["poke", "poke-graded", "hardness-tap", "a1-b2-c3", "x" * 40])
def test_every_name_the_rule_accepts_is_a_valid_manifest_id_and_package(mode_id):
    names = mode_names(mode_id)
    assert re.match(MODE_ID_PATTERN, mode_id)
    assert names.package.isidentifier() and re.match(r"^[a-z][a-z0-9_]*$", names.property)
    ModeManifest.model_validate({
        "api_version": "1.0", "id": mode_id, "title": names.title, "property": names.property,
        "label_space": {"kind": "continuous", "unit": "N", "minimum": 0, "maximum": 1},
        "loss": "l1", "sensor": f"{names.package}.parts:S", "primitive": f"{names.package}:P",
        "feasibility": f"{names.package}:F", "converter": f"{names.package}:C",
    })


@pytest.mark.parametrize("bad", ["Tap", "tap_hardness", "-tap", "tap-", "tap--x", "9tap", ""])
def test_an_id_outside_the_rule_is_refused_with_the_rule(bad):
    with pytest.raises(ValueError, match="joined by single hyphens"):
        mode_names(bad)
