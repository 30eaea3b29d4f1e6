"""The push itself: wait beside the face, push horizontally until the object slides, back off."""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import NDArray

from probefield_push.feasibility import horizontal_normals
from probefield_push.settings import PushSettings
from probefield_push.slip_stop import SlipStop
from probefield_sdk import (
    GuardedMove,
    InteractionFailed,
    InteractionTarget,
    MotionTrace,
    Pose,
    RobotContext,
    Sensor,
    Trace,
)

log = logging.getLogger(__name__)


class PushPrimitive:
    """Pushes a side face horizontally at the contact height and records the force.

    The push is horizontal even when the face normal tilts a little, so the push loads
    the object's support friction rather than pressing it into the table. The rod itself
    points down at `tool_pitch_deg` (its spherical tip pushes the same way whatever its
    angle): a horizontal rod would need the wrist near the table, which the arm cannot
    reach for most low contacts. The guarded
    move stops at the first sustained sliding (`SlipStop`), on the force limit, or after
    `max_travel` past the face.
    """

    def __init__(self, settings: PushSettings) -> None:
        self.settings = settings

    def approach_pose(self, target: InteractionTarget) -> tuple[Pose, str]:
        """The pre-contact pose: `standoff` out from the face, rod pitched down."""
        s = self.settings
        outward = horizontal_normals(target.normal)
        if not np.any(outward):
            raise InteractionFailed(
                f"target normal {target.normal.round(3).tolist()} is vertical: not a side face",
                reason="not_a_side_face",
            )
        pitch = np.radians(s.tool_pitch_deg)
        tool_axis = np.cos(pitch) * -outward + np.sin(pitch) * np.array([0.0, 0.0, -1.0])
        return Pose.approaching(target.point + s.standoff * outward, tool_axis), s.tool

    def execute(self, robot: RobotContext, target: InteractionTarget, sensor: Sensor) -> Trace:
        s = self.settings
        pre_contact, _ = self.approach_pose(target)
        push = -horizontal_normals(target.normal)
        robot.move_to(pre_contact, tool=s.tool)
        wrench_before = sensor.read(robot)
        try:
            touch = robot.guarded_move(GuardedMove(
                direction=push, distance=s.standoff + s.max_travel, speed=s.push_speed,
                max_force=s.touch_force, tool=s.tool,
            ))
            origin = touch.position[0] if len(touch) else pre_contact.position
            free = touch.force_against(push) < s.contact_force
            free = np.cumprod(free).astype(bool)  # the leading samples before any contact
            prefix = ((touch.position[free] - origin) @ push, touch.force_against(push)[free])
            stop = SlipStop(push, free_travel=0.5 * s.standoff, criteria=s.slip_criteria(),
                            origin=origin, prefix=prefix)
            move = GuardedMove(
                direction=push, distance=s.max_travel, speed=s.push_speed,
                max_force=s.max_force, tool=s.tool, stop_on=stop,
            )
            motion = touch if touch.stop_reason != "force_limit" else robot.guarded_move(move)
        finally:
            robot.move_to(pre_contact, tool=s.tool)
        wrench_after = sensor.read(robot)
        log.debug(
            "push at %s: %d samples, stopped by %s (onset %s)", target.point.round(4).tolist(),
            len(motion), motion.stop_reason, stop.fired.onset if stop.fired else None,
        )
        return self._trace(touch, motion, origin, free, move, target, wrench_before,
                           wrench_after)

    def _trace(
        self, touch: MotionTrace, motion: MotionTrace, origin: NDArray[np.float64],
        free: NDArray[np.bool_], move: GuardedMove, target: InteractionTarget,
        wrench_before: NDArray[np.float64], wrench_after: NDArray[np.float64],
    ) -> Trace:
        """The free approach before contact, then the push from rest, on one axis.

        The approach's contact samples (the impact) are left out of the main channels and
        kept whole in `touch_*`, so a person can still see them.
        """
        s = self.settings
        d = move.direction
        pushed = motion is not touch
        everything = np.ones(len(motion), bool)
        # a push that never touched keeps its whole approach: the converter finds no contact
        parts = [(touch, free), (motion, everything)] if pushed else [(touch, everything)]
        position = np.concatenate([m.position[k] for m, k in parts])
        commanded = np.concatenate([m.commanded[k] for m, k in parts])
        trace = Trace(mode=s.mode_id)
        trace.add("displacement", (position - origin) @ d, "m")
        trace.add("commanded_displacement", (commanded - origin) @ d, "m")
        trace.add("force", np.concatenate([m.force_against(d)[k] for m, k in parts]), "N")
        t_offset = touch.t[-1] if len(touch) else 0.0
        trace.add("time", np.concatenate(
            [m.t[k] + (t_offset if m is motion and pushed else 0.0) for m, k in parts]), "s")
        trace.add("wrench", np.concatenate([m.wrench[k] for m, k in parts]), "N, N m")
        trace.add("touch_displacement", (touch.position - origin) @ d, "m")
        trace.add("touch_force", touch.force_against(d), "N")
        trace.meta.update(
            # the free part of the approach leads the trace: where the face really was, which
            # may be nearer than half the standoff when the map placed it a little too far
            free_samples=int(free.sum()) if pushed else None,
            stop_reason=motion.stop_reason,
            touch_peak_n=float(touch.force_against(d).max()) if len(touch) else 0.0,
            tool=s.tool,
            standoff=s.standoff,
            max_force=s.max_force,
            push_direction=move.direction.tolist(),
            contact_height=float(target.point[2]),
            target_point=target.point.tolist(),
            target_normal=target.normal.tolist(),
            pixel=list(target.pixel),
            view=target.view,
            wrench_before=np.asarray(wrench_before, dtype=float).tolist(),
            wrench_after=np.asarray(wrench_after, dtype=float).tolist(),
            settings=s.model_dump(),
        )
        return trace
