"""SimRobot: hal ``Robot`` over the MuJoCo Spot — servo law in actuators, odometry, watchdog.

What it reports is what a real Spot reports, never the sim's truth: joint encoders and torque
sensing with noise (the torque with the nominal motor constant), the body pose from odometry that
drifts in translation and heading along the walked path, roll/pitch from an IMU-like estimate
(per-trial bias + white noise), noisy body rates, and foot-contact flags of the stance feet only
(a foot loaded on the terrain; contact with a movable object is never reported).
"""

from __future__ import annotations

import enum
import functools
import logging
from collections.abc import Callable
from typing import Concatenate, ParamSpec, TypeVar

import mujoco
import numpy as np

from hal.errors import CommandRejectedError, NotConnectedError, SafetyStopError
from hal.lifecycle import ContextLifecycle
from hal.robot_description import RobotDescription
from hal.types import (
    NUM_JOINTS,
    BodyState,
    FloatArray,
    JointCommand,
    JointState,
    RobotState,
    WalkGoal,
    WalkState,
    WalkStatus,
)
from pedipush.config import SimConfig
from sim_backend import names
from sim_backend.kinematics import PlantKinematics
from sim_backend.locomotion import KinematicWalker
from sim_backend.plant import PlantParameters
from sim_backend.sensing import tilted_quat
from sim_backend.spot_model import DESCRIPTION, actuator_ids, joint_dof_adr, joint_qpos_adr, root_adr
from sim_backend.standing import StandingController
from sim_backend.world import Controller, SimWorld

log = logging.getLogger(__name__)

STAND_KD_SCALE = 5.0

P = ParamSpec("P")
R = TypeVar("R")


def _locked(fn: Callable[Concatenate[SimRobot, P], R]) -> Callable[Concatenate[SimRobot, P], R]:
    """Run a SimRobot method under the world's lock (a realtime physics thread may be stepping)."""

    @functools.wraps(fn)
    def wrapper(self: SimRobot, *args: P.args, **kwargs: P.kwargs) -> R:
        with self.world.lock:
            return fn(self, *args, **kwargs)

    return wrapper


class Mode(enum.Enum):
    STAND = "stand"  # built-in standing controller (also the safe stop)
    JOINT = "joint"  # user joint-level commands
    WALK = "walk"  # built-in locomotion stand-in


class SimRobot(ContextLifecycle):
    """Spot in MuJoCo behind the hal ``Robot`` protocol.

    Joint commands set the MuJoCo actuators (gain 1, bias (0, −kp, −kd), ctrl = kp q* + kd q̇* +
    τ_ff) when they are sent; physics integrates the servo law at every step (damping implicitly).
    An internal controller at ``internal_rate_hz`` updates the knee force range from the
    torque–angle table, the odometry, the watchdog, and runs the standing / walking controllers.
    """

    def __init__(
        self,
        world: SimWorld,
        sim_cfg: SimConfig,
        odometry_drift_m_per_m: float,
        rng: np.random.Generator,
        description: RobotDescription = DESCRIPTION,
        internal_rate_hz: float = 50.0,
        watchdog_s: float | None = None,
        plant: PlantParameters | None = None,
        odometry_yaw_drift_deg_per_m: float = 0.0,
        walk_goal_error: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        self.world, self.sim_cfg, self.rng = world, sim_cfg, rng
        #: the plant's parameters (built into the model by the scene builder; latency and motor
        #: strength act here)
        self.plant = plant if plant is not None else PlantParameters()
        self.description = description
        self.watchdog_s = description.watchdog_s if watchdog_s is None else float(watchdog_s)
        self.model, self.data = world.model, world.data
        #: the built-in stand's and the walker's model: the nominal robot alone (not the plant)
        self.kin = PlantKinematics(description)
        self.internal_rate_hz = internal_rate_hz
        m = self.model
        self._act = actuator_ids(m)
        self._qadr = joint_qpos_adr(m)
        self._dadr = joint_dof_adr(m)
        self._rq, self._rv = root_adr(m)
        self._knee_act = self._act[2::3]
        self._knee_q = self._qadr[2::3]
        self._foot_geoms = np.array([world.geom_id(g) for g in names.FOOT_GEOMS])
        self._base = world.body_id(names.ROBOT_ROOT_BODY)
        self.base_body_id = self._base
        self.foot_site_ids = [world.site_id(n) for n in names.FOOT_SITES]
        self.q_lower, self.q_upper = description.joint_lower, description.joint_upper
        self.kp_default, self.kd_default = description.kp, description.kd
        #: The built-in stand damps harder than the configured joint gains (a lateral sway that
        #: rings for seconds at ×1 settles in ≈ 1 s at ×5); stable because MuJoCo integrates
        #: the actuator damping implicitly.
        self.kd_stand = STAND_KD_SCALE * self.kd_default
        # odometry: drift grows with the true walked path length along a fixed random direction
        self.drift_m_per_m = float(odometry_drift_m_per_m)
        ang = float(rng.uniform(0.0, 2 * np.pi))
        self._drift_dir = np.array([np.cos(ang), np.sin(ang), 0.0])
        self.path_length_m = 0.0
        self._last_xy = self.data.qpos[self._rq : self._rq + 2].copy()
        self._odom_T_world = np.eye(4)
        self.yaw_drift_rad_per_m = float(rng.choice([-1.0, 1.0])) * np.radians(odometry_yaw_drift_deg_per_m)
        self._imu_bias = rng.uniform(-1.0, 1.0, 2) * np.radians(sim_cfg.imu_attitude_bias_deg)
        self._terrain_geom = np.array(
            [int(self.model.body_weldid[self.model.geom_bodyid[g]]) == 0 for g in range(self.model.ngeom)]
        )
        self._contact_force = np.zeros(6)
        self._foot_index = np.full(self.model.ngeom, -1, dtype=np.int64)
        self._foot_index[self._foot_geoms] = np.arange(4)
        self.standing = StandingController(self.kin)
        self.mode = Mode.STAND
        self.connected = False
        self._controller: Controller | None = None
        self._last_cmd_s = 0.0
        self._pending_stop: str | None = None
        self.last_sent: JointCommand | None = None
        self.walker = KinematicWalker(self, goal_error=walk_goal_error, rng=rng)
        self._hold_current(ramp=False)

    # ------------------------------------------------------------------ lifecycle
    @_locked
    def connect(self) -> None:
        if not self.connected:
            self._controller = self.world.add_controller(self._tick, self.internal_rate_hz, "sim_robot")
            self.connected = True

    @_locked
    def disconnect(self) -> None:
        if self._controller is not None:
            self._controller.remove()
            self._controller = None
        self.connected = False

    def _require(self) -> None:
        if not self.connected:
            raise NotConnectedError("sim robot is not connected (call connect())")

    # ------------------------------------------------------------------ true state helpers
    @_locked
    def joint_positions(self) -> FloatArray:
        return self.data.qpos[self._qadr].copy()

    @_locked
    def joint_velocities(self) -> FloatArray:
        return self.data.qvel[self._dadr].copy()

    @_locked
    def true_qpos_qvel(self) -> tuple[FloatArray, FloatArray]:
        """True robot qpos (19,) and qvel (18,) in MuJoCo conventions (ground truth)."""
        qpos = np.concatenate([self.data.qpos[self._rq : self._rq + 7], self.joint_positions()])
        qvel = np.concatenate([self.data.qvel[self._rv : self._rv + 6], self.joint_velocities()])
        return qpos, qvel

    @_locked
    def true_body_pose(self) -> FloatArray:
        """4x4 world_T_body (ground truth)."""
        t = np.eye(4)
        t[:3, :3] = self.data.xmat[self._base].reshape(3, 3)
        t[:3, 3] = self.data.xpos[self._base]
        return t

    @_locked
    def odom_T_world(self) -> FloatArray:
        """4x4 transform from the true world to the robot's drifted odometry frame."""
        return self._odom_T_world.copy()

    @_locked
    def foot_contacts(self) -> tuple[bool, bool, bool, bool]:
        """Stance flags as Spot's estimator reports them, legs fl, fr, hl, hr: the foot presses on
        the terrain (ground, stairs) with at least ``sim.foot_contact_min_n``. A foot on or
        against a movable object is not a stance foot and is never reported."""
        load = np.zeros(4)
        m, d = self.model, self.data
        n = d.ncon
        if n:
            geoms = d.contact.geom[:n]
            leg = self._foot_index[geoms]  # (n, 2): leg of a foot geom, else -1
            terrain = self._terrain_geom[geoms]
            foot_on_terrain = np.where(
                (leg[:, 0] >= 0) & terrain[:, 1], leg[:, 0], np.where((leg[:, 1] >= 0) & terrain[:, 0], leg[:, 1], -1)
            )
            for i in np.flatnonzero(foot_on_terrain >= 0):
                mujoco.mj_contactForce(m, d, int(i), self._contact_force)
                load[foot_on_terrain[i]] += self._contact_force[0]
        hit = load >= self.sim_cfg.foot_contact_min_n
        return (bool(hit[0]), bool(hit[1]), bool(hit[2]), bool(hit[3]))

    def knee_torque_limit(self, knee_q: FloatArray) -> FloatArray:
        return self.description.knee_torque_limit(knee_q)

    @_locked
    def torque_limits(self) -> FloatArray:
        """(12,) current torque limits (knee from the table at the current knee angle)."""
        q = np.zeros(NUM_JOINTS)
        q[2::3] = self.data.qpos[self._knee_q]
        return self.description.torque_limit(q)

    # ------------------------------------------------------------------ actuators
    def _apply(
        self, position: FloatArray, velocity: FloatArray, load: FloatArray, kp: FloatArray, kd: FloatArray
    ) -> None:
        """Set the servo law in the actuators (takes effect from the next physics step)."""
        s = self.plant.motor_strength  # the actuator gain: delivered = s × the servo law
        self.model.actuator_biasprm[self._act, 1] = -s * kp
        self.model.actuator_biasprm[self._act, 2] = -s * kd
        self.data.ctrl[self._act] = kp * position + kd * velocity + load
        self._update_knee_limits()

    def _update_knee_limits(self) -> None:
        lim = self.knee_torque_limit(self.data.qpos[self._knee_q])
        self.model.actuator_forcerange[self._knee_act, 0] = -lim
        self.model.actuator_forcerange[self._knee_act, 1] = lim

    def _hold_current(self, ramp: bool = True, home: FloatArray | None = None) -> None:
        """Switch to the standing controller, ramping from the current joints to ``home``."""
        q = self.joint_positions()
        self.standing.ramp_s = 0.5 if ramp else 0.0
        self.standing.start(q if home is None else home, q, self.world.time_s)
        self.mode = Mode.STAND
        self._stand_tick(self.world.time_s)

    def _stand_tick(self, t: float) -> None:
        q, _ = self.true_qpos_qvel()
        target, tau_ff = self.standing.command(q, t)
        zero = np.zeros(NUM_JOINTS)
        self._apply(target, zero, tau_ff, self.kp_default, self.kd_stand)

    # ------------------------------------------------------------------ internal controller
    def _tick(self, t: float) -> None:
        self._update_odometry()
        if self.mode is Mode.JOINT:
            if t - self._last_cmd_s > self.watchdog_s:
                log.warning("joint command watchdog expired after %.3f s: safe stop", t - self._last_cmd_s)
                self._pending_stop = "watchdog"
                self.safe_stop()
            else:
                self._update_knee_limits()
        elif self.mode is Mode.WALK:
            self.walker.tick(t)
            if self.mode is Mode.WALK:
                self._stand_tick(t)
        else:
            self._stand_tick(t)

    def _update_odometry(self) -> None:
        """Odometry error grows with the true walked path: translation along a fixed random
        direction, heading by a fixed random sign (the odom frame turns about the robot)."""
        xy = self.data.qpos[self._rq : self._rq + 2]
        step = float(np.hypot(*(xy - self._last_xy)))
        self._last_xy = xy.copy()
        if step == 0.0:
            return
        self.path_length_m += step
        self._odom_T_world[:3, 3] += self.drift_m_per_m * step * self._drift_dir
        if self.yaw_drift_rad_per_m:
            dyaw = self.yaw_drift_rad_per_m * step
            c, s = np.cos(dyaw), np.sin(dyaw)
            turn = np.eye(4)
            turn[:2, :2] = [[c, -s], [s, c]]
            here = (self._odom_T_world @ np.append(self.data.qpos[self._rq : self._rq + 3], 1.0))[:3]
            turn[:3, 3] = here - turn[:3, :3] @ here
            self._odom_T_world = turn @ self._odom_T_world

    # ------------------------------------------------------------------ hal Robot
    @_locked
    def read_state(self) -> RobotState:
        self._require()
        if self._pending_stop is not None:
            reason, self._pending_stop = self._pending_stop, None
            raise SafetyStopError(f"robot safe-stopped ({reason}); standing", reason=reason)
        enc = self.sim_cfg.encoder_noise_rad
        q = self.joint_positions() + self.rng.normal(0.0, enc, NUM_JOINTS)
        qd = self.joint_velocities() + self.rng.normal(0.0, enc * 333.0, NUM_JOINTS)
        # torque sensing with the nominal motor constant: the servo torque, not the delivered one
        load = self.data.actuator_force[self._act] / self.plant.motor_strength + self.rng.normal(
            0.0, self.sim_cfg.joint_torque_noise_nm, NUM_JOINTS
        )
        body = self._estimated_body()
        return RobotState(self.world.time_s, JointState(q, qd, load), body, self.foot_contacts())

    def _estimated_body(self) -> BodyState:
        """Body state as the robot estimates it: odometry position and heading, roll/pitch from
        the IMU estimate (bias + noise), noisy angular rate and leg-odometry velocity."""
        c = self.sim_cfg
        ow = self._odom_T_world
        pose = ow @ self.true_body_pose()
        tilt_err = self._imu_bias + self.rng.normal(0.0, np.radians(c.imu_attitude_noise_deg), 2)
        q_true = np.zeros(4)
        mujoco.mju_mat2Quat(q_true, np.ascontiguousarray(pose[:3, :3]).ravel())
        quat = tilted_quat(q_true, tilt_err)
        rot9 = np.zeros(9)
        mujoco.mju_quat2Mat(rot9, quat)
        r_est = rot9.reshape(3, 3)
        lin = ow[:3, :3] @ self.data.qvel[self._rv : self._rv + 3] + self.rng.normal(0.0, c.body_velocity_noise_m_s, 3)
        gyro = self.data.qvel[self._rv + 3 : self._rv + 6] + self.rng.normal(0.0, c.gyro_noise_rad_s, 3)
        ang = r_est @ gyro
        return BodyState(pose[:3, 3], quat, lin, ang)

    @_locked
    def clamp_command(self, cmd: JointCommand) -> JointCommand:
        """The command after clamping to joint and torque limits (what would be sent)."""
        tau = self.torque_limits()
        return JointCommand(
            position=np.minimum(np.maximum(cmd.position, self.q_lower), self.q_upper),
            velocity=np.asarray(cmd.velocity),
            load=np.minimum(np.maximum(cmd.load, -tau), tau),
            kp=np.maximum(cmd.kp, 0.0),
            kd=np.maximum(cmd.kd, 0.0),
            stamp_s=self.world.time_s,
        )

    @_locked
    def send_joint_command(self, cmd: JointCommand) -> JointCommand:
        self._require()
        if self.mode is not Mode.JOINT:
            raise CommandRejectedError("not in joint control", "INACTIVE")
        if not cmd.is_finite():
            raise CommandRejectedError("non-finite joint command", "INVALID_REQUEST")
        sent = self.clamp_command(cmd)
        if self.plant.command_latency_s > 0:  # it reaches the actuators later (if still in joint mode)
            self.world.call_at(
                self.world.time_s + self.plant.command_latency_s,
                functools.partial(self._apply_delayed, sent),
                "joint_command_latency",
            )
        else:
            self._apply(sent.position, sent.velocity, sent.load, sent.kp, sent.kd)
        self._last_cmd_s = self.world.time_s
        self.last_sent = sent
        return sent

    def _apply_delayed(self, cmd: JointCommand, _t: float = 0.0) -> None:
        if self.mode is Mode.JOINT:
            self._apply(cmd.position, cmd.velocity, cmd.load, cmd.kp, cmd.kd)

    @_locked
    def enter_joint_control(self) -> None:
        self._require()
        if self.mode is Mode.WALK:
            raise CommandRejectedError("cannot enter joint control while walking", "BUSY")
        self.mode = Mode.JOINT
        self._last_cmd_s = self.world.time_s  # the current stand command stays until the first one

    @_locked
    def exit_joint_control(self) -> None:
        if self.mode is Mode.JOINT:
            self._hold_current(ramp=True, home=self.walker.home_from_feet())

    @_locked
    def stand(self) -> None:
        """Built-in stand: ramp (0.5 s) to a four-leg stance over the feet, PD + feed-forward."""
        self._require()
        if self.mode is Mode.WALK:
            self.walker.cancel("stand requested")
        self._hold_current(ramp=True, home=self.walker.home_from_feet())

    @_locked
    def start_walk(self, goal: WalkGoal) -> None:
        self._require()
        if self.mode is Mode.JOINT:
            raise CommandRejectedError("cannot walk in joint control; exit it first", "BUSY")
        self.mode = Mode.WALK
        self.walker.start(goal, self.world.time_s)

    @_locked
    def walk_status(self) -> WalkStatus:
        return self.walker.status()

    @_locked
    def safe_stop(self) -> None:
        if self.mode is Mode.WALK:
            self.walker.cancel("safe stop")
        self._hold_current(ramp=True, home=self.walker.home_from_feet())

    # ------------------------------------------------------------------ used by the walker
    def base_height(self) -> float:
        """True height of the base (the walker's terrain rays start above it)."""
        return float(self.data.qpos[self._rq + 2])

    def set_stance(self, centre: FloatArray, quat: FloatArray, joints: FloatArray) -> None:
        """Place the robot kinematically: base pose and joints, at rest (the walker's move)."""
        self.data.qpos[self._rq : self._rq + 3] = centre
        self.data.qpos[self._rq + 3 : self._rq + 7] = quat
        self.data.qpos[self._qadr] = joints
        self.data.qvel[self._rv : self._rv + 6] = 0.0
        self.data.qvel[self._dadr] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def home_joints(self) -> FloatArray:
        """The standing pose the built-in stand holds now."""
        return self.standing.home.copy()

    @_locked
    def set_home(self, home: FloatArray) -> None:
        """Standing pose the built-in stand returns to (set by the walker after each move)."""
        self.standing.start(home, home, self.world.time_s)

    @_locked
    def finish_walk(self, status: WalkStatus) -> None:
        if status.state in (WalkState.DONE, WalkState.FAILED):
            self.mode = Mode.STAND
