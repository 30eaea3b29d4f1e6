"""The real Franka as a robot backend, through franky (libfranka's 1 kHz loop runs in C++).

Same semantics as `SimRobot`: joint-space transfers that stop on unexpected contact, `move_to`
as our own IK followed by a joint motion, and guarded moves under Cartesian impedance that
stop on force, travel or a caller's condition and return a `MotionTrace`.

Where our code and the robot overlap, both act: the workspace box, table height and force caps
are checked here before anything is sent, and a franky `Reaction` on the measured external
force guards each motion inside the real-time loop, so a stalled Python process cannot press
harder than the limit. The robot's own collision reflex sits above both.

Tool positions come from forward kinematics of the measured joints with our URDF (the tool
frames franky does not know), so they agree with what the planner assumed. The kinematics
are handed in (`probefield.backends` builds them from the motion package), so this package
never imports the planning layer above it.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from types import ModuleType
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from probefield.camera.rgbd import RGBDFrame
from probefield.robot.backend import RobotUnavailable
from probefield.robot.franka.camera import Camera
from probefield.robot.franka.config import RealRobotConfig
from probefield.robot.franka.drivers import SensorReader, open_camera_from
from probefield.robot.franka.guarded_motion import GuardedMotion, force_norm_above
from probefield_sdk import MotionFailed, Pose, SensorFault

log = logging.getLogger(__name__)

#: Frame the hand-eye transform is given relative to.
FLANGE_FRAME = "flange"
#: URDF frame used for the camera pose when no hand-eye calibration is configured.
URDF_CAMERA_FRAME = "wrist_camera"
#: Slack on the joint limits: a joint held at its limit reads slightly beyond it.
LIMIT_SLACK_RAD = 2e-3
#: Joint-space samples checked against the workspace along a transfer.
PATH_CHECK_SAMPLES = 12
#: A capture waits until every joint is slower than this (rad/s): the arm still rings a
#: little after a motion ends (and a position-controlled simulator lags behind it), and a
#: frame taken meanwhile is posed by joints that are not where the picture was taken.
SETTLED_RAD_S = 0.01
#: Longest wait for that before capturing anyway (the capture then warns).
SETTLE_TIMEOUT_S = 2.0


def import_franky() -> ModuleType:
    """franky, imported on first use so the rest of probefield runs without it."""
    try:
        import franky
    except ImportError as error:
        raise ImportError(
            "the real-robot backend needs franky (franky-control): "
            "pip install 'probefield[franka]'"
        ) from error
    return franky


class ArmModel(Protocol):
    """What the backend needs of the arm's kinematics (`motion.kinematics.ArmKinematics`,
    float64: a trace records millimetre travel, float32 FK is at its edge)."""

    lower: Any
    upper: Any
    tools: Any
    frame_index: dict[str, int]

    def link_transforms_numpy(self, q: NDArray) -> NDArray:
        """(frames, batch, 4, 4) transforms of every frame for joint angles `q`."""
        ...

    def solve_ik(self, target: Any, *, seeds: Any, tool: str) -> tuple[Any, Any]:
        """Joint solutions reaching `target` with `tool`, and which of them succeeded."""
        ...


class FrankaBackend(GuardedMotion):
    """Implements `RobotBackend` (and the SDK's `RobotContext`) on a Franka through franky."""

    def __init__(
        self,
        config: RealRobotConfig,
        *,
        kinematics: ArmModel,
        camera: Camera | None = None,
        robot: Any | None = None,
        open_camera: bool = True,
        sensors: dict[str, Any] | None = None,
    ) -> None:
        """Connect to the robot (and the camera and sensors `real.yaml` configures).

        `kinematics` is the arm of `config.urdf` (the cell's calibrated description), the
        same the loop plans with. `robot`, `camera` and `sensors` (capability -> object
        whose `read()` gives one reading) let a test pass stand-ins; `open_camera=False`
        skips the camera and the sensors (a dry run or a connection check needs neither).
        """
        self.config = config
        self._franky = import_franky()
        self.kinematics = kinematics
        self._lower = self.kinematics.lower.double().cpu().numpy()
        self._upper = self.kinematics.upper.double().cpu().numpy()
        self._hand_eye = None if config.hand_eye is None else config.hand_eye.as_matrix()
        if robot is None:
            robot = self._connect()
        self.robot = robot
        self.camera: Camera | None = None
        self._sensors: dict[str, Any] = {}
        try:
            if camera is None and open_camera and config.camera is not None:
                camera = open_camera_from(config.camera)
            self.camera = camera
            if sensors is None and open_camera:
                sensors = {name: SensorReader(driver) for name, driver in config.sensors.items()}
            self._sensors = dict(sensors or {})
        except BaseException:
            self.close()  # a camera or sensor that fails to open must not leave the arm held
            raise

    def _connect(self) -> Any:
        franky, cfg = self._franky, self.config
        realtime = (franky.RealtimeConfig.Enforce if cfg.realtime == "enforce"
                    else franky.RealtimeConfig.Ignore)
        try:
            robot = franky.Robot(cfg.robot_host, realtime_config=realtime)
        except franky.RealtimeException as error:
            raise MotionFailed(
                f"{error}; run a PREEMPT_RT kernel (docs/real-robot.md) or set realtime: "
                "ignore for a simulator", reason="robot_unavailable") from error
        except franky.NetworkException as error:
            raise RobotUnavailable(f"cannot reach the robot at {cfg.robot_host}: {error}; "
                                   "check the cable, the IP and that FCI is active in Desk"
                                   ) from error
        robot.relative_dynamics_factor = cfg.limits.relative_dynamics_factor
        robot.recover_from_errors()
        lim = cfg.limits
        robot.set_collision_behavior(lim.collision_torque_threshold,
                                     lim.collision_force_threshold)
        log.info("connected to Franka at %s (dynamics factor %.2f)", cfg.robot_host,
                 lim.relative_dynamics_factor)
        return robot

    # -- state --------------------------------------------------------------------------

    @property
    def urdf(self) -> Path | None:
        """The cell's arm description (`real.yaml` `urdf:`; None: the packaged one), which
        the loop's planner loads too, so planning and the backend's checks agree."""
        return self.config.urdf

    @property
    def capabilities(self) -> frozenset[str]:
        return frozenset({"wrench", *(("rgbd",) if self.camera is not None else ()),
                          *self._sensors})

    @property
    def tool_frames(self) -> tuple[str, ...]:
        return tuple(self.kinematics.tools)

    def _state(self) -> Any:
        """The robot state; a dead connection (franky raises a bare RuntimeError when its
        state stream times out) becomes RobotUnavailable."""
        if self.robot is None:
            raise RobotUnavailable("the connection to the robot is closed")
        try:
            return self.robot.state
        except (RuntimeError, self._franky.NetworkException) as error:
            raise RobotUnavailable(f"lost the connection to the robot at "
                                   f"{self.config.robot_host}: {error}") from error

    def joint_positions(self) -> NDArray[np.float64]:
        return np.asarray(self._state().q, dtype=float).copy()

    def _frame(self, q: NDArray, frame: str) -> NDArray[np.float64]:
        if frame not in self.kinematics.frame_index:
            raise MotionFailed(f"unknown tool frame {frame!r}; this robot has "
                               f"{sorted(self.tool_frames)}", reason="unknown_tool")
        transforms = self.kinematics.link_transforms_numpy(q)
        return transforms[self.kinematics.frame_index[frame], 0]

    def tool_pose(self, tool: str) -> Pose:
        self._check_tool(tool)
        t = self._frame(self.joint_positions(), tool)
        return Pose(t[:3, 3].copy(), t[:3, :3].copy())

    def _check_tool(self, tool: str) -> None:
        if tool not in self.tool_frames:
            raise MotionFailed(f"unknown tool frame {tool!r}; this robot has "
                               f"{sorted(self.tool_frames)}", reason="unknown_tool")

    # -- sensing ------------------------------------------------------------------------

    def camera_pose(self, q: NDArray) -> NDArray[np.float64]:
        """Camera-to-base (OpenCV axes) for joint angles `q`, through the hand-eye transform."""
        if self._hand_eye is None:
            return self._frame(q, URDF_CAMERA_FRAME)
        return self._frame(q, FLANGE_FRAME) @ self._hand_eye

    def capture(self) -> RGBDFrame:
        if self.camera is None:
            raise SensorFault("no camera configured in real.yaml (camera:)", reason="no_sensor")
        self._settle()
        q_before = self.joint_positions()
        image = self.camera.capture()
        q_after = self.joint_positions()
        if np.max(np.abs(q_after - q_before)) > 1e-3:
            log.warning("arm moved %.4f rad during a capture; the frame pose is approximate",
                        float(np.max(np.abs(q_after - q_before))))
        pose = self.camera_pose(0.5 * (q_before + q_after))
        return RGBDFrame(image.rgb, image.depth, pose, image.intrinsics, image.time)

    def _settle(self) -> None:
        """Wait (at most SETTLE_TIMEOUT_S) until the arm has stopped moving."""
        deadline = time.monotonic() + SETTLE_TIMEOUT_S
        while time.monotonic() < deadline:
            if np.max(np.abs(np.asarray(self._state().dq, dtype=float))) < SETTLED_RAD_S:
                return
            time.sleep(0.01)

    def read_wrench(self) -> NDArray[np.float64]:
        """External wrench on the tool (world frame; torque about the robot's K frame)."""
        raw = np.asarray(self._state().O_F_ext_hat_K, dtype=float)
        return self.config.wrench_sign * raw

    def read_sensor(self, name: str) -> NDArray[np.float64]:
        if name == "wrench":
            return self.read_wrench()
        if name in self._sensors:
            return np.atleast_1d(np.asarray(self._sensors[name].read(), dtype=float))
        raise SensorFault(f"the Franka backend has no sensor {name!r}; it has "
                          f"{sorted(self.capabilities)}", reason="no_sensor")

    # -- checks -------------------------------------------------------------------------

    def _check_point(self, point: NDArray, what: str) -> None:
        cfg = self.config
        if not cfg.workspace.contains(point):
            raise MotionFailed(f"{what} {np.round(point, 3)} is outside the workspace box "
                               f"{cfg.workspace.min} .. {cfg.workspace.max}", reason="workspace")

    def check_transfer(self, goal: NDArray, start: NDArray | None = None
                       ) -> NDArray[np.float64]:
        """The checks `move_joints` makes before sending a transfer from `start` (default:
        the current joints) to `goal`: joint limits, and every tool frame along the straight
        joint path inside the workspace box. Returns the goal clipped to the limits; raises
        MotionFailed. Public so a dry run reports exactly what a real run would refuse."""
        goal = np.asarray(goal, dtype=float).reshape(-1)
        if goal.shape != self._lower.shape:
            raise MotionFailed(f"joint goal has {goal.size} values, the arm has "
                               f"{self._lower.size}", reason="joint_limits")
        if np.any(goal < self._lower - LIMIT_SLACK_RAD) or np.any(
                goal > self._upper + LIMIT_SLACK_RAD):
            raise MotionFailed("joint goal outside the joint limits", reason="joint_limits")
        goal = np.clip(goal, self._lower, self._upper)
        start = self.joint_positions() if start is None else np.asarray(start, dtype=float)
        for s in np.linspace(0.0, 1.0, PATH_CHECK_SAMPLES)[1:]:
            q = start + s * (goal - start)
            for tool in self.tool_frames:
                self._check_point(self._frame(q, tool)[:3, 3], f"{tool} along the transfer at")
        return goal

    # -- motion -------------------------------------------------------------------------

    def _recover(self, error: Exception, what: str) -> Exception:
        """What to raise after franky raised `error` during `what`.

        A reflex or a rejected command is recovered from and fails this interaction only
        (MotionFailed); a network error, or a recovery that cannot reach the robot, ends the
        run (RobotUnavailable): nothing can move until a person reconnects it.
        """
        lost = RobotUnavailable(f"{what}: lost the connection to the robot at "
                                f"{self.config.robot_host}: {error}")
        if isinstance(error, self._franky.NetworkException):
            return lost
        log.warning("%s failed on the robot: %s; recovering", what, error)
        try:
            self.robot.recover_from_errors()
        except self._franky.NetworkException:
            return lost
        except Exception as again:  # the failure to report is the first one
            log.error("automatic error recovery failed: %s", again)
        return MotionFailed(f"{what} stopped by the robot: {error}", reason="robot_error")

    def _errors(self) -> tuple[type[BaseException], ...]:
        f = self._franky
        return (f.ControlException, f.CommandException, f.NetworkException)

    def move_joints(self, goal: NDArray, *, speed_scale: float = 0.4) -> None:
        """Joint motion to `goal` (franky's jerk-limited profile); stops on contact force."""
        franky = self._franky
        goal = self.check_transfer(goal)
        factor = float(np.clip(speed_scale, 1e-3, self.config.limits.max_speed_scale))
        motion = franky.JointMotion(goal.tolist(), relative_dynamics_factor=factor)
        limit = self.config.limits.transfer_force_limit
        fired: list[float] = []
        reaction = franky.Reaction(force_norm_above(franky, limit), franky.JointStopMotion())
        reaction.register_callback(lambda state, rel, abs_: fired.append(float(
            np.linalg.norm(np.asarray(state.O_F_ext_hat_K)[:3]))))
        motion.add_reaction(reaction)
        try:
            self.robot.move(motion)
        except self._errors() as error:
            raise self._recover(error, "joint motion") from error
        if fired:
            raise MotionFailed(f"transfer motion stopped by a {fired[0]:.1f} N contact",
                               reason="collision")

    def move_to(self, pose: Pose, *, tool: str) -> None:
        """Transfer the tool to `pose`: lift, travel above the target, descend (as SimRobot)."""
        self._check_tool(tool)
        self._check_point(pose.position, f"{tool} target")
        safe = self.config.table_height + self.config.transfer_height
        here = self.tool_pose(tool)
        via: list[Pose] = []
        close = np.linalg.norm(here.position - pose.position) < 0.03
        if not close and min(here.position[2], pose.position[2]) < safe:
            if here.position[2] < safe:
                via.append(Pose([*here.position[:2], safe], here.rotation))
            if pose.position[2] < safe:
                via.append(Pose([*pose.position[:2], safe], pose.rotation))
        seed = self.joint_positions()
        plan = []
        for waypoint in [*via, pose]:
            target = np.eye(4)
            target[:3, :3], target[:3, 3] = waypoint.rotation, waypoint.position
            q, ok = self.kinematics.solve_ik(target, seeds=seed, tool=tool)
            if not bool(ok[0]):
                raise MotionFailed(f"no IK solution for {tool} at "
                                   f"{np.round(waypoint.position, 3)}", reason="no_ik")
            seed = q[0].detach().cpu().numpy().astype(float)
            plan.append(seed)
        for q in plan:
            self.move_joints(q)

    def close(self) -> None:
        """Stop any motion, release the camera and drop the connection."""
        if self.camera is not None:
            self.camera.close()
            self.camera = None
        for name, sensor in self._sensors.items():
            try:
                sensor.close()
            except Exception as error:  # closing must not raise over the caller's own error
                log.warning("closing sensor %s: %s", name, error)
        self._sensors = {}
        robot, self.robot = getattr(self, "robot", None), None
        if robot is not None:
            try:
                robot.stop()  # a no-op when idle; poll_motion cannot tell (see guarded_move)
            except Exception as error:  # closing must not raise over the caller's own error
                log.warning("stopping the robot on close: %s", error)

