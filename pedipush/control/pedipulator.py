"""The pedipulation policy interface plus joint/torque limit helpers shared by implementations."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from hal.types import NUM_JOINTS, FloatArray, JointCommand
from pedipush.config import RobotConfig
from pedipush.control.observation import Observation


@runtime_checkable
class Pedipulator(Protocol):
    """A policy: ``reset()`` before a run, ``act(observation)`` once per control tick."""

    def reset(self) -> None: ...

    def act(self, observation: Observation) -> JointCommand: ...


class JointLimits:
    """Spot's joint position limits and (angle-dependent) torque limits, Spot order."""

    def __init__(self, robot: RobotConfig) -> None:
        lim = robot.joint_limits
        self.lower = np.array([lim.hx.lower, lim.hy.lower, lim.kn.lower] * 4)
        self.upper = np.array([lim.hx.upper, lim.hy.upper, lim.kn.upper] * 4)
        self._hip = np.array([robot.torque_limits["hx"], robot.torque_limits["hy"]])
        table = np.array(robot.knee_torque_table, dtype=np.float64)
        self._knee_q, self._knee_tau = table[:, 0], table[:, 1]
        self.standing = np.array(robot.standing_pose.per_joint())
        self.kp = np.array(robot.kp.per_joint())
        self.kd = np.array(robot.kd.per_joint())

    def clamp_position(self, q: npt.ArrayLike) -> FloatArray:
        return np.minimum(np.maximum(np.asarray(q, dtype=np.float64), self.lower), self.upper)

    def knee_torque_limit(self, knee_q: npt.ArrayLike) -> FloatArray:
        """Knee torque limit (N·m) at knee angles ``knee_q`` (piecewise linear table)."""
        return np.asarray(np.interp(np.asarray(knee_q, dtype=np.float64), self._knee_q, self._knee_tau))

    def torque_limit(self, q: npt.ArrayLike) -> FloatArray:
        """Per-joint torque limit at joint angles ``q`` (the knee's depends on its angle)."""
        qa = np.asarray(q, dtype=np.float64)
        out = np.empty(NUM_JOINTS)
        out[0::3], out[1::3] = self._hip[0], self._hip[1]
        out[2::3] = np.interp(qa[2::3], self._knee_q, self._knee_tau)
        return out

    def clamp_torque(self, tau: npt.ArrayLike, q: npt.ArrayLike) -> FloatArray:
        lim = self.torque_limit(q)
        return np.clip(np.asarray(tau, dtype=np.float64), -lim, lim)

    def near_limit(self, q: npt.ArrayLike, margin_rad: float) -> npt.NDArray[np.bool_]:
        qa = np.asarray(q, dtype=np.float64)
        return (qa < self.lower + margin_rad) | (qa > self.upper - margin_rad)

    def stand_command(self, stamp_s: float = 0.0, load: npt.ArrayLike | None = None) -> JointCommand:
        """The safe fallback: standing pose with the default gains."""
        return JointCommand(
            position=self.standing,
            velocity=np.zeros(NUM_JOINTS),
            load=np.zeros(NUM_JOINTS) if load is None else np.asarray(load, dtype=np.float64),
            kp=self.kp,
            kd=self.kd,
            stamp_s=stamp_s,
        )
