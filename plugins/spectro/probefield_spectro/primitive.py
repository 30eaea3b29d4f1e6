"""Hover the spectrometer window just off the surface and take readings.

The primitive records every reading; averaging happens in the converter, so a recorded
trace keeps its spread and can be re-labelled with another model later.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from probefield_sdk import InteractionTarget, Pose, RobotContext, Sensor, Trace
from probefield_spectro.bands import WAVELENGTHS_NM
from probefield_spectro.settings import SpectroSettings

log = logging.getLogger(__name__)

MODE_ID = "spectro"
#: The tool frame at the centre of the spectrometer window, z out of the window.
TOOL = "spectrometer"


class HoverAndRead:
    """Move to `standoff` along the normal facing the surface, read N times."""

    def __init__(self, settings: SpectroSettings | None = None) -> None:
        self.settings = settings or SpectroSettings()

    def approach_pose(self, target: InteractionTarget) -> tuple[Pose, str]:
        """The reading pose: `standoff_m` along the normal, window facing the surface."""
        s = self.settings
        return Pose.approaching(target.point + s.standoff_m * target.normal, -target.normal), TOOL

    def execute(self, robot: RobotContext, target: InteractionTarget, sensor: Sensor) -> Trace:
        s = self.settings
        reading_pose, _ = self.approach_pose(target)
        robot.move_to(reading_pose, tool=TOOL)
        # No retreat of our own: the arm stays at the reading pose and the host's next
        # transfer leaves from there, checked against the mesh (along the tool axis when
        # close). A retreat pose is one more pose to reach, and one that can fail after the
        # readings were taken: 8 good readings in 9 material runs were lost that way.
        started = time.perf_counter()
        readings = [np.asarray(sensor.read(robot), dtype=float) for _ in range(s.readings)]
        elapsed = time.perf_counter() - started
        trace = Trace(mode=MODE_ID)
        trace.add("counts", np.stack(readings), "counts")
        trace.add("wavelength_nm", np.asarray(WAVELENGTHS_NM, dtype=float), "nm")
        trace.meta.update(
            tool=TOOL,
            sensor=sensor.spec.name,
            standoff_m=s.standoff_m,
            readings=len(readings),
            read_s=elapsed,
        )
        log.debug("spectro: %d readings at %s in %.3f s", len(readings), target.point, elapsed)
        return trace
