"""Acting on a target: the mode's primitive, then its converter, while the field trains.

The interaction itself is the SDK's `perform` (the test kit runs the same code, so a mode
author sees what a run records): every fault of a part (a reported `InteractionFailed`, a
sensor that hangs past the manifest's `sensor_timeout_s` or returns NaN or the wrong shape,
a part that raises, a label outside its space) becomes the outcome's `failure`; the run
records it, with the traceback of a raising part, and goes on. Only a lost robot
(`RobotUnavailable`) and Ctrl-C end the run from here.
"""

from __future__ import annotations

from dataclasses import dataclass

from probefield.experiment.active_mode import ActiveMode
from probefield.experiment.training_budget import TrainingBudget
from probefield.motion.planned_robot import PlannedRobot
from probefield.robot.backend import RobotUnavailable
from probefield_sdk import InteractionTarget, Label, Trace
from probefield_sdk.interaction import perform


@dataclass
class Outcome:
    """What one interaction gave: its trace, its label, or why it failed."""

    trace: Trace | None
    label: Label | None
    #: (reason, message) when it failed; then `label` is not used.
    failure: tuple[str, str] | None
    act_s: float
    #: The traceback of a part that raised (reason `sensor_error`, `primitive_error`,
    #: `converter_error`).
    traceback: str | None = None


def act(mode: ActiveMode, robot: PlannedRobot, target: InteractionTarget,
        budget: TrainingBudget) -> Outcome:
    """Run the mode's primitive on `target` and convert its trace to a label."""
    with budget.while_moving() as moved:
        result = perform(mode.parts, mode.sensor, robot, target, fatal=(RobotUnavailable,))
    return Outcome(result.trace, result.label, result.failure, moved.seconds,
                   result.traceback)
