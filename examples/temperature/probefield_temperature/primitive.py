"""Hover the thermometer over the surface and read a few times.

Every reading goes into the trace; the converter averages them, so the spread survives
into the run record and a trace can be re-labelled later.
"""

from __future__ import annotations

import numpy as np

from probefield_sdk import InteractionTarget, Pose, RobotContext, Sensor, Trace
from probefield_temperature.settings import TemperatureSettings

MODE_ID = "temperature"
#: The tool frame at the thermometer lens, z along its line of sight.
TOOL = "thermometer"


class HoverAndMeasure:
    """No contact: stop `standoff_m` off the surface, looking along -normal."""

    def __init__(self, settings: TemperatureSettings | None = None) -> None:
        self.settings = settings or TemperatureSettings()

    def approach_pose(self, target: InteractionTarget) -> tuple[Pose, str]:
        """Where the measurement is taken: `standoff_m` off the surface, lens facing it. The
        lens sees a round spot, so the roll about its axis is free for the host to choose."""
        s = self.settings
        return Pose.approaching(target.point + s.standoff_m * target.normal, -target.normal,
                                free_roll=True), TOOL

    def execute(self, robot: RobotContext, target: InteractionTarget, sensor: Sensor) -> Trace:
        s = self.settings
        robot.move_to(self.approach_pose(target)[0], tool=TOOL)
        # no retreat: the host's next transfer leaves from the hover pose, checked against
        # the mesh, and backs off along the tool axis when it is close to a surface
        readings = [np.asarray(sensor.read(robot), dtype=float).reshape(-1)
                    for _ in range(s.readings)]
        trace = Trace(mode=MODE_ID)
        trace.add("temperature", np.concatenate(readings), "degC")
        trace.meta.update(tool=TOOL, standoff_m=s.standoff_m, readings=len(readings))
        return trace
