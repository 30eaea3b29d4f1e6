"""Each reading's truth at its spot, and a run's readings scored by it."""

from __future__ import annotations

import numpy as np

from probefield.evaluation.scoring import truth_at
from probefield.experiment.run_bookkeeping import reading_scores
from probefield.record.interaction import Interaction, RecordedLabel
from probefield.scenes import load_scene


def test_the_truth_at_a_spot_and_whether_a_boundary_is_near():
    scene = load_scene("tiny-test").scene
    classes = scene.properties["rigidity"].classes
    image = np.full((40, 60), classes.index("soft"), dtype=np.int32)
    image[:, 30:] = classes.index("rigid")
    truth = {"rigidity": image}
    assert truth_at(scene, "rigidity", truth, u=10, v=20) == ("soft", True)
    assert truth_at(scene, "rigidity", truth, u=28, v=20) == ("soft", False)  # 2 px from rigid
    assert truth_at(scene, "rigidity", truth, u=45, v=20) == ("rigid", True)
    assert truth_at(scene, "rigidity", None, u=45, v=20) == (None, None)  # a real robot
    assert truth_at(scene, "rigidity", truth, u=500, v=20) == (None, None)


def _entry(index: int, name: str, truth: str, interior: bool) -> Interaction:
    return Interaction(index=index, mode="poke", property="rigidity", view=0, keyframe=0,
                       pixel=(1, 1), pixel_native=(1.0, 1.0), point=(0.5, 0, 0.05),
                       normal=(0, 0, 1), success=True, truth=truth, truth_interior=interior,
                       label=RecordedLabel(value=0, name=name, confidence=0.9))


def test_a_runs_readings_are_scored_overall_and_away_from_boundaries():
    entries = [_entry(1, "soft", "soft", True), _entry(2, "rigid", "soft", False),
               _entry(3, "rigid", "rigid", True), _entry(4, "soft", "rigid", True)]
    scores = reading_scores(entries)["rigidity"]
    assert scores == {"n": 4, "accuracy": 0.5, "interior_n": 3,
                      "interior_accuracy": 2 / 3}
    assert reading_scores([]) == {}
