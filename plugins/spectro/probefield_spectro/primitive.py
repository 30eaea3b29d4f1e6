"""Hover the spectrometer window just off the surface and take readings.

The primitive records every reading; averaging happens in the converter, so a recorded
trace keeps its spread and can be re-labelled with another model later.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from probefield_sdk import InteractionTarget, MotionFailed, Pose, RobotContext, Sensor, Trace
from probefield_spectro.bands import WAVELENGTHS_NM
from probefield_spectro.settings import SpectroSettings

log = logging.getLogger(__name__)

MODE_ID = "spectro"
#: The tool frame at the centre of the spectrometer window, z out of the window.
TOOL = "spectrometer"


def dither_offsets(normal: np.ndarray, count: int, radius: float) -> np.ndarray:
    """(count, 3) world offsets of the readings: the first at the target, the others evenly
    on a ring of `radius` in the plane normal to `normal` (all zero for radius 0)."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    helper = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(n, helper)
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    angles = 2 * np.pi * np.arange(max(count - 1, 0)) / max(count - 1, 1)
    ring = radius * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v)
    return np.vstack([np.zeros((1, 3)), ring])[:count]


class HoverAndRead:
    """Move to `standoff` along the normal facing the surface, read N times (moving the
    spot by `dither_m` between readings when set)."""

    def __init__(self, settings: SpectroSettings | None = None) -> None:
        self.settings = settings or SpectroSettings()

    def approach_pose(self, target: InteractionTarget) -> tuple[Pose, str]:
        """The reading pose: `standoff_m` along the normal, window facing the surface; the
        spot is round, so the roll is the host's to choose."""
        s = self.settings
        return Pose.approaching(target.point + s.standoff_m * target.normal, -target.normal,
                                free_roll=True), TOOL

    def execute(self, robot: RobotContext, target: InteractionTarget, sensor: Sensor) -> Trace:
        s = self.settings
        reading_pose, _ = self.approach_pose(target)
        robot.move_to(reading_pose, tool=TOOL)
        # No retreat of our own: the arm stays at the reading pose and the host's next
        # transfer leaves from there, checked against the mesh (along the tool axis when
        # close). A retreat pose is one more pose to reach, and one that can fail after the
        # readings were taken: 8 good readings in 9 material runs were lost that way.
        started = time.perf_counter()
        offsets = dither_offsets(target.normal, s.readings, s.dither_m)
        readings, read_at = [], []
        for index, offset in enumerate(offsets):
            if s.dither_m > 0.0 and index > 0:
                try:
                    robot.move_to(Pose(reading_pose.position + offset, reading_pose.rotation,
                                       reading_pose.free_roll), tool=TOOL)
                except MotionFailed as exc:
                    # a spot moved aside that the host will not go to (a neighbour within
                    # its clearance) is not read; the target's own reading stands
                    log.debug("spectro: dithered spot %d not reached: %s", index, exc)
                    continue
            readings.append(np.asarray(sensor.read(robot), dtype=float))
            read_at.append(offset)
        elapsed = time.perf_counter() - started
        trace = Trace(mode=MODE_ID)
        trace.add("counts", np.stack(readings), "counts")
        trace.add("wavelength_nm", np.asarray(WAVELENGTHS_NM, dtype=float), "nm")
        if s.dither_m > 0.0:
            trace.add("offset_m", np.stack(read_at), "m")
        trace.meta.update(
            tool=TOOL,
            sensor=sensor.spec.name,
            standoff_m=s.standoff_m,
            readings=len(readings),
            read_s=elapsed,
        )
        log.debug("spectro: %d readings at %s in %.3f s", len(readings), target.point, elapsed)
        return trace
