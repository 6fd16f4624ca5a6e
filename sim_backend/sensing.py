"""Sensor models shared by the sim plant and the training physics."""

from __future__ import annotations

import mujoco
import numpy as np

from hal.types import FloatArray


def tilted_quat(quat: FloatArray, tilt_err: FloatArray) -> FloatArray:
    """``quat`` (w, x, y, z) rotated by a roll/pitch error ``tilt_err`` (rad, about the world x
    and y axes): the IMU's attitude estimate of a body at ``quat``."""
    angle = float(np.hypot(tilt_err[0], tilt_err[1]))
    q_err = np.array([1.0, 0.0, 0.0, 0.0])
    if angle > 0:  # a tilt error about a horizontal world axis
        q_err[0] = np.cos(angle / 2)
        q_err[1:3] = np.sin(angle / 2) * np.asarray(tilt_err) / angle
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, q_err, np.ascontiguousarray(quat, dtype=np.float64))
    return out
