"""The simulated arm's controllers: joint trajectories and Cartesian impedance.

Like the real Franka's: transfers follow joint-space trajectories with computed-torque
tracking; contact moves are Cartesian impedance control (a spring-damper pulling the tool
towards a moving setpoint), so contact forces rise gradually with the setpoint's lead and a
guarded move stops on force without the overshoot a stiff position loop would give.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

JOINT_KP = np.array([400.0, 400.0, 400.0, 400.0, 250.0, 150.0, 100.0])
JOINT_KD = 2.0 * np.sqrt(JOINT_KP)
ROT_STIFFNESS = 60.0  # N m / rad
NULL_STIFFNESS = 10.0  # N m / rad, pulls the redundant joint towards the posture


@dataclass
class ArmHandles:
    """Indices of the arm in a compiled model."""

    qpos: NDArray[np.int64]
    dofs: NDArray[np.int64]
    actuators: NDArray[np.int64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    effort: NDArray[np.float64]
    bodies: NDArray[np.int64]

    @classmethod
    def from_model(cls, model: mujoco.MjModel, joints: list[str], actuators: list[str],
                   effort: NDArray, bodies: list[int]) -> ArmHandles:
        ids = [model.joint(j).id for j in joints]
        return cls(
            qpos=np.array([model.jnt_qposadr[i] for i in ids]),
            dofs=np.array([model.jnt_dofadr[i] for i in ids]),
            actuators=np.array([model.actuator(a).id for a in actuators]),
            lower=np.array([model.jnt_range[i][0] for i in ids]),
            upper=np.array([model.jnt_range[i][1] for i in ids]),
            effort=np.asarray(effort, dtype=float),
            bodies=np.array(bodies),
        )


class ArmController:
    """Computes joint torques each physics step; stateless apart from the model handles."""

    def __init__(self, model: mujoco.MjModel, arm: ArmHandles) -> None:
        self.model = model
        self.arm = arm
        self._mass = np.zeros((model.nv, model.nv))
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        # Made once: a guarded move calls impedance_step a thousand times a simulated second
        self._arm_block = np.ix_(arm.dofs, arm.dofs)
        self._eye6 = 1e-4 * np.eye(6)
        self._eye_arm = np.eye(len(arm.dofs))
        self._no_twist = np.zeros(6)

    def q(self, data: mujoco.MjData) -> NDArray:
        return data.qpos[self.arm.qpos].copy()

    def dq(self, data: mujoco.MjData) -> NDArray:
        return data.qvel[self.arm.dofs].copy()

    def _arm_mass(self, data: mujoco.MjData) -> NDArray:
        mujoco.mj_fullM(self.model, data, self._mass)
        return self._mass[self._arm_block]

    def _apply(self, data: mujoco.MjData, torque: NDArray) -> None:
        torque = torque + data.qfrc_bias[self.arm.dofs]
        data.ctrl[self.arm.actuators] = np.clip(torque, -self.arm.effort, self.arm.effort)

    def joint_step(self, data: mujoco.MjData, q_ref: NDArray, dq_ref: NDArray,
                   ddq_ref: NDArray) -> None:
        """Computed-torque tracking of a joint reference."""
        e = q_ref - self.q(data)
        de = dq_ref - self.dq(data)
        self._apply(data, self._arm_mass(data) @ (ddq_ref + JOINT_KP * e + JOINT_KD * de))

    def tool_jacobian(self, data: mujoco.MjData, body: int) -> NDArray:
        mujoco.mj_jacBody(self.model, data, self._jacp, self._jacr, body)
        return np.vstack([self._jacp[:, self.arm.dofs], self._jacr[:, self.arm.dofs]])

    def impedance_step(
        self, data: mujoco.MjData, body: int, x_ref: NDArray, r_ref: NDArray,
        stiffness: float, posture: NDArray, v_ref: NDArray | None = None,
    ) -> None:
        """Cartesian spring-damper on the tool body, posture task in the null space.

        The damper acts on the velocity error to the moving setpoint, so in free motion the
        tool does not lag behind it; otherwise the lag would be released as a force step on
        first contact instead of the gradual rise a guarded move relies on.
        """
        jac = self.tool_jacobian(data, body)
        q, dq = self.q(data), self.dq(data)
        twist = jac @ dq
        x = data.xpos[body]
        rot = data.xmat[body].reshape(3, 3)
        err_rot = np.zeros(3)
        quat_err = np.zeros(4)
        mujoco.mju_mat2Quat(quat_err, (r_ref @ rot.T).ravel())
        mujoco.mju_quat2Vel(err_rot, quat_err, 1.0)
        m_inv_jt = np.linalg.solve(self._arm_mass(data), jac.T)
        lam = np.linalg.inv(jac @ m_inv_jt + self._eye6)
        k = np.array([stiffness] * 3 + [ROT_STIFFNESS] * 3)
        d = 2.0 * np.sqrt(k * np.maximum(np.diag(lam), 1e-3))
        target_twist = self._no_twist if v_ref is None else np.concatenate([v_ref, np.zeros(3)])
        wrench = k * np.concatenate([x_ref - x, err_rot]) + d * (target_twist - twist)
        torque = jac.T @ wrench
        null = self._eye_arm - jac.T @ (m_inv_jt @ lam).T
        posture_torque = NULL_STIFFNESS * (posture - q) - 2 * np.sqrt(NULL_STIFFNESS) * dq
        self._apply(data, torque + null @ posture_torque)


def joint_trajectory(
    start: NDArray, goal: NDArray, velocity_limits: NDArray, speed_scale: float, dt: float
) -> tuple[NDArray, NDArray, NDArray]:
    """Quintic time-scaled straight line in joint space; (q, dq, ddq) per control step."""
    delta = goal - start
    duration = max(float(np.max(np.abs(delta) / (velocity_limits * speed_scale))) * 1.875, 0.2)
    t = np.arange(0.0, duration + dt, dt) / duration
    t = np.clip(t, 0.0, 1.0)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    ds = (30 * t**2 - 60 * t**3 + 30 * t**4) / duration
    dds = (60 * t - 180 * t**2 + 120 * t**3) / duration**2
    return start + s[:, None] * delta, ds[:, None] * delta, dds[:, None] * delta
