"""What a mode may ask of the robot: the host's motion API, seen from a primitive.

Both the simulator and the real Franka implement `RobotContext`; a primitive written
against it runs on either. Planning (IK, collision checks) happens behind `move_to`; a
primitive only says where the tool should be and how to make contact.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from probefield_sdk.geometry import FloatArray, Pose, unit


@dataclass(frozen=True)
class GuardedMove:
    """A straight Cartesian tool motion that stops on contact force or travel.

    `max_force` is the magnitude of the contact force (N) that ends the move; `distance`
    bounds the travel (m) of the commanded setpoint. The robot tracks the setpoint with a
    compliant (impedance) controller of translational `stiffness` (N/m), so while pressing
    the force rises at about stiffness x speed. First contact with a stiff surface adds an
    impact transient proportional to the speed (the arm's momentum; in simulation it peaks
    at ~450 N s/m x speed, ~330 in the first sample; docs/sdk.md has the figures), so
    approach slowly, or touch first and press from rest as push does.
    `stop_on`, when given, is polled with the trace so far (at 100 Hz in simulation) and
    ends the move when it returns True. The robot enforces its own force limit too.
    """

    direction: FloatArray
    distance: float
    speed: float
    max_force: float
    tool: str
    stop_on: Callable[[MotionTrace], bool] | None = None
    stiffness: float = 800.0

    def __post_init__(self) -> None:
        direction = unit(np.asarray(self.direction, dtype=float).reshape(3))
        if not np.any(direction):
            raise ValueError("GuardedMove.direction must be non-zero")
        for name in ("distance", "speed", "max_force", "stiffness"):
            if not getattr(self, name) > 0:
                raise ValueError(f"GuardedMove.{name} must be positive")
        object.__setattr__(self, "direction", direction)


@dataclass
class MotionTrace:
    """Samples recorded during a guarded move, in the world frame.

    `wrench` is the external wrench on the tool (force N, torque N m): a press down onto a
    surface reads a positive z force. `commanded` is where the controller wanted the tool,
    `position` where it was; their difference is what a compliant controller gave way.
    """

    t: FloatArray = field(default_factory=lambda: np.zeros(0))
    position: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    commanded: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    wrench: FloatArray = field(default_factory=lambda: np.zeros((0, 6)))
    stop_reason: str = "none"

    def __len__(self) -> int:
        return int(np.shape(self.t)[0])

    def travel(self, direction: FloatArray) -> FloatArray:
        """Signed tool travel along `direction` since the first sample (m)."""
        if len(self) == 0:
            return np.zeros(0)
        return (self.position - self.position[0]) @ unit(np.asarray(direction, dtype=float))

    def force_against(self, direction: FloatArray) -> FloatArray:
        """Contact force opposing motion along `direction` (N), positive when resisting."""
        if len(self) == 0:
            return np.zeros(0)
        return -(self.wrench[:, :3] @ unit(np.asarray(direction, dtype=float)))


@runtime_checkable
class RobotContext(Protocol):
    """The robot as a primitive sees it. Methods raise `MotionFailed` when they cannot act."""

    @property
    def capabilities(self) -> frozenset[str]:
        """Capability names this robot offers (`wrench`, `spectrometer`, ...)."""
        ...

    def tool_pose(self, tool: str) -> Pose:
        """Current world pose of the named tool frame."""
        ...

    def move_to(self, pose: Pose, *, tool: str) -> None:
        """Plan and execute a collision-free motion bringing `tool` to `pose`."""
        ...

    def guarded_move(self, move: GuardedMove) -> MotionTrace:
        """Execute a guarded move from the current pose and return what was recorded."""
        ...

    def read_wrench(self) -> FloatArray:
        """External wrench on the tool now: (6,) force N and torque N m, world frame."""
        ...

    def read_sensor(self, name: str) -> FloatArray:
        """One reading from the named sensor capability, as a 1-D array."""
        ...
