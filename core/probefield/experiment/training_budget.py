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
    """Wall seconds of a motion, training thread included, owed training not."""

    seconds: float = 0.0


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

    def motion_budget(self) -> Callable[[], int] | None:
        """With `steps_per_second` on a simulator, the steps the training while the arm
        moves is worth so far: `motion_steps_per_second` per simulated second since now;
        None: time-bound, as on a real arm."""
        if self.config.steps_per_second is None or self.clock is None:
            return None
        rate, clock, start = self.config.motion_steps_per_second, self.clock, self.clock()
        return lambda: round(rate * (clock() - start))

    @contextmanager
    def while_moving(self) -> Iterator[MotionTime]:
        """Train in a thread while the block moves the arm, then train what the motion's
        budget is still owed; the yielded `MotionTime` holds the block's wall seconds."""
        timing = MotionTime()
        start = time.perf_counter()
        budget = self.motion_budget()
        background = self.config.background
        if background:
            self.trainer.start_background(budget)
        try:
            yield timing
        finally:
            done = self.trainer.stop_background()
            timing.seconds = time.perf_counter() - start
            self.phase_s["act"] += timing.seconds
        if background and budget is not None:
            owed = budget()
            log.debug("training while the arm moved: %d of %d steps", done, owed)
            if owed > done:
                # steps a real arm's thread trains during the motion itself: the simulator
                # only stepped faster than real time, so the arm does not wait on them
                start = time.perf_counter()
                self.trainer.train(iterations=owed - done)
                self.phase_s[MOVING_TRAIN] += time.perf_counter() - start
