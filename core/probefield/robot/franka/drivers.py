"""The drivers a cell's `real.yaml` names: its camera and its extra sensors, by reference.

A lab's own hardware (another depth camera, a spectrometer on a serial port, a thermometer)
plugs into the Franka backend without code in probefield: `real.yaml` gives a
`"module:attr"` factory and its options, and the backend serves the result by capability.
"""

from __future__ import annotations

from typing import Any

from probefield.robot.franka.camera import Camera, RealSenseCamera
from probefield.robot.franka.config import CameraConfig, SensorDriver
from probefield_sdk.references import resolve_reference


def open_camera_from(config: CameraConfig) -> Camera:
    """The configured camera: `driver`'s factory with its options, else the RealSense."""
    if config.driver is None:
        return RealSenseCamera(config)
    camera = resolve_reference(config.driver)(**config.options)
    if not isinstance(camera, Camera):
        raise TypeError(f"camera driver {config.driver} returned {type(camera).__name__}, "
                        "which has no capture() and close()")
    return camera


class SensorReader:
    """A sensor driver from `real.yaml`, read through the method the config names."""

    def __init__(self, spec: SensorDriver) -> None:
        self.driver = resolve_reference(spec.driver)(**spec.options)
        self._read = getattr(self.driver, spec.read)

    def read(self) -> Any:
        return self._read()

    def close(self) -> None:
        close = getattr(self.driver, "close", None)
        if close is not None:
            close()
