"""The hand-written Spot MJCF (sim_backend/assets/spot.xml): spec, standing pose, actuator layout."""

from __future__ import annotations

import functools
import logging
from pathlib import Path

import mujoco
import numpy as np

from hal.types import NUM_JOINTS, FloatArray, yaw_to_quat
from sim_backend import names

log = logging.getLogger(__name__)

SPOT_XML: Path = Path(__file__).resolve().parent / "assets" / "spot.xml"
#: Scale applied to the public link masses (50.34 kg model) to reach the published 32.5 kg.
MASS_SCALE = 32.5 / 50.34
FOOT_RADIUS_M = 0.036
#: Standing joint angles per leg (hx, hy, kn), shared/REFERENCE.md.
STANDING_LEG = (0.0, 1.04, -1.8)
STANDING_JOINTS: FloatArray = np.array(STANDING_LEG * 4, dtype=np.float64)
#: qpos / qvel sizes of the robot (free joint + 12 leg joints).
ROBOT_NQ = 7 + NUM_JOINTS
ROBOT_NV = 6 + NUM_JOINTS


def spot_spec() -> mujoco.MjSpec:
    """A fresh MjSpec of the robot alone, with the <option> defaults (elliptic cone,
    impratio 10, implicitfast). Callers add the world (ground, stairs, objects, camera site)."""
    return mujoco.MjSpec.from_file(str(SPOT_XML))


@functools.lru_cache(maxsize=1)
def _standing_foot_height_body() -> float:
    """Foot sphere centre height (body frame) at the standing pose; all four feet agree."""
    model = spot_spec().compile()
    data = mujoco.MjData(model)
    data.qpos[:ROBOT_NQ] = standing_qpos_at_height(0.0, 0.0, 0.0, 0.0)
    mujoco.mj_kinematics(model, data)
    zs = [float(data.site(s).xpos[2]) for s in names.FOOT_SITES]
    return float(np.mean(zs))


def standing_qpos_at_height(x: float, y: float, yaw: float, body_z: float,
                            joints: FloatArray | None = None) -> FloatArray:
    """Robot qpos slice (19,) with the base at (x, y, body_z), yawed, level, legs at ``joints``."""
    q = np.zeros(ROBOT_NQ)
    q[0:3] = (x, y, body_z)
    q[3:7] = yaw_to_quat(yaw)
    q[7:] = STANDING_JOINTS if joints is None else joints
    return q


def standing_body_height() -> float:
    """Body height above flat ground when standing in the default pose with feet touching."""
    return FOOT_RADIUS_M - _standing_foot_height_body()


def standing_qpos(x: float, y: float, yaw: float, ground_z: float) -> FloatArray:
    """Robot qpos slice (19,) standing on flat ground at ``ground_z``, feet just touching."""
    return standing_qpos_at_height(x, y, yaw, ground_z + standing_body_height())


def actuator_ids(model: mujoco.MjModel) -> np.ndarray:
    """Actuator ids in Spot joint order (resolved once by callers)."""
    return np.array([model.actuator(n).id for n in names.ACTUATORS], dtype=np.int64)


def joint_qpos_adr(model: mujoco.MjModel) -> np.ndarray:
    """qpos addresses of the 12 leg joints in Spot joint order."""
    return np.array([model.jnt_qposadr[model.joint(n).id] for n in names.JOINTS], dtype=np.int64)


def joint_dof_adr(model: mujoco.MjModel) -> np.ndarray:
    """qvel addresses of the 12 leg joints in Spot joint order."""
    return np.array([model.jnt_dofadr[model.joint(n).id] for n in names.JOINTS], dtype=np.int64)


def root_adr(model: mujoco.MjModel) -> tuple[int, int]:
    """(qpos address, qvel address) of the robot's free joint."""
    jid = model.joint(names.ROOT_JOINT).id
    return int(model.jnt_qposadr[jid]), int(model.jnt_dofadr[jid])
