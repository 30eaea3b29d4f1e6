"""Robot time: what a run costs the arm, the same however fast this machine simulates."""

from __future__ import annotations

import pytest

from probefield.experiment.run_state import RunState
from probefield.maps.table_model import TableModel


def test_in_the_simulator_robot_time_is_motion_by_its_clock_plus_the_computing_waited_on():
    sim = {"t": 100.0}
    state = RunState(table=TableModel(0.0), first_view_only=True,
                     motion_clock=lambda: sim["t"])
    state.start_clocks()
    sim["t"] += 12.5  # the arm moved 12.5 simulated seconds
    state.phase_s.update({"train": 3.0, "select": 0.5, "mesh": 0.25,
                          "act": 40.0, "record": 9.0, "scan": 30.0})  # wall, while moving
    assert state.motion_s() == pytest.approx(12.5)
    assert state.robot_s() == pytest.approx(12.5 + 3.0 + 0.5 + 0.25)


def test_a_resumed_run_adds_its_motion_to_the_earlier_sessions():
    sim = {"t": 0.0}
    state = RunState(table=TableModel(0.0), first_view_only=True,
                     motion_clock=lambda: sim["t"], previous_motion_s=50.0)
    state.start_clocks()
    sim["t"] = 7.0
    assert state.motion_s() == pytest.approx(57.0)


def test_on_a_real_arm_robot_time_is_the_wall_time():
    state = RunState(table=TableModel(0.0), first_view_only=True)
    state.start_clocks()
    state.phase_s["train"] = 1000.0  # already inside the wall time, not added again
    assert state.motion_s() is None
    assert state.robot_s() == pytest.approx(state.wall_s(), abs=0.05)
