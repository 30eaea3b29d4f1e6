"""The conformance kit catches what a run would reject, and passes what a run accepts.

A mode author trusts a green kit to mean "the host will take my labels": every branch of
the converter is driven (a rigid block, a soft spring and a sliding box), each label is
checked against the label space, and the trace's mode id is the host's business.
"""

from __future__ import annotations

import pytest

from probefield_poke import POKE_PARTS
from probefield_poke.label_spaces import RIGIDITY_LABELS
from probefield_sdk import API_VERSION, ModeManifest
from probefield_sdk.testing import ModeConformance, assert_mode_conforms


def poke_like(mode_id: str, **changes: object) -> ModeManifest:
    return ModeManifest.model_validate({
        "api_version": API_VERSION, "id": mode_id, "title": "A poke", "property": "rigidity",
        "label_space": RIGIDITY_LABELS.model_dump(), "loss": "cross_entropy",
        "needs": ["wrench"], "settings": "probefield_poke.settings:PokeSettings",
        **POKE_PARTS, **changes,
    })


def test_a_primitive_reused_under_another_mode_id_passes_the_kit():
    # the poke primitive writes trace.mode "poke" from its settings; reused under another
    # id it cannot know that id, so the kit (like the host) stamps it
    report = assert_mode_conforms(poke_like("stiffness-check"), faults=False)
    assert report.trace is not None and report.trace.mode == "stiffness-check"
    assert {o.trace.mode for o in report.surfaces.values() if o.trace} == {"stiffness-check"}


SOFT_OUTSIDE_THE_SPACE = """
from probefield_poke.converter import RigidityConverter
from probefield_sdk import Label


class SoftOutOfSpace(RigidityConverter):
    # a converter bug a single stiff fake surface never shows: soft maps to class 7
    def convert(self, trace):
        label = RigidityConverter.convert(self, trace)
        if label.detail["class"] == "soft":
            return Label(value=7, confidence=label.confidence, detail=label.detail)
        return label
"""


def test_a_converter_that_maps_soft_outside_the_label_space_fails_the_kit(site):
    site.add_plugin("probefield-badsoft", "badsoft_converter", SOFT_OUTSIDE_THE_SPACE)
    # id "poke", so the trace the poke primitive stamps matches whichever kit runs this
    manifest = poke_like("poke", converter="badsoft_converter:SoftOutOfSpace")
    with pytest.raises(AssertionError) as failure:
        assert_mode_conforms(manifest)
    message = str(failure.value)
    assert "mode 'poke'" in message and "soft_spring" in message
    assert "class index 7 is outside 0..2" in message


def test_a_converter_that_confuses_the_two_sides_fails_the_authors_expectation():
    with pytest.raises(AssertionError, match="soft_spring: 'soft', expected 'rigid'"):
        assert_mode_conforms(poke_like("poke"), expected={"soft_spring": "rigid"})


def test_an_expectation_on_an_unknown_surface_names_the_known_ones():
    with pytest.raises(AssertionError, match="the fake surfaces are"):
        assert_mode_conforms(poke_like("poke"), expected={"foam": "soft"})


NEVER_LABELS = """
from probefield_sdk import NoContact


class NeverTouches:
    def __init__(self, settings):
        self.settings = settings

    def convert(self, trace):
        raise NoContact("this converter never finds contact")
"""


def test_a_mode_that_labels_no_fake_surface_fails_with_each_surfaces_reason(site):
    site.add_plugin("probefield-never", "never_converter", NEVER_LABELS)
    with pytest.raises(AssertionError) as failure:
        assert_mode_conforms(poke_like("poke", converter="never_converter:NeverTouches"))
    message = str(failure.value)
    for surface in ("rigid_block", "soft_spring", "sliding_box"):
        assert f"{surface}: failed (no_contact" in message


def test_the_kit_reports_each_surfaces_label_for_authors_to_assert_on():
    report = assert_mode_conforms("probefield_poke", faults=False)
    classes = {name: RIGIDITY_LABELS.classes[int(o.label.value)]
               for name, o in report.surfaces.items() if o.label is not None}
    assert classes["rigid_block"] == "rigid" and classes["soft_spring"] == "soft"
    assert report.surfaces["sliding_box"].failure is not None  # a top that slides: no fit


class TestConformanceClassRunsTheExpectations(ModeConformance):
    plugin = "probefield_poke"
    expected = {"rigid_block": "rigid", "soft_spring": "soft"}

    def test_its_expectations_are_checked(self):
        self.expected = {"rigid_block": "soft"}
        with pytest.raises(AssertionError, match="rigid_block: 'rigid', expected 'soft'"):
            self.test_mode_runs_on_fake_surfaces_and_labels_within_its_space()
