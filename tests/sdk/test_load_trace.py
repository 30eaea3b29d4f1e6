"""A recorded interaction comes back as the trace its converter saw, for regression tests."""

from __future__ import annotations

import numpy as np
import pytest

from probefield.record.interaction import Interaction, RecordedLabel
from probefield.record.run_record import RunRecord
from probefield_poke.converter import RigidityConverter
from probefield_poke.primitive import PokePrimitive
from probefield_poke.settings import PokeSettings
from probefield_sdk import InteractionTarget
from probefield_sdk.sensors import WrenchSensor
from probefield_sdk.testing import FakeRobot, load_trace

TOP = InteractionTarget(point=(0.0, 0.0, 0.1), normal=(0.0, 0.0, 1.0))


def entry(index: int, **changes: object) -> Interaction:
    fields: dict[str, object] = {"success": True, **changes}
    return Interaction(index=index, mode="poke", property="rigidity", view=0, keyframe=0,
                       pixel=(1, 2), pixel_native=(4.0, 8.0), point=TOP.point,
                       normal=TOP.normal, **fields)


@pytest.fixture
def record(tmp_path):
    """A record as the run writes it: a soft poke (1), a failed one without trace (2)."""
    settings = PokeSettings()
    trace = PokePrimitive(settings).execute(
        FakeRobot.soft_spring(TOP.point, TOP.normal, force_noise=0.02), TOP,
        WrenchSensor(settings))
    label = RigidityConverter(settings).convert(trace)
    run = RunRecord.create(tmp_path / "run", "modes: [poke]\n")
    first = entry(1, reading=trace.summary(), label=RecordedLabel(
        value=label.value, name="soft", confidence=label.confidence, detail=label.detail))
    first.trace_file = run.write_trace(1, trace.channels)
    run.append_interaction(first)
    run.append_interaction(entry(2, success=False, reason="no_ik", message="out of reach"))
    return run.root, trace, label


def test_a_recorded_trace_loads_back_whole_and_relabels_the_same(record):
    root, original, label = record
    loaded = load_trace(root, 1)
    assert loaded.mode == "poke"
    assert set(loaded.channels) == set(original.channels)
    for name, values in original.channels.items():
        np.testing.assert_array_equal(loaded.channels[name], values)
        assert loaded.units[name] == original.units[name]
    assert loaded.meta["stop_reason"] == original.meta["stop_reason"]
    assert loaded.meta["standoff"] == original.meta["standoff"]
    again = RigidityConverter(PokeSettings()).convert(loaded)
    assert again.value == label.value and again.confidence == pytest.approx(label.confidence)


def test_an_interaction_without_a_trace_says_why(record):
    root, _, _ = record
    with pytest.raises(LookupError, match=r"interaction 2 .* kept no trace: .*\(no_ik\)"):
        load_trace(root, 2)


def test_an_index_the_record_lacks_names_the_ones_it_has(record):
    root, _, _ = record
    with pytest.raises(LookupError, match=r"has no interaction 9; it holds interactions 1\.\.2"):
        load_trace(root, 9)


def test_a_folder_that_is_not_a_record_is_refused_with_what_to_give(tmp_path):
    with pytest.raises(FileNotFoundError, match="is not a run record"):
        load_trace(tmp_path, 1)
