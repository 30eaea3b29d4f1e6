"""Acting on a target: the mode's primitive, then its converter, while the field trains.

What a mode reports as a failure (`InteractionFailed`), a label outside its space, and a
part that raises (a bug in a mode, a driver error) become the outcome's `failure`; the run
records it, with the traceback of a raising part, and goes on. Only a lost robot
(`RobotUnavailable`) and Ctrl-C end the run from here.
"""

from __future__ import annotations

import logging
import traceback
from dataclasses import dataclass, replace

from probefield.experiment.active_mode import ActiveMode
from probefield.experiment.training_budget import TrainingBudget
from probefield.motion.planned_robot import PlannedRobot
from probefield.robot.backend import RobotUnavailable
from probefield_sdk import InteractionFailed, InteractionTarget, Label, Trace, check_label

log = logging.getLogger(__name__)


@dataclass
class Outcome:
    """What one interaction gave: its trace, its label, or why it failed."""

    trace: Trace | None
    label: Label | None
    #: (reason, message) when it failed; then `label` is not used.
    failure: tuple[str, str] | None
    act_s: float
    #: The traceback of a part that raised (reason `primitive_error`/`converter_error`).
    traceback: str | None = None


def act(mode: ActiveMode, robot: PlannedRobot, target: InteractionTarget,
        budget: TrainingBudget) -> Outcome:
    """Run the mode's primitive on `target` and convert its trace to a label."""
    trace, label, failure, raised = None, None, None, None
    with budget.while_moving() as moved:
        try:
            trace = mode.parts.primitive.execute(robot, target, mode.parts.sensor)
            # the host says which mode a trace is of: a primitive may serve several modes
            trace = replace(trace, mode=mode.id)
            try:
                label = mode.parts.converter.convert(trace)
                check_label(mode.parts.manifest.label_space, label)
            except (InteractionFailed, ValueError, RobotUnavailable):
                raise
            except Exception as exc:
                failure, raised = _raised(mode, "converter", exc)
        except InteractionFailed as exc:
            failure = (exc.reason, str(exc))
        except ValueError as exc:
            if trace is None:  # the primitive's own arithmetic, not a label
                failure, raised = _raised(mode, "primitive", exc)
            else:
                failure = ("invalid_label", str(exc))
        except RobotUnavailable:
            raise
        except Exception as exc:
            failure, raised = _raised(mode, "primitive", exc)
    return Outcome(trace, label, failure, moved.seconds, raised)


def _raised(mode: ActiveMode, part: str, exc: Exception) -> tuple[tuple[str, str], str]:
    """The failure of a part that raised, and its traceback for the record."""
    log.error("mode %r: its %s raised %s: %s (recorded; the run goes on)", mode.id, part,
              type(exc).__name__, exc)
    message = (f"the {part} of mode {mode.id!r} raised {type(exc).__name__}: {exc}; fix the "
               "mode (its traceback is in the record)")
    return (f"{part}_error", message), "".join(traceback.format_exception(exc))
