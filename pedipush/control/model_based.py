"""ModelBasedPedipulator: tripod whole-body control (CoM shift, DLS IK, force QP) — no training."""

from __future__ import annotations

import enum
import logging
import math

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from hal.types import NUM_JOINTS, FloatArray, JointCommand, quat_to_matrix, quat_yaw, yaw_to_quat
from pedipush.config import RobotConfig
from pedipush.control.observation import Observation
from pedipush.control.pedipulator import JointLimits
from pedipush.control.rigid_body import RigidBodyModel
from pedipush.control.settings import ModelBasedSettings
from pedipush.control.tripod import com_target, stance_force_qp, support_margin

log = logging.getLogger(__name__)

GRAVITY = 9.81
_LEGS = {"fl": 0, "fr": 1}


class Phase(enum.Enum):
    STAND = "stand"
    SHIFT = "shift"  # body moves the CoM into the tripod's support triangle
    UNLOAD = "unload"  # lifting foot's load ramped off
    LIFT = "lift"
    SWING = "swing"  # foot tracks the commanded target
    RETURN = "return"  # foot back above its rest point
    LOWER = "lower"
    LOAD = "load"  # foot's load ramped back on
    UNSHIFT = "unshift"  # CoM back to the four-leg home


#: phases in which the manipulating foot is off the ground (the contact estimator's window)
LIFTED_PHASES = frozenset({Phase.LIFT, Phase.SWING, Phase.RETURN, Phase.LOWER})


def smoothstep(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def rate_limit(cur: FloatArray, goal: FloatArray, max_step: float) -> FloatArray:
    """``cur`` moved toward ``goal`` by at most ``max_step`` (m)."""
    d = goal - cur
    n = float(np.linalg.norm(d))
    return goal.copy() if n <= max_step else cur + d * (max_step / n)


class ModelBasedPedipulator:
    """Stand ↔ tripod ↔ stand with either front leg; the foot tracks ``foot_target_odom``."""

    def __init__(self, settings: ModelBasedSettings, robot: RobotConfig, rigid: RigidBodyModel) -> None:
        self.s = settings
        self.rigid = rigid
        self.limits = JointLimits(robot)
        self.mass = rigid.total_mass
        m = rigid.model
        #: hip (hx joint) origins in the body frame, legs fl, fr, hl, hr
        self.hips_b = np.array(
            [m.jointPlacements[m.getJointId(f"{leg}_hx")].translation for leg in ("fl", "fr", "hl", "hr")]
        )
        self.reset()

    # ------------------------------------------------------------------ public state
    def reset(self) -> None:
        self.phase = Phase.STAND
        self.leg: str | None = None
        self._init = False
        self._t_phase = 0.0
        self._t_prev: float | None = None
        self.swing_ref: FloatArray | None = None
        self.load = np.ones(4)
        self._q_star = self.limits.standing.copy()
        self._q_cmd: FloatArray | None = None  # rate-limited position command
        self._return_wp: list[FloatArray] = []
        self.aborted = False  # tilt guard tripped: back to four legs until the request clears
        self._yaw_off = 0.0
        self._shift = 0.0  # 0 = home CoM, 1 = tripod CoM
        self.com_margin_m = float("nan")
        self.last_forces = np.zeros((4, 3))

    @property
    def swing_leg(self) -> str | None:
        """The leg whose foot is off the ground, else None: feed this (not the requested leg)
        to the contact estimator, or the ground reaction before lift-off reads as contact."""
        return self.leg if self.phase in LIFTED_PHASES else None

    def act(self, observation: Observation) -> JointCommand:
        st = observation.state
        t = st.stamp_s
        b = st.body
        q = self.rigid.config(b.position, b.quaternion, st.joints.position)
        self._jac = self.rigid.foot_jacobians(q)  # also updates the frame placements
        feet = np.array([self.rigid.data.oMf[f].translation for f in self.rigid.foot_frames])
        if not self._init:
            self._initialise(q, feet, b.quaternion, t)
        dt = 0.02 if self._t_prev is None else max(t - self._t_prev, 1e-4)
        self._t_prev = t
        request = observation.manipulating_leg
        if (
            not self.aborted
            and self.phase is not Phase.STAND
            and self._tilt_change_deg(b.quaternion) > self.s.abort_tilt_deg
        ):
            log.warning(
                "body tilted %.1f° from its stance attitude (> %.1f°): aborting the push, back to four legs",
                self._tilt_change_deg(b.quaternion),
                self.s.abort_tilt_deg,
            )
            self.aborted = True
        if self.aborted:
            request = None  # stays until reset() or the next stand
        self._advance(t, dt, request, observation.foot_target_odom, feet)
        if self.aborted and self.phase is Phase.STAND and observation.manipulating_leg is None:
            self.aborted = False
        return self._command(q, observation, feet, t, dt)

    # ------------------------------------------------------------------ references
    def _initialise(self, q: FloatArray, feet: FloatArray, quat: FloatArray, t: float) -> None:
        self.rest = feet.copy()
        self.yaw0 = quat_yaw(quat)
        # the stance's own roll/pitch (e.g. pitched on stairs) is the attitude to hold, not level
        r0 = quat_to_matrix(quat)
        self._tilt0 = quat_to_matrix(yaw_to_quat(-self.yaw0)) @ r0
        self._z0_axis = r0[:, 2].copy()
        self.z0 = float(q[2])
        com = self.rigid.com(q)
        self.com_home = com[:2].copy()
        self._home_off = com[:2] - feet[:, :2].mean(axis=0)
        self.com_tripod = self.com_home.copy()
        mass_matrix = np.asarray(pin.crba(self.rigid.model, self.rigid.data, q))
        self._inertia_b = mass_matrix[3:6, 3:6].copy()  # locked-body inertia about the base (body frame)
        self._init = True
        self._t_phase = t

    def _tilt_change_deg(self, quat: FloatArray) -> float:
        """Angle between the body's z axis now and in the stance the policy started from."""
        z = quat_to_matrix(quat)[:, 2]
        return float(np.degrees(np.arccos(np.clip(float(z @ self._z0_axis), -1.0, 1.0))))

    def _enter(self, phase: Phase, t: float) -> None:
        log.debug("pedipulator %s → %s (leg %s) at %.3f s", self.phase.value, phase.value, self.leg, t)
        self.phase, self._t_phase = phase, t

    def _advance(self, t: float, dt: float, request: str | None, target: FloatArray | None, feet: FloatArray) -> None:
        s = self.s
        el = t - self._t_phase
        if self.phase is Phase.STAND:
            if request is not None:
                if request not in _LEGS:
                    raise ValueError(f"only front legs push, got {request!r}")
                self.leg = request
                i = _LEGS[request]
                stance = [k for k in range(4) if k != i]
                self.rest = feet.copy()
                self.com_home = feet[:, :2].mean(axis=0) + self._home_off
                self.com_tripod = com_target(self.com_home, self.rest[stance, :2], s.com_margin_m)
                self._enter(Phase.SHIFT, t)
            return
        i = _LEGS[self.leg] if self.leg else 0
        lift = np.array([0.0, 0.0, s.lift_height_m])
        wants = request == self.leg
        if self.phase is Phase.SHIFT:
            self._shift = smoothstep(el / s.shift_time_s)
            if not wants:
                self._enter(Phase.UNSHIFT, t - (1 - self._shift) * s.shift_time_s)
            elif el >= s.shift_time_s:
                self._enter(Phase.UNLOAD, t)
        elif self.phase is Phase.UNLOAD:
            self.load[i] = 1.0 - smoothstep(el / s.load_ramp_s)
            if el >= s.load_ramp_s:
                self.load[i] = 0.0
                self.swing_ref = self.rest[i].copy()
                self._enter(Phase.LIFT, t)
        elif self.phase is Phase.LIFT:
            self.swing_ref = self.rest[i] + lift * smoothstep(el / s.lift_time_s)
            if el >= s.lift_time_s:
                self._enter(Phase.SWING, t)
        elif self.phase is Phase.SWING:
            assert self.swing_ref is not None
            if not wants:
                self._return_path(i)
                self._enter(Phase.RETURN, t)
            elif target is not None:
                self.swing_ref = rate_limit(self.swing_ref, np.asarray(target), s.max_foot_speed_m_s * dt)
        elif self.phase is Phase.RETURN:
            assert self.swing_ref is not None
            goal = self._return_wp[0]
            self.swing_ref = rate_limit(self.swing_ref, goal, s.max_foot_speed_m_s * dt)
            if np.linalg.norm(self.swing_ref - goal) < 1e-6 and len(self._return_wp) > 1:
                self._return_wp.pop(0)
            elif np.linalg.norm(self.swing_ref - goal) < 1e-6 and abs(self._yaw_off) < 0.01:
                self._enter(Phase.LOWER, t)
        elif self.phase is Phase.LOWER:
            press = np.array([0.0, 0.0, -0.005])
            self.swing_ref = (
                self.rest[i] + lift * (1 - smoothstep(el / s.lift_time_s)) + press * min(el / s.lift_time_s, 1.0)
            )
            if el >= s.lift_time_s:
                self.rest[i] = feet[i].copy()
                self.rest[i, 2] = min(self.rest[i, 2], self.swing_ref[2] + 0.005)
                self.swing_ref = None
                self._enter(Phase.LOAD, t)
        elif self.phase is Phase.LOAD:
            self.load[i] = smoothstep(el / s.load_ramp_s)
            if el >= s.load_ramp_s:
                self.load[i] = 1.0
                self.com_home = self.rest[:, :2].mean(axis=0) + self._home_off
                self._enter(Phase.UNSHIFT, t)
        elif self.phase is Phase.UNSHIFT:
            self._shift = 1.0 - smoothstep(el / s.shift_time_s)
            if el >= s.shift_time_s:
                self._shift = 0.0
                self.leg = None
                self._enter(Phase.STAND, t)
        self._update_yaw(dt, i)

    def _return_path(self, i: int) -> None:
        """Up, back at a safe height above the rest point, then down to the lift point.

        A straight line from a tread back to the rest point grazes the riser edge; a foot
        pushed onto that edge by a disturbance trips the tripod."""
        assert self.swing_ref is not None
        lift = self.rest[i] + np.array([0.0, 0.0, self.s.lift_height_m])
        z_safe = max(float(self.swing_ref[2]), float(lift[2])) + self.s.return_clearance_m
        up = np.array([self.swing_ref[0], self.swing_ref[1], z_safe])
        back = np.array([lift[0], lift[1], z_safe])
        self._return_wp = [up, back, lift]

    def _update_yaw(self, dt: float, i: int) -> None:
        goal = 0.0
        if self.phase is Phase.SWING and self.swing_ref is not None:
            c, s_ = math.cos(self.yaw0), math.sin(self.yaw0)
            d = self.swing_ref[:2] - self.rest[i, :2]
            lateral = -s_ * d[0] + c * d[1]
            goal = float(np.clip(self.s.body_yaw_gain * lateral, -self.s.max_body_yaw_rad, self.s.max_body_yaw_rad))
        step = 0.4 * dt
        self._yaw_off += float(np.clip(goal - self._yaw_off, -step, step))

    # ------------------------------------------------------------------ command
    def _stance_legs(self) -> list[int]:
        if self.leg is None or self.phase in (Phase.SHIFT, Phase.UNSHIFT, Phase.STAND):
            return [0, 1, 2, 3]
        i = _LEGS[self.leg]
        if self.phase in (Phase.UNLOAD, Phase.LOAD):
            return [0, 1, 2, 3]
        return [k for k in range(4) if k != i]

    def _command(self, q: FloatArray, obs: Observation, feet: FloatArray, t: float, dt: float) -> JointCommand:
        s = self.s
        st = obs.state
        model, data = self.rigid.model, self.rigid.data
        r_meas = st.body.rotation()
        p_meas = st.body.position
        com = self.rigid.com(q)
        com_xy = (1 - self._shift) * self.com_home + self._shift * self.com_tripod
        yaw_des = self.yaw0 + self._yaw_off
        r_des = quat_to_matrix(yaw_to_quat(yaw_des)) @ self._tilt0
        off_b = r_meas.T @ (com - p_meas)
        p_des = np.array([*(com_xy - (r_des @ off_b)[:2]), self.z0])
        stance = self._stance_legs()
        swing = None if self.leg is None or self.swing_ref is None else _LEGS[self.leg]
        targets = np.empty((4, 3))
        for k in range(4):
            if k == swing:
                assert self.swing_ref is not None
                targets[k] = self._reachable(k, r_meas.T @ (self.swing_ref - p_meas))  # measured pose
            else:
                lifted = self.rest[k] + np.array([0.0, 0.0, 0.006 * (1.0 - self.load[k])])
                targets[k] = r_des.T @ (lifted - p_des)
        self._q_star = self._ik(targets, self._q_star)
        q_ik = self.limits.clamp_position(self._q_star)
        if self._q_cmd is None:
            self._q_cmd = np.array(st.joints.position, dtype=np.float64)
        step = s.max_joint_speed_rad_s * dt  # no joint whips through an IK branch change
        self._q_cmd = self._q_cmd + np.clip(q_ik - self._q_cmd, -step, step)
        q_star = self._q_cmd
        # stance forces closing the loop on CoM and attitude
        v_lin = np.asarray(st.body.linear_velocity)
        omega = np.asarray(st.body.angular_velocity)
        c_des = np.array([*com_xy, self.z0 + (com - p_meas)[2]])
        acc = s.com_kp * (c_des - com) - s.com_kd * v_lin
        inertia_w = r_meas @ self._inertia_b @ r_meas.T
        err = pin.log3(r_des @ r_meas.T)
        torque = inertia_w @ (s.attitude_kp * err - s.attitude_kd * omega)
        wrench = np.concatenate([self.mass * (acc + np.array([0.0, 0.0, GRAVITY])), torque])
        load = np.array([self.load[k] if k in stance else 0.0 for k in range(4)])
        forces = stance_force_qp(
            feet, com, wrench, load, s.friction, s.min_normal_force_n, max_normal_n=self.mass * GRAVITY
        )
        self.last_forces = forces
        self.com_margin_m = (
            support_margin(com[:2], feet[[k for k in range(4) if load[k] > 0.5], :2])
            if int((load > 0.5).sum()) >= 3
            else float("nan")
        )
        jac = self._jac
        tau = np.asarray(pin.computeGeneralizedGravity(model, data, q))[6:].copy()
        for k in range(4):
            if np.any(forces[k]):
                tau -= jac[k][:, 6:].T @ forces[k]
        tau = self.limits.clamp_torque(tau, st.joints.position)
        kp = np.full(NUM_JOINTS, s.kp_stance)
        kd = np.full(NUM_JOINTS, s.kd_stance)
        qd_star = np.zeros(NUM_JOINTS)
        if swing is not None:
            sl = slice(3 * swing, 3 * swing + 3)
            kp[sl], kd[sl] = s.kp_swing, s.kd_swing
        return JointCommand(position=q_star, velocity=qd_star, load=tau, kp=kp, kd=kd, stamp_s=t)

    def _reachable(self, leg: int, target_b: FloatArray) -> FloatArray:
        """Clamp a body-frame foot target to a shell around the hip the leg can reach."""
        d = target_b - self.hips_b[leg]
        n = float(np.linalg.norm(d))
        lo, hi = self.s.min_reach_m, self.s.max_reach_m
        if n < 1e-9 or lo <= n <= hi:
            return target_b
        return np.asarray(self.hips_b[leg] + d * (min(max(n, lo), hi) / n))

    def _ik(self, targets_body: FloatArray, joints0: FloatArray) -> FloatArray:
        """Damped least squares on all four legs at once (body-frame foot targets)."""
        model, data = self.rigid.model, self.rigid.data
        joints = np.array(joints0, dtype=np.float64)
        damp = self.s.ik_damping**2 * np.eye(3)
        qb = self.rigid.fixed_base(joints)
        for _ in range(self.s.ik_iterations):
            qb[7:] = joints
            pin.computeJointJacobians(model, data, qb)
            pin.updateFramePlacements(model, data)
            err = np.empty((4, 3))
            jl = np.empty((4, 3, 3))
            for k, f in enumerate(self.rigid.foot_frames):
                err[k] = targets_body[k] - data.oMf[f].translation
                jl[k] = pin.getFrameJacobian(model, data, f, pin.LOCAL_WORLD_ALIGNED)[:3, 6 + 3 * k : 9 + 3 * k]
            if float(np.abs(err).max()) < 1e-5:
                break
            jjt = jl @ jl.transpose(0, 2, 1) + damp
            step = np.einsum("kji,kj->ki", jl, np.linalg.solve(jjt, err[:, :, None])[:, :, 0])
            joints += np.clip(step, -0.3, 0.3).ravel()
            np.clip(joints, self.limits.lower - 0.05, self.limits.upper + 0.05, out=joints)
        return joints

    def foot_position(self, joints: npt.ArrayLike, body_pose: FloatArray, leg: str) -> FloatArray:
        """Odom position of ``leg``'s foot for measured joints and a 4x4 odom_T_body."""
        fb = self.rigid.foot_positions_body(joints)[("fl", "fr", "hl", "hr").index(leg)]
        return np.asarray(body_pose[:3, :3] @ fb + body_pose[:3, 3])
