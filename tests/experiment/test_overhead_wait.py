"""A run on tiny-test with the overhead view (the default): the arm waits over the table
between interactions and looks for disturbances there, the ring's views stay the keyframes,
and targets are still chosen and scored in the ring's interaction view."""

from __future__ import annotations

import json

import numpy as np
import pytest

from probefield.experiment.scene_changes import SceneUpdate
from probefield.experiment.survey import Survey
from probefield.selection.reach import ReachStrategy


@pytest.fixture(scope="module")
def spied(tmp_path_factory: pytest.TempPathFactory):
    """(the record, the joint goals each return went to, the overhead goal, the views the
    disturbance check compared with, the interaction view's camera) of a 2-interaction run."""
    from small_runs import small_run

    returns, compared, seen, tools = [], [], {}, []
    keep_return, keep_disagree = SceneUpdate.return_to_view, Survey.disagreement
    keep_choose = ReachStrategy.choose

    def choose(self, view_maps, allowed, rng):
        tools.append(view_maps.get("tool_point"))
        return keep_choose(self, view_maps, allowed, rng)

    def return_to_view(self, state, changed=False):
        keep_return(self, state, changed)
        returns.append(np.asarray(self.robot.backend.joint_positions(), float))
        seen["overhead"] = state.overhead
        seen["interaction"] = state.views[0]

    def disagreement(self, state, frame):
        compared.append(state.waiting_view())
        return keep_disagree(self, state, frame)

    out = tmp_path_factory.mktemp("run") / "record"
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("PROBEFIELD_CONFIG_DIR", str(tmp_path_factory.mktemp("config")))
        patch.setattr(SceneUpdate, "return_to_view", return_to_view)
        patch.setattr(Survey, "disagreement", disagreement)
        patch.setattr(ReachStrategy, "choose", choose)
        metrics, _ = small_run(out, interactions=2, **{"robot.ideal": True})
    assert metrics["status"] == "finished"
    seen["tools"] = tools
    return out, returns, seen, compared


def test_after_each_interaction_the_arm_is_at_the_overhead_view(spied) -> None:
    _, returns, seen, _ = spied
    overhead = seen["overhead"]
    assert overhead is not None and overhead.keyframe == -1  # a look, not a keyframe
    assert len(returns) == 2
    for q in returns:
        np.testing.assert_allclose(q, overhead.q, atol=0.02)  # where the controller settled
    assert not np.allclose(overhead.q, seen["interaction"].q, atol=0.1)


def test_the_disturbance_check_compares_the_look_from_where_the_arm_waits(spied) -> None:
    _, _, seen, compared = spied
    assert compared and all(view is seen["overhead"] for view in compared)


def test_the_keyframes_are_the_rings_and_targets_are_chosen_in_the_interaction_view(
        spied) -> None:
    out, _, seen, _ = spied
    cameras = json.loads((out / "views.json").read_text())["cameras"]
    interaction = seen["interaction"].frame.pose
    np.testing.assert_allclose(cameras[0]["pose"], interaction, atol=1e-6)
    assert not any(np.allclose(c["pose"], seen["overhead"].frame.pose, atol=1e-3)
                   for c in cameras)
    entries = [json.loads(line) for line in (out / "interactions.jsonl").read_text()
               .splitlines()]
    assert {e["keyframe"] for e in entries} == {seen["interaction"].keyframe}


def test_waiting_overhead_the_choice_among_near_equals_is_not_nearest_the_tool(spied) -> None:
    """From overhead every target is about as far for the arm; "nearest the tool" would
    only mean nearest the table centre (it slowed the generated laundry maps)."""
    _, _, seen, _ = spied
    assert seen["tools"] and all(tool is None for tool in seen["tools"])
