"""Acting on a target: the mode's primitive, then its converter, while the field trains.

What a mode reports as a failure (`InteractionFailed`) or a label outside its space
becomes the outcome's `failure`; the run records it and goes on.
"""

from __future__ import annotations

from dataclasses import dataclass

from probefield.experiment.active_mode import ActiveMode
from probefield.experiment.training_budget import TrainingBudget
from probefield.motion.planned_robot import PlannedRobot
from probefield_sdk import InteractionFailed, InteractionTarget, Label, Trace, check_label


@dataclass
class Outcome:
    """What one interaction gave: its trace, its label, or why it failed."""

    trace: Trace | None
    label: Label | None
    #: (reason, message) when it failed; then `label` is not used.
    failure: tuple[str, str] | None
    act_s: float

    @property
    def success(self) -> bool:
        return self.failure is None


def act(mode: ActiveMode, robot: PlannedRobot, target: InteractionTarget,
        budget: TrainingBudget) -> Outcome:
    """Run the mode's primitive on `target` and convert its trace to a label."""
    trace, label, failure = None, None, None
    with budget.while_moving() as moved:
        try:
            trace = mode.parts.primitive.execute(robot, target, mode.parts.sensor)
            label = mode.parts.converter.convert(trace)
            check_label(mode.parts.manifest.label_space, label)
        except InteractionFailed as exc:
            failure = (exc.reason, str(exc))
        except ValueError as exc:
            failure = ("invalid_label", str(exc))
    return Outcome(trace, label, failure, moved.seconds)
