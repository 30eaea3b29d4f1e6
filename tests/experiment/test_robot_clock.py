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


class _SlowThread:
    """A trainer whose background thread managed `done` steps while the arm moved."""

    def __init__(self, done: int) -> None:
        self.done, self.after = done, []

    def start_background(self, budget) -> None:
        self.budget = budget

    def stop_background(self) -> int:
        return self.done

    def train(self, iterations: int | None = None, seconds: float | None = None) -> None:
        self.after.append(iterations)


def test_motion_training_the_simulator_ran_behind_on_is_not_waited_on():
    """On the arm the thread trains through the motion's real seconds; the simulator steps
    them faster, so the thread falls behind and the rest is trained after the motion. That
    catching up is the motion's training, not time the arm stands still for."""
    from probefield.experiment.run_config import TrainingSchedule
    from probefield.experiment.training_budget import MOVING_TRAIN, TrainingBudget

    sim = {"t": 0.0}
    state = RunState(table=TableModel(0.0), first_view_only=True,
                     motion_clock=lambda: sim["t"])
    state.start_clocks()
    trainer = _SlowThread(done=40)
    config = TrainingSchedule(steps_per_second=30.0, motion_steps_per_second=30.0)
    budget = TrainingBudget(trainer, config, lambda: sim["t"], state.phase_s)
    with budget.while_moving():
        sim["t"] += 20.0  # 20 simulated seconds of motion: 600 steps owed, 40 done
    assert trainer.after == [560]
    assert MOVING_TRAIN in state.phase_s and state.phase_s["train"] == 0.0
    assert state.robot_s() == pytest.approx(20.0)
