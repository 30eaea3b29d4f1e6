"""The interface every robot backend implements: the simulator and the real Franka.

Kept small on purpose. It is a superset of the SDK's `RobotContext` (what a mode's
primitive may use), plus what the experiment loop needs: captures, joint motions and the
joint state. Planning and collision checking live in the core above it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from numpy.typing import NDArray

from probefield.camera.rgbd import RGBDFrame
from probefield_sdk import GuardedMove, MotionTrace, Pose


class RobotUnavailable(RuntimeError):
    """The robot stopped answering (network lost, controller gone): nothing more can move.

    Not an `InteractionFailed` on purpose: a lost connection says nothing about the target
    being tried, so it must not be recorded as a failed interaction and masked; it ends the
    run, whose record stays resumable once the robot is back.
    """


@runtime_checkable
class RobotBackend(Protocol):
    @property
    def capabilities(self) -> frozenset[str]:
        """Capability names (`wrench`, `rgbd`, `spectrometer`, ...) this robot offers."""
        ...

    @property
    def tool_frames(self) -> tuple[str, ...]:
        """Tool frames a pose or guarded move may name."""
        ...

    def joint_positions(self) -> NDArray:
        """Current arm joint angles (rad)."""
        ...

    def tool_pose(self, tool: str) -> Pose:
        """Current world pose of a tool frame, from forward kinematics of the joint state."""
        ...

    def capture(self) -> RGBDFrame:
        """One RGB-D frame from the wrist camera, posed by the arm state at capture."""
        ...

    def move_joints(self, goal: NDArray, *, speed_scale: float = 0.4) -> None:
        """Smooth joint-space motion to `goal`; raises MotionFailed on unexpected contact."""
        ...

    def move_to(self, pose: Pose, *, tool: str) -> None:
        """The robot's own transfer of a tool frame to a pose (IK + joint motion)."""
        ...

    def guarded_move(self, move: GuardedMove) -> MotionTrace:
        """Compliant straight-line move that stops on force, travel or `stop_on`."""
        ...

    def read_wrench(self) -> NDArray:
        """External wrench on the tool: (6,) N and N m, world frame."""
        ...

    def read_sensor(self, name: str) -> NDArray:
        """One reading of a named sensor capability."""
        ...

    def close(self) -> None:
        """Release hardware or renderer resources."""
        ...


@runtime_checkable
class SimulatorFacilities(Protocol):
    """What only a simulator gives the loop: its clock, the truth behind a capture and
    fixed cameras the field never trains on. Optional: the loop checks for it once, at the
    start of a run, and a real robot simply lacks it (nothing is scored there)."""

    def sim_time(self) -> float:
        """Simulated seconds so far: the clock training while the arm moves is counted by."""
        ...

    def ground_truth(self, frame: RGBDFrame) -> dict[str, NDArray]:
        """Per-pixel truth of every mapped property for a frame captured now."""
        ...

    def evaluation_cameras(self) -> list[str]:
        """Names of the fixed cameras for held-out scores (`capture(name)` renders one)."""
        ...

    def capture(self, camera: str = ...) -> RGBDFrame:
        """A capture from the wrist camera, or from the named fixed camera."""
        ...


def simulator_of(backend: RobotBackend) -> SimulatorFacilities | None:
    """The backend as a simulator, or None for a robot that is not one."""
    return backend if isinstance(backend, SimulatorFacilities) else None


@runtime_checkable
class OwnRobotModel(Protocol):
    """A backend whose arm is described by its own URDF (a real cell's calibrated model),
    which the planner then uses instead of the packaged one. Optional."""

    @property
    def urdf(self) -> Path | None: ...


@runtime_checkable
class TransferChecker(Protocol):
    """A backend with its own check of a joint motion before it moves (the Franka's joint
    limits and reflexes), which planning runs too, so a dry run refuses what the arm would.
    Optional."""

    def check_transfer(self, goal: NDArray, start: NDArray | None = None) -> None:
        """Raise `MotionFailed` if the arm would refuse the motion to `goal`."""
        ...


@runtime_checkable
class ContactMonitor(Protocol):
    """A backend that logs every contact of the arm during transfers (the simulator; a
    real arm only knows the ones its reflexes stopped). Optional: the run's `contacts`
    and `motions` in `metrics.json` come from it."""

    #: Joint motions executed so far, checked by the planner or not.
    joint_motions: int

    def transfer_contacts(self) -> list[Any]:
        """Contacts since the last call, each with `as_dict()` (robot link, other body,
        peak force, time)."""
        ...


def contact_monitor_of(backend: RobotBackend) -> ContactMonitor | None:
    """The backend's contact log, or None for a backend without one."""
    return backend if isinstance(backend, ContactMonitor) else None
