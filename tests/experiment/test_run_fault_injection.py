"""Faults injected into a real run's mode (the SDK kit's `FaultInjector`): each is a failed
interaction with its reason, its pixel masked, and the run goes on to succeed again."""

from __future__ import annotations

from importlib.resources import files

import numpy as np
import pytest
from small_runs import IDEAL, SMALL

from probefield.bench.fault_runs import SCENE_OF_MODE, run_with_faults
from probefield.experiment.experimenter import FAILED_RADIUS_PX
from probefield_sdk.testing.faults import FAULTS

#: The ideal models: an injected fault must be the only failure.
SHORT = {**{k: v for k, v in SMALL.items() if k != "scene"}, **IDEAL}


def test_a_hang_a_wrong_shape_and_a_raise_mid_motion_are_recorded_and_the_run_goes_on(
        tmp_path):
    faults = {2: "sensor_hangs", 3: "sensor_wrong_shape", 4: "primitive_raises_mid_motion"}
    metrics, entries, injectors = run_with_faults(
        tmp_path / "run", "poke", faults, timeout_s=0.3, **{**SHORT, "interactions": 5})
    assert metrics["status"] == "finished" and len(entries) == 5
    assert all(i.fired for i in injectors)
    assert [e.success for e in entries] == [True, False, False, False, True]
    assert [e.reason for e in entries[1:4]] == ["timeout", "invalid_reading",
                                                "primitive_error"]
    assert "did not answer within 0.3 s" in entries[1].message
    assert "shape (7,), its spec declares (6,)" in entries[2].message
    assert "after its first guarded_move" in entries[3].traceback
    assert metrics["failures"] == {"timeout": 1, "invalid_reading": 1, "primitive_error": 1}
    # each failed pixel and a disc around it are masked: no later pick in that view lands there
    for n, failed in enumerate(entries[1:4], start=1):
        for later in entries[n + 1:]:
            if later.view == failed.view:
                assert np.hypot(*np.subtract(later.pixel, failed.pixel)) > FAILED_RADIUS_PX
    # the arm came back from the raise mid-motion: the next press measured the surface
    assert entries[4].label is not None and entries[4].reading is not None


def test_an_object_that_failed_two_readings_is_not_asked_again(tmp_path):
    """`selection.unreadable_after` (2): two failed readings on one object's top mask that
    whole top, so the next poke goes to another object. tiny-test with a 640 px camera:
    at its own 160 px every pixel of its tilted view is a depth step, so it has no
    surfaces to mask."""
    text = files("probefield.scenes").joinpath("builtin/tiny-test.yaml").read_text()
    text = text.replace("  width: 160\n  height: 120\n  fx: 153.75\n  fy: 153.75\n",
                        "  width: 640\n  height: 480\n  fx: 615\n  fy: 615\n")
    scene = tmp_path / "tiny-640.yaml"
    scene.write_text(text.replace("name: tiny-test", "name: tiny-test-640"))
    _, entries, _ = run_with_faults(tmp_path / "run", "poke",
                                    {2: "sensor_nan", 3: "sensor_nan"},
                                    **{**SHORT, "scene": str(scene), "interactions": 4})
    box = {"soft-box": np.array([0.50, -0.10]), "rigid-box": np.array([0.50, 0.10])}

    def on(entry) -> str:
        return min(box, key=lambda name: np.linalg.norm(entry.reading_point()[:2] - box[name]))

    assert [e.reason for e in entries[1:3]] == ["invalid_reading"] * 2
    assert on(entries[1]) == on(entries[2]), "both faults should fall on one box"
    assert entries[3].rejected.get("unreadable", 0) > 0
    assert on(entries[3]) != on(entries[1])


@pytest.mark.slow
@pytest.mark.parametrize("mode", list(SCENE_OF_MODE))
def test_every_fault_of_the_matrix_is_recorded_and_the_run_goes_on(tmp_path, mode):
    """`benchmarks/fault_matrix.py`, one mode per test: every fault in one run."""
    from probefield.bench.fault_runs import fault_batches, fault_matrix_run

    rows = [row for n, batch in enumerate(fault_batches(mode))
            for row in fault_matrix_run(tmp_path / f"run-{n}", mode, batch)]
    assert [r.fault for r in rows] == list(FAULTS)
    bad = [r.as_dict() for r in rows if not (r.fired and r.ok)]
    assert not bad, bad
