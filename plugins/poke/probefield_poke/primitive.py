"""The press itself: approach from above, push straight down slowly on a force limit, back off."""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import NDArray

from probefield_poke.settings import PokeSettings
from probefield_sdk import (
    UP,
    GuardedMove,
    InteractionTarget,
    MotionTrace,
    Pose,
    RobotContext,
    Sensor,
    Trace,
)

log = logging.getLogger(__name__)


class PokePrimitive:
    """Presses the tool straight down into a top surface and records the contact.

    Top-down, as the paper pokes, not along the map's normal: the feasibility rule admits
    tops tilted up to `max_tilt_deg`, and a normal estimated from noisy depth is off by a
    few degrees, more than the friction angle of a smooth tip on a smooth top, so a press
    along it slides off; pressing along gravity loads the top however its normal was read.
    From the pre-contact pose, a standoff away, the tool descends faster to `press_from`
    above the target, where the slow press starts: the press's trace begins with free
    motion the converter measures the force noise from, and it may travel `max_depth` past
    the surface the map predicted, which absorbs reconstruction error in the target point.
    The standoff keeps the transfer clear of a surface the map misplaced; the descent, a
    guarded move of its own, stops on contact, and the press then starts over from the
    standoff, at press speed all the way.
    """

    def __init__(self, settings: PokeSettings) -> None:
        self.settings = settings

    def approach_pose(self, target: InteractionTarget) -> tuple[Pose, str]:
        """The pre-contact pose: `standoff` above the target, tool axis pointing down. The
        tip is round, so its roll is free: the host turns the wrist as little as it can."""
        s = self.settings
        return Pose.approaching(target.point + s.standoff * UP, -UP, free_roll=True), s.tool

    def execute(self, robot: RobotContext, target: InteractionTarget, sensor: Sensor) -> Trace:
        s = self.settings
        press = -UP
        pre_contact, _ = self.approach_pose(target)
        robot.move_to(pre_contact, tool=s.tool)
        wrench_before = sensor.read(robot)
        try:
            start = self._descend(robot, pre_contact)
            move = GuardedMove(
                direction=press,
                distance=start + s.max_depth,
                speed=s.press_speed,
                max_force=s.max_force,
                tool=s.tool,
            )
            motion = robot.guarded_move(move)
        finally:
            robot.move_to(pre_contact, tool=s.tool)
        wrench_after = sensor.read(robot)
        log.debug(
            "poke at %s: %d samples from %.3f m up, stopped by %s",
            target.point.round(4).tolist(), len(motion), start, motion.stop_reason,
        )
        return self._trace(motion, move, start, target, wrench_before, wrench_after)

    def _descend(self, robot: RobotContext, pre_contact: Pose) -> float:
        """Lower the tool to `press_from` above the target; the height the press starts
        from: `press_from`, or the full standoff where the descent met something."""
        s = self.settings
        if s.press_from >= s.standoff:
            return s.standoff
        descent = robot.guarded_move(GuardedMove(
            direction=-UP, distance=s.standoff - s.press_from, speed=s.descent_speed,
            max_force=s.descent_force, tool=s.tool,
        ))
        if descent.stop_reason == "travel_limit":
            return s.press_from
        log.info("poke: the descent stopped %.3f m above the target (%s): pressing "
                 "from the standoff", s.standoff - float(descent.travel(-UP)[-1])
                 if len(descent) else s.standoff, descent.stop_reason)
        robot.move_to(pre_contact, tool=s.tool)
        return s.standoff

    def _trace(
        self, motion: MotionTrace, move: GuardedMove, start: float,
        target: InteractionTarget, wrench_before: NDArray[np.float64],
        wrench_after: NDArray[np.float64],
    ) -> Trace:
        s = self.settings
        trace = Trace(mode=s.mode_id)
        trace.add("displacement", motion.travel(move.direction), "m")
        commanded = (
            (motion.commanded - motion.position[0]) @ move.direction
            if len(motion)
            else np.zeros(0)
        )
        trace.add("commanded_displacement", commanded, "m")
        trace.add("force", motion.force_against(move.direction), "N")
        trace.add("time", motion.t, "s")
        trace.add("wrench", motion.wrench, "N, N m")
        trace.meta.update(
            stop_reason=motion.stop_reason,
            tool=s.tool,
            standoff=start,  # where this press started: the converter's free travel
            max_force=s.max_force,
            press_direction=move.direction.tolist(),
            target_point=target.point.tolist(),
            target_normal=target.normal.tolist(),
            pixel=list(target.pixel),
            view=target.view,
            wrench_before=np.asarray(wrench_before, dtype=float).tolist(),
            wrench_after=np.asarray(wrench_after, dtype=float).tolist(),
            settings=s.model_dump(),
        )
        return trace
