"""The robot as the core sees it: one small backend interface, simulated or real."""

from probefield.camera.rgbd import Intrinsics, RGBDFrame
from probefield.robot.backend import RobotBackend

__all__ = ["Intrinsics", "RGBDFrame", "RobotBackend"]
