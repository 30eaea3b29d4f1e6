"""Which re-scanned view becomes the interaction view (targets are chosen and the map is
scored in it), and how the arm gets back to it when the planner finds no direct way."""

from __future__ import annotations

import numpy as np
import pytest

from probefield.camera.rgbd import Intrinsics, RGBDFrame
from probefield.camera.scan_view import ScanView
from probefield.experiment.run_state import RunState
from probefield.experiment.scan import interaction_view_first
from probefield.experiment.scene_changes import SceneUpdate
from probefield.maps.table_model import TableModel
from probefield.motion.planner import NO_CLEAR_PATH, PlanningFailed


def view(q: float, robot_fraction: float, valid: float = 1.0) -> ScanView:
    depth = np.zeros((10, 10), np.float32)
    depth.reshape(-1)[: int(valid * 100)] = 1.0
    frame = RGBDFrame(np.zeros((10, 10, 3), np.uint8), depth, np.eye(4),
                      Intrinsics(10, 10, 5.0, 5.0, 5.0, 5.0), 0.0)
    return ScanView(np.full(7, q), frame, int(q), None, robot_fraction)


def test_the_first_scans_view_comes_first_wherever_the_rescan_reached_it() -> None:
    views = [view(1, 0.0), view(2, 0.3), view(0, 0.1)]
    ordered = interaction_view_first(views, np.full(7, 0.0))
    assert [v.keyframe for v in ordered] == [0, 1, 2]


def test_without_it_the_view_that_sees_least_of_the_arm_and_most_of_the_scene() -> None:
    views = [view(1, 0.4), view(2, 0.05, valid=0.5), view(3, 0.05, valid=0.9)]
    ordered = interaction_view_first(views, np.full(7, 9.0))
    assert [v.keyframe for v in ordered] == [3, 1, 2]


class _Planner:
    """Plans between named poses; the pairs in `blocked` have no checked transfer."""

    def __init__(self, start: float, blocked: set[tuple[float, float]],
                 reason: str = "collision") -> None:
        self.at, self.blocked, self.moves, self.reason = start, blocked, [], reason

    def move_joints(self, goal) -> None:
        to = float(np.asarray(goal)[0])
        if (self.at, to) in self.blocked:
            raise PlanningFailed(self.reason, f"no transfer {self.at} -> {to}")
        self.moves.append(to)
        self.at = to


def _return(planner: _Planner, views: list[ScanView]) -> None:
    state = RunState(table=TableModel(0.0), first_view_only=True, views=views)
    SceneUpdate(None, planner, None, None, [], None, None, print).return_to_view(state)


def test_no_way_back_from_here_goes_by_way_of_another_scan_view() -> None:
    planner = _Planner(start=9.0, blocked={(9.0, 0.0), (9.0, 1.0)})
    _return(planner, [view(0, 0.0), view(1, 0.0), view(2, 0.0)])
    assert planner.moves == [2.0, 0.0] and planner.at == 0.0


def test_no_clear_path_from_a_side_face_still_tries_the_other_scan_views() -> None:
    """The planner says `no_clear_path` when the transfer after a retract fails; a scan
    view on the arm's side may still be reachable (gen:material:2's second reading stopped
    a run as stuck with a checked way to view 1 open)."""
    planner = _Planner(start=9.0, blocked={(9.0, 0.0)}, reason=NO_CLEAR_PATH)
    _return(planner, [view(0, 0.0), view(1, 0.0), view(2, 0.0)])
    assert planner.moves == [1.0, 0.0] and planner.at == 0.0


def test_with_no_way_at_all_the_arm_is_left_where_it_is() -> None:
    planner = _Planner(start=9.0, blocked={(9.0, 0.0), (9.0, 1.0), (9.0, 2.0)})
    with pytest.raises(PlanningFailed):
        _return(planner, [view(0, 0.0), view(1, 0.0), view(2, 0.0)])
    assert planner.moves == [] and planner.at == 9.0


def _state(views: list[ScanView], overhead: ScanView | None) -> RunState:
    return RunState(table=TableModel(0.0), first_view_only=True, views=views,
                    overhead=overhead)


def test_after_an_interaction_the_arm_waits_at_the_overhead_view() -> None:
    planner = _Planner(start=9.0, blocked=set())
    state = _state([view(0, 0.0), view(1, 0.0)], overhead=view(5, 0.0))
    SceneUpdate(None, planner, None, None, [], None, None, print).return_to_view(state)
    assert planner.moves == [5.0]


def test_after_a_scene_change_it_goes_to_the_interaction_view_to_capture_it_again() -> None:
    planner = _Planner(start=9.0, blocked=set())
    state = _state([view(0, 0.0), view(1, 0.0)], overhead=view(5, 0.0))
    SceneUpdate(None, planner, None, None, [], None, None, print).return_to_view(
        state, changed=True)
    assert planner.moves == [0.0]


def test_no_way_to_the_overhead_view_from_here_goes_by_way_of_a_scan_view() -> None:
    planner = _Planner(start=9.0, blocked={(9.0, 5.0), (9.0, 0.0)})
    state = _state([view(0, 0.0), view(1, 0.0)], overhead=view(5, 0.0))
    SceneUpdate(None, planner, None, None, [], None, None, print).return_to_view(state)
    assert planner.moves == [1.0, 5.0]
