"""What the transfer planner's parts share: its settings and its refusal.

Kept apart from `planner` so that the departure from a contact (`contact_departure`) and the
planner can both raise the same refusal without importing each other.
"""

from __future__ import annotations

from dataclasses import dataclass

from probefield_sdk import MotionFailed

#: The reason of a transfer that found no checked way: the arm stays where it is.
NO_CLEAR_PATH = "no_clear_path"
#: The frame lifted to `safe_height_m` when a straight transfer between joint goals is blocked.
LIFT_FRAME = "poke_tip"


class PlanningFailed(MotionFailed):
    """No plan: `reason` is 'no_ik' (unreachable), 'collision' (the goal itself collides, or
    no free path from a free start), 'no_clear_path' (no checked way out of a contact) or
    'workspace'."""

    def __init__(self, reason: str, message: str | None = None) -> None:
        super().__init__(message or reason, reason=reason)


@dataclass(frozen=True)
class PlannerSettings:
    """Knobs of the transfer planner; the defaults suit a tabletop Panda scene."""

    max_step_rad: float = 0.05
    margin_m: float = 0.01
    safe_height_m: float = 0.45
    random_tries: int = 40
    via_noise_rad: float = 0.6
    act_steps: int = 20
    seed: int = 0
