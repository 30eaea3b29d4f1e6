"""The RealSense's stand-in for tests against franky-sim: the `Camera` protocol over the
wrist camera that `franky_sim_server.py --cell` renders from its own MuJoCo model.

The server process owns the MuJoCo model the arm moves in, so the camera has to be
rendered there; this adapter asks for one frame per `capture()` over a local socket and
returns it as the RealSense driver does (colour, metric z-depth, intrinsics, host time),
leaving the pose to `FrankaBackend` (forward kinematics and the hand-eye transform), as on
the real robot. Named in a test's `real.yaml` as
`camera: {driver: "franky_sim_camera:FrankySimCamera", options: {port: ..., authkey: ...}}`.
"""

from __future__ import annotations

from multiprocessing.connection import Client

import numpy as np

from probefield.camera.rgbd import Intrinsics
from probefield.robot.franka.camera import CameraImage
from probefield_sdk import SensorFault

#: A frame not rendered by then fails the capture (a hung server must not hang the test).
TIMEOUT_S = 30.0


class FrankySimCamera:
    def __init__(self, port: int, authkey: str, host: str = "127.0.0.1") -> None:
        try:
            self._conn = Client((host, int(port)), authkey=authkey.encode())
        except OSError as error:
            raise SensorFault(f"franky-sim camera at {host}:{port}: {error}",
                              reason="camera_unavailable") from error

    def capture(self) -> CameraImage:
        try:
            self._conn.send("capture")
            if not self._conn.poll(TIMEOUT_S):
                raise SensorFault(f"franky-sim camera: no frame in {TIMEOUT_S} s",
                                  reason="timeout")
            frame = self._conn.recv()
        except (OSError, EOFError) as error:
            raise SensorFault(f"franky-sim camera: {error}", reason="timeout") from error
        k = Intrinsics(frame["width"], frame["height"], frame["fx"], frame["fy"], frame["cx"],
                       frame["cy"])
        return CameraImage(np.asarray(frame["rgb"], np.uint8),
                           np.asarray(frame["depth"], np.float32), k, float(frame["time"]))

    def close(self) -> None:
        self._conn.close()
