"""How much the field trains: budgets given in seconds, as wall time or as a step count.

With `training.steps_per_second` a budget of S seconds is S x rate optimiser steps, so a
run trains the same whatever else loads the machine (the bench relies on it), and the arm
is counted as waiting S seconds for it (robot time), however long the steps took here. While the
arm moves, training runs in a thread; on a simulator its budget is counted by the
simulator's clock, so that too comes out the same on a loaded machine.
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from probefield.experiment.run_config import TrainingSchedule
from probefield.field.trainer import FieldTrainer

log = logging.getLogger(__name__)

#: `phase_s` key of the motion's training that the thread fell behind on and that runs
#: after the motion in the simulator; not in `RunState.robot_s` (on the arm it is the
#: thread's, while the arm moves).
MOVING_TRAIN = "train_moving"


@dataclass
class MotionTime:
    """Wall seconds of a motion, training thread included, owed training not; and the
    training steps the motion was worth (the thread's and, in the simulator, those owed)."""

    seconds: float = 0.0
    steps: int = 0


class TrainingBudget:
    """Trains `trainer` for budgets in seconds; `clock`: the simulator's, None on a real arm."""

    def __init__(self, trainer: FieldTrainer, config: TrainingSchedule,
                 clock: Callable[[], float] | None, phase_s: Counter[str],
                 waited_s: Counter[str]) -> None:
        self.trainer, self.config, self.clock = trainer, config, clock
        self.phase_s, self.waited_s = phase_s, waited_s

    def train(self, seconds: float) -> float:
        """Train for `seconds` of budget; the wall seconds it took."""
        start = time.perf_counter()
        rate = self.config.steps_per_second
        steps = round(seconds * rate) if seconds > 0 and rate is not None else 0
        if seconds > 0 and rate is None:
            self.trainer.train(seconds=seconds)
        elif steps > 0:
            self.trainer.train(iterations=steps)
        elapsed = time.perf_counter() - start
        self.phase_s["train"] += elapsed
        # at the configured rate the steps take steps / rate on the machine the rate was
        # measured on, whatever else loads this one; time-bound, the wall time is the budget
        self.waited_s["train"] += elapsed if rate is None else steps / rate
        return elapsed

    def motion_budget(self, rate: float | None = None, cap: int | None = None
                      ) -> Callable[[], int] | None:
        """With `steps_per_second` on a simulator, the steps the training while the arm
        moves is worth so far: `rate` (`motion_steps_per_second` by default) per simulated
        second since now, at most `cap`; None: time-bound, as on a real arm."""
        if self.config.steps_per_second is None or self.clock is None:
            return None
        rate = self.config.motion_steps_per_second if rate is None else rate
        clock, start = self.clock, self.clock()
        if cap is None:
            return lambda: round(rate * (clock() - start))
        return lambda: min(cap, round(rate * (clock() - start)))

    @contextmanager
    def while_moving(self, phase: str | None = "act", rate: float | None = None,
                     cap: int | None = None) -> Iterator[MotionTime]:
        """Train in a thread while the block moves the arm, then train what the motion's
        budget (`motion_budget(rate, cap)`) is still owed; the yielded `MotionTime` holds
        the block's wall seconds, added to `phase_s[phase]`, and the steps."""
        timing = MotionTime()
        start = time.perf_counter()
        budget = self.motion_budget(rate, cap)
        background = self.config.background
        if background:
            self.trainer.start_background(budget)
        try:
            yield timing
        finally:
            done = self.trainer.stop_background()
            timing.seconds = time.perf_counter() - start
            timing.steps = done
            if phase is not None:
                self.phase_s[phase] += timing.seconds
        if background and budget is not None:
            owed = budget()
            log.debug("training while the arm moved: %d of %d steps", done, owed)
            if owed > done:
                # steps a real arm's thread trains during the motion itself: the simulator
                # only stepped faster than real time, so the arm does not wait on them
                start = time.perf_counter()
                self.trainer.train(iterations=owed - done)
                self.phase_s[MOVING_TRAIN] += time.perf_counter() - start
                timing.steps = owed


class FitWhileMoving:
    """A fitting budget of `seconds` that the arm's motions spend first: the scan's, which
    trains between views, while the arm moves to the next (free on the arm, as any training
    during motion), at the standing rate (`steps_per_second`, the rate the arm's own thread
    trains at), and fits what is left after the last view; and a new label's, spent while
    the arm returns to the interaction view.

    Scanning first and fitting after left the arm standing for the whole budget (30 s of
    the default's, against 24 s of the scan's motion on rigidity-mix) while the thread sat
    idle through the scan. Time-bound (a real arm without `steps_per_second`), the motions'
    wall seconds come off the budget."""

    def __init__(self, budget: TrainingBudget, seconds: float) -> None:
        self.budget, self.seconds = budget, max(0.0, seconds)
        self.steps, self.moving_s = 0, 0.0

    @contextmanager
    def moving(self) -> Iterator[MotionTime]:
        rate = self.budget.config.steps_per_second
        cap = None if rate is None else max(0, round(self.seconds * rate) - self.steps)
        moved = MotionTime()
        try:
            with self.budget.while_moving(phase=None, rate=rate, cap=cap) as moved:
                yield moved
        finally:  # a move that failed still trained what its thread ran
            self.steps += moved.steps
            self.moving_s += moved.seconds

    def remaining_s(self) -> float:
        """The budget's seconds the motions did not spend: to fit after the last view."""
        rate = self.budget.config.steps_per_second
        if rate is not None:
            return max(0, round(self.seconds * rate) - self.steps) / rate
        if not self.budget.config.background:  # no thread trained during the moves
            return self.seconds
        return max(0.0, self.seconds - self.moving_s)
