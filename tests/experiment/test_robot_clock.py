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
    state.waited_s.update({"train": 3.0, "select": 0.5, "mesh": 0.25})
    state.phase_s.update({"train": 7.0, "select": 0.5, "mesh": 0.25,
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
    """A trainer whose background thread gets `done` steps through each motion (fewer
    where the motion's budget is smaller)."""

    def __init__(self, done: int) -> None:
        self.done, self.after, self.limits = done, [], []

    def start_background(self, limit) -> None:
        self.limits.append(limit)

    def stop_background(self) -> int:
        return min(self.done, self.limits[-1]()) if self.limits[-1] else self.done

    def train(self, iterations: int | None = None, seconds: float | None = None) -> None:
        self.after.append(iterations)


def _simulated(trainer, config):
    """(the simulator's clock, the run's state, a training budget on that clock)."""
    from probefield.experiment.training_budget import TrainingBudget

    sim = {"t": 0.0}
    state = RunState(table=TableModel(0.0), first_view_only=True,
                     motion_clock=lambda: sim["t"])
    state.start_clocks()
    return sim, state, TrainingBudget(trainer, config, lambda: sim["t"], state.phase_s,
                                      state.waited_s)


def test_motion_training_the_simulator_ran_behind_on_is_not_waited_on():
    """On the arm the thread trains through the motion's real seconds; the simulator steps
    them faster, so the thread falls behind and the rest is trained after the motion. That
    catching up is the motion's training, not time the arm stands still for."""
    from probefield.experiment.run_config import TrainingSchedule
    from probefield.experiment.training_budget import MOVING_TRAIN

    trainer = _SlowThread(done=40)
    config = TrainingSchedule(steps_per_second=30.0, motion_steps_per_second=30.0)
    sim, state, budget = _simulated(trainer, config)
    with budget.while_moving():
        sim["t"] += 20.0  # 20 simulated seconds of motion: 600 steps owed, 40 done
    assert trainer.after == [560]
    assert MOVING_TRAIN in state.phase_s and state.phase_s["train"] == 0.0
    assert state.robot_s() == pytest.approx(20.0)


class _LoadedMachine:
    """A trainer whose steps take `step_s` wall seconds each: a machine busy with more."""

    def __init__(self, step_s: float) -> None:
        self.step_s, self.steps = step_s, 0

    def train(self, iterations: int | None = None, seconds: float | None = None) -> None:
        import time
        assert iterations is not None  # a step-count budget, never a time-bound one
        time.sleep(iterations * self.step_s)
        self.steps += iterations


def test_training_at_a_configured_rate_costs_the_arm_its_budget_however_slow_the_machine():
    """The bench trains at `steps_per_second`, so a loaded machine trains the same steps,
    only slower; its robot time must not grow with the load either, or the same run's
    time to 0.9 would depend on what ran beside it."""
    from probefield.experiment.run_config import TrainingSchedule

    config = TrainingSchedule(steps_per_second=20.0)
    times = []
    for step_s in (0.0, 0.02):  # idle, then a step every 20 ms: 2.5x slower than 20 steps/s
        trainer = _LoadedMachine(step_s)
        sim, state, budget = _simulated(trainer, config)
        sim["t"] += 5.0
        wall = budget.train(0.5)
        assert trainer.steps == 10
        times.append((state.robot_s(), wall))
    (idle, _), (loaded, loaded_wall) = times
    assert loaded_wall >= 0.2  # the loaded machine did take longer
    assert idle == pytest.approx(5.5) and loaded == pytest.approx(5.5)


def test_a_resumed_run_counts_the_earlier_sessions_waiting_from_the_record():
    """Robot time sums over sessions; a record written before `waited_s` was kept counts
    its phases' wall seconds, as it did then."""
    for previous, waited in (
            ({"phase_s": {"train": 9.0, "select": 1.0, "act": 50.0},
              "waited_s": {"train": 4.0, "select": 1.0}}, 5.0),
            ({"phase_s": {"train": 9.0, "select": 1.0, "act": 50.0}}, 10.0)):
        state = RunState(table=TableModel(0.0), first_view_only=True,
                         motion_clock=lambda: 0.0)
        state.continue_clocks({"wall_s": 100.0, "motion_s": 20.0, **previous})
        state.start_clocks()
        assert state.robot_s() == pytest.approx(20.0 + waited)
        assert state.wall_s() == pytest.approx(100.0, abs=0.05)


def test_the_scan_fits_while_the_arm_moves_between_views_and_the_rest_after():
    """The scan's fitting budget trains in the moves between views, at the standing rate
    (a real arm's thread trains through them); only what is left waits after the last."""
    from probefield.experiment.run_config import TrainingSchedule
    from probefield.experiment.training_budget import FitWhileMoving

    trainer = _SlowThread(done=10)
    config = TrainingSchedule(steps_per_second=30.0, motion_steps_per_second=1.0)
    sim, state, budget = _simulated(trainer, config)
    fit = FitWhileMoving(budget, 30.0)  # 900 steps
    for _ in range(3):  # three 5 s moves: 150 steps each, 10 by the thread, 140 owed
        with fit.moving():
            sim["t"] += 5.0
    assert trainer.after == [140, 140, 140] and fit.steps == 450
    assert fit.remaining_s() == pytest.approx(15.0)
    budget.train(fit.remaining_s())
    assert trainer.after[-1] == 450
    assert state.robot_s() == pytest.approx(15.0 + 15.0)  # motion + the rest of the fit

    long_moves = FitWhileMoving(budget, 2.0)  # 60 steps, less than one move is worth
    with long_moves.moving():
        sim["t"] += 5.0
    with long_moves.moving():
        sim["t"] += 5.0
    assert long_moves.steps == 60 and long_moves.remaining_s() == 0.0
    assert trainer.after[-1] == 50  # the cap: 60 of the move's 150, 10 by the thread
