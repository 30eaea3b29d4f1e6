"""`real.yaml`: everything about one physical cell that the code cannot know by itself.

The robot's address, the camera's serial, the hand-eye calibration and the safety envelope
differ per lab; keeping them in one validated file means a typo fails at load time, naming the
file and the field, instead of surfacing as a motion that goes somewhere unexpected.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator

from probefield.config.errors import ConfigError
from probefield.config.loading import load_yaml_model
from probefield.config.paths import ConfigPath

Vec3 = tuple[float, float, float]


class RealConfigError(ConfigError):
    """`real.yaml` could not be read or is invalid; the message names the file and field."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class HandEye(_Strict):
    """Camera pose in the flange frame (camera -> flange), from a hand-eye calibration.

    Either a 4x4 `matrix` or `xyz` + `quat_xyzw`. The camera frame is the colour sensor's
    optical frame in OpenCV axes (x right, y down, z forward), as `RGBDFrame.pose` expects.
    """

    matrix: list[list[float]] | None = None
    xyz: Vec3 | None = None
    quat_xyzw: tuple[float, float, float, float] | None = None

    @model_validator(mode="after")
    def _one_form(self) -> HandEye:
        if (self.matrix is None) == (self.xyz is None and self.quat_xyzw is None):
            raise ValueError("give either `matrix` or `xyz` and `quat_xyzw`, not both or neither")
        if self.matrix is not None:
            m = np.asarray(self.matrix, dtype=float)
            if m.shape != (4, 4):
                raise ValueError(f"`matrix` must be 4x4, got shape {m.shape}")
            if not np.allclose(m[3], [0, 0, 0, 1]):
                raise ValueError("`matrix` last row must be [0, 0, 0, 1]")
            if not np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-4):
                raise ValueError("`matrix` rotation block is not orthonormal")
            if np.linalg.det(m[:3, :3]) < 0:
                raise ValueError("`matrix` rotation block is a reflection (det < 0)")
        elif self.xyz is None or self.quat_xyzw is None:
            raise ValueError("`xyz` and `quat_xyzw` must be given together")
        elif abs(np.linalg.norm(self.quat_xyzw) - 1.0) > 1e-3:
            raise ValueError("`quat_xyzw` must be a unit quaternion")
        return self

    def as_matrix(self) -> NDArray[np.float64]:
        if self.matrix is not None:
            return np.asarray(self.matrix, dtype=float)
        assert self.xyz is not None and self.quat_xyzw is not None
        x, y, z, w = np.asarray(self.quat_xyzw, dtype=float) / np.linalg.norm(self.quat_xyzw)
        out = np.eye(4)
        out[:3, :3] = [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
        out[:3, 3] = self.xyz
        return out


class Workspace(_Strict):
    """Axis-aligned box (robot base frame, m) that every commanded tool position must stay in.

    Checked in our code before a motion is sent, independent of the robot's own limits: the
    Franka knows nothing about the table, the camera cable or the wall behind it.
    """

    min: Vec3
    max: Vec3

    @model_validator(mode="after")
    def _ordered(self) -> Workspace:
        if any(lo >= hi for lo, hi in zip(self.min, self.max, strict=True)):
            raise ValueError(f"every `min` must be below `max`, got {self.min} / {self.max}")
        return self

    def contains(self, point: NDArray) -> bool:
        p = np.asarray(point, dtype=float)
        return bool(np.all(p >= self.min) and np.all(p <= self.max))


class CameraConfig(_Strict):
    """The wrist camera: a RealSense by default (`serial` None: the only one connected).

    `driver` names another camera instead, as a `"module:attr"` factory called with
    `options` that returns an object with `capture() -> CameraImage` and `close()` (the
    `Camera` protocol): a different RGB-D sensor, or a simulator standing in for the
    RealSense in tests. The RealSense fields are then unused.
    """

    driver: str | None = Field(None, pattern=r"^[\w.]+:[\w.]+$")
    options: dict[str, Any] = Field(default_factory=dict)
    serial: str | None = None
    width: int = Field(640, gt=0)
    height: int = Field(480, gt=0)
    fps: int = Field(30, gt=0)
    #: Auto-exposure settles over the first frames; they are read and dropped on start.
    warmup_frames: int = Field(30, ge=0)
    timeout_ms: int = Field(2000, gt=0)


class SensorDriver(_Strict):
    """A sensor on the arm, served to modes as the capability it is registered under.

    A mode asks `robot.read_sensor("spectrometer")`; `real.yaml` says which driver answers:
    `driver` is a `"module:attr"` factory called with `options` (e.g.
    `probefield_spectro.hardware:AS7265xI2C`), and `read` the method returning one reading
    (the spectro plugin serves raw counts: `read_raw`).
    """

    driver: str = Field(pattern=r"^[\w.]+:[\w.]+$")
    options: dict[str, Any] = Field(default_factory=dict)
    read: str = Field("read", pattern=r"^[A-Za-z_]\w*$")


class Limits(_Strict):
    """Speed and force limits enforced by the backend on top of whatever the caller asks.

    The robot's own collision reflex (`collision_*_threshold`) is the last line; these are
    lower, so ordinary probing never trips a reflex that needs a manual recovery.
    """

    #: Global franky dynamics factor (velocity, acceleration and jerk scale), 0..1.
    relative_dynamics_factor: float = Field(0.1, gt=0, le=1)
    #: Upper bound on `move_joints(speed_scale=...)`; multiplies the global factor.
    max_speed_scale: float = Field(0.5, gt=0, le=1)
    #: Fastest guarded move we execute (m/s); slower requests pass unchanged.
    max_guarded_speed: float = Field(0.03, gt=0, le=0.25)
    #: Hard cap on a guarded move's `max_force` (N).
    max_contact_force: float = Field(30.0, gt=0, le=60)
    #: Translational stiffness cap for guarded moves (N/m).
    max_stiffness: float = Field(2000.0, gt=0, le=3000)
    rotational_stiffness: float = Field(50.0, gt=0, le=300)
    #: A transfer (`move_joints` / `move_to`) that meets this force stops (N).
    transfer_force_limit: float = Field(25.0, gt=0, le=60)
    #: The robot's own reflex thresholds, passed to `set_collision_behavior`.
    collision_torque_threshold: float = Field(30.0, gt=0)
    collision_force_threshold: float = Field(45.0, gt=0)

    @model_validator(mode="after")
    def _reflex_above_ours(self) -> Limits:
        if self.collision_force_threshold <= max(self.max_contact_force,
                                                 self.transfer_force_limit):
            raise ValueError("`collision_force_threshold` must exceed `max_contact_force` and "
                             "`transfer_force_limit`, or every firm press trips the reflex")
        return self


class RealRobotConfig(_Strict):
    """The whole `real.yaml`."""

    robot_host: str = Field(min_length=1)
    #: "enforce" needs a PREEMPT_RT kernel (what a real robot should run); "ignore" is for
    #: the simulator or a bench test, where missed 1 kHz deadlines are harmless.
    realtime: Literal["enforce", "ignore"] = "enforce"
    camera: CameraConfig | None = None
    #: camera -> flange. None falls back to the URDF's `wrist_camera` frame (uncalibrated).
    hand_eye: HandEye | None = None
    #: Table surface height in the robot base frame (m).
    table_height: float
    #: Centre (x, y) of the table top in the robot base frame (m): the scan's views aim at
    #: it, so put it where the objects are.
    table_center: tuple[float, float] = (0.5, 0.0)
    #: Table top size (x, y) (m): the planner's table obstacle.
    table_size: tuple[float, float] = Field((1.2, 0.9))
    #: How far below the table a guarded move's setpoint may go (m): pressing needs a little.
    max_below_table: float = Field(0.02, ge=0, le=0.1)
    #: Travel height above the table for transfers between low poses (m).
    transfer_height: float = Field(0.22, gt=0)
    workspace: Workspace
    limits: Limits = Limits()
    #: Sign that turns libfranka's `O_F_ext_hat_K` into probefield's wrench (the force the
    #: environment exerts on the tool, so pressing down reads +z). libfranka reports the
    #: wrench the robot exerts, hence -1; verify on the first run (docs/real-robot.md).
    wrench_sign: Literal[1, -1] = -1
    #: Guarded-move control loop rate in our process (Hz): setpoint updates and trace samples.
    guarded_rate_hz: float = Field(200.0, ge=20, le=1000)
    #: A custom URDF (calibrated tool offsets), relative to this file; None uses the
    #: packaged one.
    urdf: ConfigPath | None = None
    #: Sensor capabilities beyond the wrench (spectrometer, thermometer, ...), by name.
    sensors: dict[str, SensorDriver] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _sensor_names(self) -> RealRobotConfig:
        reserved = {"wrench", "rgbd"} & set(self.sensors)
        if reserved:
            raise ValueError(f"`sensors` may not redefine the built-in capabilities "
                             f"{sorted(reserved)}")
        if any(v <= 0 for v in self.table_size):
            raise ValueError(f"`table_size` must be positive, got {list(self.table_size)}")
        return self

    @model_validator(mode="after")
    def _table_in_workspace(self) -> RealRobotConfig:
        lo, hi = self.workspace.min[2], self.workspace.max[2]
        if not lo - self.max_below_table <= self.table_height <= hi:
            raise ValueError(f"`table_height` {self.table_height} lies outside the workspace "
                             f"z range [{lo}, {hi}]")
        return self


def load_real_config(path: str | Path) -> RealRobotConfig:
    """Read and validate `real.yaml`; every error names the file and the offending field."""
    return load_yaml_model(path, RealRobotConfig, error=RealConfigError)

