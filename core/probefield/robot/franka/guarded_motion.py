"""Guarded moves on the real Franka: a straight tool motion under franky's Cartesian
impedance, its setpoint streamed from here, stopped on force, travel or the caller's
condition, with an in-loop franky `Reaction` as the force backstop.

A mixin of `FrankaBackend` (`backend.py`), which owns the connection, the config and the
helpers named below.
"""

from __future__ import annotations

import logging
import time
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from probefield.robot.backend import RobotUnavailable
from probefield.robot.franka.config import RealRobotConfig
from probefield_sdk import GuardedMove, MotionFailed, MotionTrace

log = logging.getLogger(__name__)

#: After a guarded move the setpoint is held at the measured pose this long, so the contact
#: unloads through the impedance before the torque loop ramps down.
RELEASE_S = 0.05
#: The in-loop reaction fires this much above the requested force: our Python loop stops the
#: move at `max_force`; the reaction is the backstop for when it cannot.
REACTION_MARGIN = 1.3
#: A guarded move whose robot clock (it paces the setpoint) runs this many times slower than
#: the host's ends as RobotUnavailable: the robot stopped stepping with the connection up.
STALLED_CLOCK_FACTOR = 4.0


def force_norm_above(franky: ModuleType, limit: float) -> Any:
    """A franky `Condition` on |F_ext| (sign-free, so the wrench convention cannot invert it)."""
    m = franky.Measure
    return (m.FORCE_X * m.FORCE_X + m.FORCE_Y * m.FORCE_Y + m.FORCE_Z * m.FORCE_Z) > limit**2


class GuardedMotion:
    """`guarded_move` and what it needs beyond the backend's own helpers."""

    config: RealRobotConfig
    robot: Any
    _franky: ModuleType

    def guarded_move(self, move: GuardedMove) -> MotionTrace:
        """Straight tool motion under Cartesian impedance, streamed from here at `guarded_rate_hz`.

        franky's `CartesianImpedanceTrackingMotion` runs the impedance law in its 1 kHz loop;
        we move its setpoint along the line at `speed` (the same law the simulator uses, so a
        trace's force-vs-travel slope means the same thing on both), record each sample and
        decide when to stop. The setpoint is the EE frame's; under pure translation the tool
        moves by the same vector, so `commanded` is the tool start plus the setpoint travel.

        The move starts from rest (`_settle`): a joint motion can return while the arm is
        still closing on its goal (franky-sim's PD lags it by ~1 cm), and a press started
        then begins above and beside its pre-contact pose with the arm still moving.
        The setpoint advances with the robot's clock (`state.time`), which is the clock its
        controller tracks the setpoint in: on the arm it runs with the host's, but a
        simulator below real time (a busy CPU: franky-sim ran at 0.87x beside the bench)
        would otherwise be led faster than `speed` and the trace's times would not be the
        samples' own.
        """
        franky, cfg = self._franky, self.config
        self._check_tool(move.tool)
        max_force = min(move.max_force, cfg.limits.max_contact_force)
        speed = min(move.speed, cfg.limits.max_guarded_speed)
        stiffness = min(move.stiffness, cfg.limits.max_stiffness)
        if max_force < move.max_force or speed < move.speed:
            log.info("guarded move capped to %.1f N, %.3f m/s by real.yaml limits",
                     max_force, speed)
        self._settle()
        q0 = self.joint_positions()
        tool0 = self._frame(q0, move.tool)[:3, 3]
        end = tool0 + move.direction * move.distance
        self._check_point(end, f"{move.tool} guarded-move end")
        floor = cfg.table_height - cfg.max_below_table
        if end[2] < floor:
            raise MotionFailed(f"guarded move would command {move.tool} to z={end[2]:.3f}, "
                               f"more than {cfg.max_below_table} m below the table",
                               reason="workspace")

        ee0 = np.asarray(self._state().O_T_EE.matrix, dtype=float)
        motion = franky.CartesianImpedanceTrackingMotion(
            translational_stiffness=stiffness,
            rotational_stiffness=cfg.limits.rotational_stiffness)
        motion.set_reference(franky.CartesianReference(franky.Affine(ee0)))
        backstop: list[bool] = []
        reaction = franky.Reaction(force_norm_above(franky, max_force * REACTION_MARGIN),
                                   franky.TorqueStopMotion())
        reaction.register_callback(lambda state, rel, abs_: backstop.append(True))
        motion.add_reaction(reaction)

        period = 1.0 / cfg.guarded_rate_hz
        duration = move.distance / speed
        t_s: list[float] = []
        positions: list[NDArray] = []
        commanded: list[NDArray] = []
        wrenches: list[NDArray] = []
        stop = "travel_limit"
        try:
            self.robot.move(motion, asynchronous=True)
            state = self._state()
            start = state.time.to_sec()
            # a robot clock that stops while the connection stays up must not hang the loop
            deadline = time.monotonic() + STALLED_CLOCK_FACTOR * duration + 5.0
            while True:
                tick = time.monotonic()
                t = state.time.to_sec() - start
                travel = min(t * speed, move.distance)
                target = ee0.copy()
                target[:3, 3] += move.direction * travel
                moving = travel < move.distance
                twist = franky.Twist(move.direction * (speed if moving else 0.0), np.zeros(3))
                motion.set_reference(franky.CartesianReference(franky.Affine(target), twist))
                q = np.asarray(state.q, dtype=float)
                t_s.append(t)
                positions.append(self._frame(q, move.tool)[:3, 3].copy())
                commanded.append(tool0 + move.direction * travel)
                wrenches.append(cfg.wrench_sign * np.asarray(state.O_F_ext_hat_K, dtype=float))
                if backstop or np.linalg.norm(wrenches[-1][:3]) >= max_force:
                    stop = "force_limit"
                    break
                if move.stop_on is not None and move.stop_on(self._trace(
                        t_s, positions, commanded, wrenches, "none")):
                    stop = "condition"
                    break
                if t >= duration:
                    break
                if tick > deadline:
                    self.robot.stop()
                    raise RobotUnavailable(
                        f"guarded move: the robot's clock advanced {t:.1f} s in "
                        f"{STALLED_CLOCK_FACTOR * duration + 5.0:.0f} s; the robot at "
                        f"{cfg.robot_host} is not running its control loop")
                # Raises what the control thread hit; its boolean does not track an
                # asynchronous torque motion (franky 2.0 reads False while it runs).
                self.robot.poll_motion()
                time.sleep(max(0.0, period - (time.monotonic() - tick)))
                state = self._state()
            self._release(motion)
        except self._errors() as error:
            raise self._recover(error, "guarded move") from error
        return self._trace(t_s, positions, commanded, wrenches, stop)

    def _release(self, motion: Any) -> None:
        """Setpoint to the measured pose, then ramp the torque loop down (TorqueStopMotion)."""
        franky = self._franky
        here = np.asarray(self._state().O_T_EE.matrix, dtype=float)
        motion.set_reference(franky.CartesianReference(franky.Affine(here)))
        time.sleep(RELEASE_S)
        self.robot.move(franky.TorqueStopMotion(), asynchronous=True)
        self.robot.join_motion()

    @staticmethod
    def _trace(t: list[float], position: list[NDArray], commanded: list[NDArray],
               wrench: list[NDArray], stop: str) -> MotionTrace:
        if not t:
            return MotionTrace(stop_reason=stop)
        return MotionTrace(np.asarray(t), np.asarray(position), np.asarray(commanded),
                           np.asarray(wrench), stop)
