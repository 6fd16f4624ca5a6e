"""Vectorised MuJoCo pedipulation training physics: randomised Spot on flat ground or stairs."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from hal.types import LEG_NAMES, NUM_JOINTS, BodyState, FloatArray, JointState, RobotState
from pedipush.config import RobotConfig, SimConfig
from sim_backend import names
from sim_backend.kinematics import PlantKinematics
from sim_backend.locomotion import IK_REACH_TOL_M, level_foot_spot, stance_on_feet
from sim_backend.sensing import tilted_quat
from sim_backend.spot_model import (
    DESCRIPTION,
    STANDING_JOINTS,
    actuator_ids,
    joint_dof_adr,
    joint_qpos_adr,
    root_adr,
    spot_spec,
    standing_qpos,
)

log = logging.getLogger(__name__)

#: Ground / tread friction of the training world (the feet's own friction is randomised).
WORLD_FRICTION = (0.8, 0.005, 0.0001)
STAIR_WIDTH_M = 2.0


def robot_spec() -> mujoco.MjSpec:
    """The robot description the sim plant uses (one call: the MJCF's location lives there)."""
    return spot_spec()


@dataclass(frozen=True)
class TrainingEnvSettings:
    """Episode randomisation of the training physics (ranges are (low, high), uniform).

    Defaults follow shared/REFERENCE.md (Isaac Lab Spot practice): friction 0.6–1.0, added base
    mass −1…+3 kg, link masses ×0.9–1.1, motor strength ×0.9–1.1; foot forces ±50 N held
    2–4 s on the manipulating foot instead of simulated object contact. Joint damping, Coulomb
    friction and the joint-command latency are drawn from the sim plant's ranges (the shipped
    scenes' ``randomize.robot``), and the body state carries the plant's IMU and odometry noise.
    """

    num_envs: int = 8
    timestep_s: float = 0.002
    control_dt_s: float = 0.02
    stairs_fraction: float = 0.6  # episodes with a staircase in front (else flat ground)
    stair_rise_m: tuple[float, float] = (0.12, 0.20)
    stair_run_m: tuple[float, float] = (0.26, 0.34)
    stair_steps: int = 3
    stair_distance_m: tuple[float, float] = (0.50, 0.68)  # body centre → first riser
    #: of the stair episodes, this share starts standing on the staircase (as the loop's robot
    #: does between pushes: feet on different treads, body pitched), the front feet this far
    #: past the first riser; the others start on the ground in front of it
    on_stairs_fraction: float = 0.0
    on_stairs_front_m: tuple[float, float] = (-0.05, 0.4)  # tread 1 (or 2): the loop pushes from there
    start_yaw_rad: tuple[float, float] = (-0.08, 0.08)
    foot_friction: tuple[float, float] = (0.6, 1.0)
    base_mass_add_kg: tuple[float, float] = (-1.0, 3.0)
    link_mass_scale: tuple[float, float] = (0.9, 1.1)
    motor_strength: tuple[float, float] = (0.9, 1.1)
    joint_damping: tuple[float, float] = (0.0, 0.3)  # N·m·s/rad added per joint
    joint_friction_nm: tuple[float, float] = (0.0, 0.5)  # Coulomb, per joint
    command_latency_s: tuple[float, float] = (0.005, 0.02)  # a command reaches the actuators this late
    foot_force_max_n: float = 50.0  # per axis, on the disturbed (manipulating) foot
    foot_force_hold_s: tuple[float, float] = (2.0, 4.0)
    foot_force_zero_prob: float = 0.3  # a drawn force is zero this often (quiet spells)
    #: a force acting when the command clears goes on this long (at most to its hold's end): an
    #: object still touching the foot as the leg withdraws, a disturbance during the put-down
    foot_force_release_s: tuple[float, float] = (0.0, 0.3)
    max_tilt_deg: float = 30.0  # termination: the body's tilt from its start attitude
    encoder_noise_rad: float = 1e-4  # as SimConfig (the plant's sensor model)
    joint_torque_noise_nm: float = 0.2
    imu_attitude_noise_deg: float = 0.05
    imu_attitude_bias_deg: float = 0.2  # ± roll/pitch, drawn per episode
    gyro_noise_rad_s: float = 0.005
    body_velocity_noise_m_s: float = 0.01

    @classmethod
    def from_sim(cls, sim: SimConfig, **kw: object) -> TrainingEnvSettings:
        """Settings with the sim plant's timestep and sensor noise."""
        base: dict[str, object] = {
            k: getattr(sim, k)
            for k in ("timestep_s", "encoder_noise_rad", "joint_torque_noise_nm", "imu_attitude_noise_deg",
                      "imu_attitude_bias_deg", "gyro_noise_rad_s", "body_velocity_noise_m_s")
        }  # fmt: skip
        base.update(kw)
        return cls(**base)  # type: ignore[arg-type]


@dataclass(frozen=True)
class TrainingTerrain:
    """Flat ground, optionally a straight staircase climbing +x from ``x0_m`` (world frame)."""

    stairs: bool
    x0_m: float = 0.0
    rise_m: float = 0.0
    run_m: float = 0.3
    steps: int = 0
    width_m: float = STAIR_WIDTH_M

    def heights(self, xy: FloatArray) -> FloatArray:
        """Terrain z at (N, 2) world xy."""
        z = np.zeros(len(xy))
        if not self.stairs:
            return z
        k = np.clip(np.floor((xy[:, 0] - self.x0_m) / self.run_m) + 1, 0, self.steps)
        inside = np.abs(xy[:, 1]) <= self.width_m / 2
        return np.where(inside, k * self.rise_m, z)


@dataclass(frozen=True)
class StepResult:
    """After one control period: per-env termination and what caused it."""

    terminated: np.ndarray  # (N,) bool
    trunk_contact: np.ndarray  # (N,) bool
    tilt_deg: FloatArray  # (N,)
    torque: FloatArray  # (N, 12) actuator torques at the end of the period


@dataclass
class _Episode:
    model: mujoco.MjModel
    data: mujoco.MjData
    terrain: TrainingTerrain
    force: FloatArray = field(default_factory=lambda: np.zeros(3))
    force_until_s: float = 0.0
    disturbed_leg: int | None = None
    releasing: bool = False  # the command cleared; the last force acts until force_until_s
    latency_steps: int = 0  # physics steps the previous command still acts after a new one
    imu_bias: FloatArray = field(default_factory=lambda: np.zeros(2))
    command: tuple[FloatArray, ...] | None = None  # the last one applied
    up0: FloatArray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))  # body z axis at the start


class PedipulationTrainingEnv:
    """``num_envs`` independent MuJoCo worlds stepped at the control rate (a tight loop of MjData).

    Each ``reset(i)`` builds a new randomised world (terrain + physical parameters) from the
    robot description; commands follow the Spot servo law of the plant
    (τ = kp (q* − q) + kd (q̇* − q̇) + τ_ff inside the actuators, knee torque from the table).
    """

    def __init__(self, settings: TrainingEnvSettings, robot: RobotConfig, seed: int = 0) -> None:
        self.s = settings
        self.robot = robot
        self.rng = np.random.default_rng(seed)
        self.num_envs = settings.num_envs
        self.decimation = max(1, round(settings.control_dt_s / settings.timestep_s))
        self.control_dt_s = self.decimation * settings.timestep_s
        table = np.asarray(robot.knee_torque_table, dtype=np.float64)
        self._knee_q, self._knee_tau = table[:, 0], table[:, 1]
        self.episodes: list[_Episode] = [self._build() for _ in range(self.num_envs)]
        m = self.episodes[0].model
        self._act = actuator_ids(m)
        self._qadr = joint_qpos_adr(m)
        self._dadr = joint_dof_adr(m)
        self._rq, self._rv = root_adr(m)
        self._base = m.body(names.ROBOT_ROOT_BODY).id
        self._lleg = np.array([m.body(b).id for b in names.LOWER_LEG_BODIES])
        self._foot_site = np.array([m.site(s).id for s in names.FOOT_SITES])
        self._foot_geom = np.array([m.geom(g).id for g in names.FOOT_GEOMS])
        self._kin = PlantKinematics(spec=robot_spec())  # nominal: stances on the stairs
        self._nominal_feet = self._kin.foot_positions_body(STANDING_JOINTS)
        for i in range(self.num_envs):
            self._start(i)

    # ------------------------------------------------------------------ world building
    def _u(self, lo_hi: tuple[float, float]) -> float:
        return float(self.rng.uniform(*lo_hi))

    def _build(self) -> _Episode:
        s = self.s
        spec = robot_spec()
        spec.option.timestep = s.timestep_s
        spec.worldbody.add_geom(name=names.GROUND_GEOM, type=mujoco.mjtGeom.mjGEOM_PLANE,
                                size=[20.0, 20.0, 0.1], friction=WORLD_FRICTION)  # fmt: skip
        stairs = bool(self.rng.uniform() < s.stairs_fraction)
        terrain = TrainingTerrain(stairs=False)
        if stairs:
            terrain = TrainingTerrain(True, self._u(s.stair_distance_m), self._u(s.stair_rise_m),
                                      self._u(s.stair_run_m), s.stair_steps)  # fmt: skip
            for k in range(1, terrain.steps + 1):
                x0 = terrain.x0_m + (k - 1) * terrain.run_m
                x1 = terrain.x0_m + terrain.steps * terrain.run_m + 1.0
                h = k * terrain.rise_m
                spec.worldbody.add_geom(name=f"{names.STAIR_PREFIX}tread_{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
                                        size=[(x1 - x0) / 2, terrain.width_m / 2, h / 2],
                                        pos=[(x0 + x1) / 2, 0.0, h / 2], friction=WORLD_FRICTION)  # fmt: skip
        model = spec.compile()
        fr = self._u(s.foot_friction)
        for g in names.FOOT_GEOMS:
            model.geom_friction[model.geom(g).id, 0] = fr
        scale = self._u(s.link_mass_scale)
        for b in (*names.HIP_BODIES, *names.UPPER_LEG_BODIES, *names.LOWER_LEG_BODIES):
            bid = model.body(b).id
            model.body_mass[bid] *= scale
            model.body_inertia[bid] *= scale
        base = model.body(names.ROBOT_ROOT_BODY).id
        ratio = (model.body_mass[base] + self._u(s.base_mass_add_kg)) / model.body_mass[base]
        model.body_mass[base] *= ratio
        model.body_inertia[base] *= ratio
        model.actuator_gear[:, 0] *= self._u(s.motor_strength)
        dof = joint_dof_adr(model)
        model.dof_damping[dof] += self.rng.uniform(*s.joint_damping, NUM_JOINTS)
        model.dof_frictionloss[dof] = self.rng.uniform(*s.joint_friction_nm, NUM_JOINTS)
        latency = min(round(self._u(s.command_latency_s) / s.timestep_s), self.decimation - 1)
        bias = self.rng.uniform(-1.0, 1.0, 2) * math.radians(s.imu_attitude_bias_deg)
        return _Episode(model, mujoco.MjData(model), terrain, latency_steps=latency, imu_bias=bias)

    def _start(self, i: int) -> None:
        ep = self.episodes[i]
        m, d = ep.model, ep.data
        mujoco.mj_resetData(m, d)
        yaw = self._u(self.s.start_yaw_rad)
        q = standing_qpos(0.0, 0.0, yaw, 0.0)
        # (no draw at share 0: the episode stream of runs from before the option stays the same)
        if ep.terrain.stairs and self.s.on_stairs_fraction > 0 and self.rng.uniform() < self.s.on_stairs_fraction:
            on_stairs = self._stance_on_stairs(ep.terrain, yaw)
            if on_stairs is not None:
                q = on_stairs
        d.qpos[self._rq : self._rq + 7] = q[:7]
        d.qpos[self._qadr] = q[7:]
        kp = np.array(self.robot.kp.per_joint())
        kd = np.array(self.robot.kd.per_joint())
        self._apply(ep, q[7:], np.zeros(NUM_JOINTS), np.zeros(NUM_JOINTS), kp, kd)
        ep.command = None
        mujoco.mj_forward(m, d)
        ep.up0 = d.xmat[self._base].reshape(3, 3)[:, 2].copy()
        ep.force[:] = 0.0
        ep.force_until_s = 0.0
        ep.disturbed_leg = None
        ep.releasing = False

    def _stance_on_stairs(self, terrain: TrainingTerrain, yaw: float) -> FloatArray | None:
        """Robot qpos (19,) standing on the staircase (the sim walker's stance rule: feet off the
        tread edges, body pitched with the treads), front feet a random distance past the first
        riser; None when a leg cannot reach (the episode then starts in front of the stairs)."""
        front_x = float(self._nominal_feet[:2, 0].mean())
        x = terrain.x0_m + self._u(self.s.on_stairs_front_m) - front_x
        c, s = math.cos(yaw), math.sin(yaw)

        def height(px: float, py: float, spot: bool) -> float:
            return float(terrain.heights(np.array([[px, py]]))[0])

        feet = np.array(
            [level_foot_spot(height, x + c * p[0] - s * p[1], s * p[0] + c * p[1], c, s) for p in self._nominal_feet]
        )
        centre, quat, joints, err = stance_on_feet(
            self._kin,
            (x, 0.0),
            yaw,
            feet,
            self._nominal_feet,
            STANDING_JOINTS,
            DESCRIPTION.joint_lower,
            DESCRIPTION.joint_upper,
        )
        if float(err.max()) > IK_REACH_TOL_M:
            log.debug("no stance on the stairs at x %.2f (IK error %.3f m)", x, float(err.max()))
            return None
        return np.concatenate([centre, quat, joints])

    def reset(self, i: int) -> None:
        """New randomised world for env ``i``: the robot stands facing +x, at the origin or (a share
        of the stair episodes, ``on_stairs_fraction``) on the staircase."""
        self.episodes[i] = self._build()
        self._start(i)

    # ------------------------------------------------------------------ stepping
    def _apply(self, ep: _Episode, position: FloatArray, velocity: FloatArray, load: FloatArray,
               kp: FloatArray, kd: FloatArray) -> None:  # fmt: skip
        m, d = ep.model, ep.data
        ep.command = (position, velocity, load, kp, kd)
        m.actuator_biasprm[self._act, 1] = -kp
        m.actuator_biasprm[self._act, 2] = -kd
        d.ctrl[self._act] = kp * position + kd * velocity + load
        knee = self._act[2::3]
        lim = np.interp(d.qpos[self._qadr[2::3]], self._knee_q, self._knee_tau)
        m.actuator_forcerange[knee, 0] = -lim
        m.actuator_forcerange[knee, 1] = lim

    def set_disturbed_leg(self, i: int, leg: str | None) -> None:
        """The foot that receives the random external forces (None: no disturbance; a force
        acting then goes on for ``foot_force_release_s``, at most to its hold's end)."""
        ep = self.episodes[i]
        if leg is not None:
            ep.disturbed_leg, ep.releasing = LEG_NAMES.index(leg), False
        elif ep.disturbed_leg is not None and not ep.releasing:
            ep.releasing = bool(ep.force.any())
            if ep.releasing:
                ep.force_until_s = min(ep.force_until_s, ep.data.time + self._u(self.s.foot_force_release_s))
            else:
                ep.disturbed_leg = None

    def _disturb(self, ep: _Episode) -> None:
        d = ep.data
        d.xfrc_applied[:] = 0.0
        if ep.releasing and d.time >= ep.force_until_s:
            ep.disturbed_leg, ep.releasing = None, False
            ep.force[:] = 0.0
        if ep.disturbed_leg is None:
            return
        if d.time >= ep.force_until_s:
            ep.force_until_s = d.time + self._u(self.s.foot_force_hold_s)
            zero = self.rng.uniform() < self.s.foot_force_zero_prob
            f = self.s.foot_force_max_n
            ep.force = np.zeros(3) if zero else self.rng.uniform(-f, f, 3)
        bid = self._lleg[ep.disturbed_leg]
        foot = d.site_xpos[self._foot_site[ep.disturbed_leg]]
        d.xfrc_applied[bid, :3] = ep.force
        d.xfrc_applied[bid, 3:] = np.cross(foot - d.xipos[bid], ep.force)

    def step(self, position: FloatArray, velocity: FloatArray, load: FloatArray,
             kp: FloatArray, kd: FloatArray) -> StepResult:  # fmt: skip
        """Apply (N, 12) joint commands (Spot order; kp, kd (12,) or (N, 12)) for one control period."""
        n = self.num_envs
        kp_n = np.broadcast_to(kp, (n, NUM_JOINTS))
        kd_n = np.broadcast_to(kd, (n, NUM_JOINTS))
        term = np.zeros(n, dtype=bool)
        trunk = np.zeros(n, dtype=bool)
        tilt = np.zeros(n)
        torque = np.zeros((n, NUM_JOINTS))
        for i, ep in enumerate(self.episodes):
            self._disturb(ep)
            late = ep.latency_steps if ep.command is not None else 0
            if late:  # the previous command acts until the new one arrives
                self._apply(ep, *ep.command)  # type: ignore[misc]
                mujoco.mj_step(ep.model, ep.data, nstep=late)
            self._apply(ep, position[i], velocity[i], load[i], kp_n[i], kd_n[i])
            mujoco.mj_step(ep.model, ep.data, nstep=self.decimation - late)
            trunk[i] = self._trunk_contact(ep)
            # from the start attitude: a stance pitched on the stairs is not a fall (level starts:
            # the tilt from vertical)
            up = ep.data.xmat[self._base].reshape(3, 3)[:, 2]
            tilt[i] = math.degrees(math.acos(float(np.clip(up @ ep.up0, -1.0, 1.0))))
            torque[i] = ep.data.actuator_force[self._act]
        bad = ~np.isfinite(torque).all(axis=1)
        term = trunk | (tilt > self.s.max_tilt_deg) | bad
        return StepResult(term, trunk, tilt, torque)

    def _trunk_contact(self, ep: _Episode) -> bool:
        d, m = ep.data, ep.model
        if d.ncon == 0:
            return False
        b1 = m.geom_bodyid[d.contact.geom1[: d.ncon]]
        b2 = m.geom_bodyid[d.contact.geom2[: d.ncon]]
        return bool(np.any(b1 == self._base) or np.any(b2 == self._base))

    # ------------------------------------------------------------------ what the robot reports
    def state(self, i: int) -> RobotState:
        """What a real Spot gives: noisy encoders and loads, odometry pose (no drift) with the IMU's
        roll/pitch error, noisy twist."""
        ep = self.episodes[i]
        d, s = ep.data, self.s
        enc = s.encoder_noise_rad
        q = d.qpos[self._qadr] + self.rng.normal(0.0, enc, NUM_JOINTS)
        qd = d.qvel[self._dadr] + self.rng.normal(0.0, enc * 333.0, NUM_JOINTS)
        load = d.actuator_force[self._act] + self.rng.normal(0.0, s.joint_torque_noise_nm, NUM_JOINTS)
        tilt_err = ep.imu_bias + self.rng.normal(0.0, math.radians(s.imu_attitude_noise_deg), 2)
        quat = tilted_quat(d.qpos[self._rq + 3 : self._rq + 7], tilt_err)
        rot9 = np.zeros(9)
        mujoco.mju_quat2Mat(rot9, quat)
        lin = d.qvel[self._rv : self._rv + 3] + self.rng.normal(0.0, s.body_velocity_noise_m_s, 3)
        gyro = d.qvel[self._rv + 3 : self._rv + 6] + self.rng.normal(0.0, s.gyro_noise_rad_s, 3)
        body = BodyState(d.qpos[self._rq : self._rq + 3].copy(), quat, lin, rot9.reshape(3, 3) @ gyro)
        return RobotState(float(d.time), JointState(q, qd, load), body, self._foot_contacts(ep))

    def _foot_contacts(self, ep: _Episode) -> tuple[bool, bool, bool, bool]:
        d = ep.data
        if d.ncon == 0:
            return (False, False, False, False)
        pairs = d.contact.geom[: d.ncon].ravel()
        hit = (pairs[:, None] == self._foot_geom[None, :]).any(axis=0)
        return (bool(hit[0]), bool(hit[1]), bool(hit[2]), bool(hit[3]))

    def foot_positions(self, i: int) -> FloatArray:
        """(4, 3) true foot sphere centres (world), legs fl, fr, hl, hr (rewards only)."""
        return self.episodes[i].data.site_xpos[self._foot_site].copy()

    def terrain(self, i: int) -> TrainingTerrain:
        return self.episodes[i].terrain

    def time_s(self, i: int) -> float:
        return float(self.episodes[i].data.time)
