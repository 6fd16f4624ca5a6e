"""The control task: state → contact estimator → policy → joint command (or the robot's own walk)."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hal.errors import CommandRejectedError, StaleDataError
from hal.protocols import Robot
from hal.types import LEG_NAMES, RobotState, WalkState, WalkStatus, quat_yaw, tilt_deg
from pedipush.control.contact import ResidualContactEstimator
from pedipush.control.learned import LIFT_START_S, LIFT_TIME_S, READY_AFTER_S, STAND_FIRST_S, STANDING_AFTER_S, lift_cue
from pedipush.control.model_based import rate_limit
from pedipush.control.observation import ObservationBuilder
from pedipush.control.pedipulator import Pedipulator
from pedipush.control.rigid_body import RigidBodyModel
from pedipush.planning.executor_ports import ControlFeedback, ControlMode, ControlRequest
from pedipush.runtime.scheduler import Mailbox
from pedipush.world.geometry import SE2, FloatArray

log = logging.getLogger(__name__)

#: a body tilt beyond this is a fall
FALL_TILT_DEG = 40.0
#: a phase-less policy's foot target below its lift point within this of the rest foot is the
#: path's lift-off / touch-down (see ControlTask._foot_target)
REST_RADIUS_M = 0.04
#: singular values below this share of the largest are ignored when the foot force is solved
#: from the leg's joint torques (a stretched leg cannot sense force along itself)
FORCE_RCOND = 0.05


@dataclass(frozen=True)
class TripodEstimate:
    """What the robot knows of itself in a tripod stance (odom, nominal model)."""

    foot: FloatArray  # the manipulating foot
    #: only while in contact (what the push governor needs; kept out of the other ticks)
    stance_feet: FloatArray | None = None  # (3, 3) the three stance feet
    com: FloatArray | None = None  # whole-body centre of mass
    force: FloatArray | None = None  # the force the foot applies (N)


class ControlTask:
    """Owns every command to the robot.

    In STAND and TRIPOD it runs the pedipulation policy in joint control; in WALK it leaves
    joint control once and hands the robot to its own locomotion (``start_walk``), reporting
    the walk's status back; in STOP (the executor aborted the run) it commands the robot's safe
    stop once and nothing after it (``stopped``). Feedback goes to ``feedback`` (a latest-value
    mailbox).
    """

    def __init__(
        self,
        robot: Robot,
        policy: Pedipulator,
        estimator: ResidualContactEstimator,
        builder: ObservationBuilder,
        rigid: RigidBodyModel,
        request: Callable[[], ControlRequest],
        policy_every: int = 1,
        on_state: Callable[[RobotState], None] | None = None,
        foot_speed_m_s: float = 0.4,
    ) -> None:
        """``foot_speed_m_s``: a policy without phases gets a foot reference that starts at the
        lifted rest point and moves toward the request at most this fast (what the model-based
        controller does with its own reference: control.model_based.max_foot_speed_m_s)."""
        self.robot, self.policy, self.estimator = robot, policy, estimator
        self.builder, self.rigid = builder, rigid
        self.request = request
        self.on_state = on_state
        self.feedback: Mailbox[ControlFeedback] = Mailbox()
        self.latest_state: Mailbox[RobotState] = Mailbox()
        self.in_joint_control = False
        self.stopped = False  # a STOP request was served: the robot was safe-stopped
        self.stale_ticks = 0
        self.commands_sent = 0
        self._walk_id = 0
        self._walk_status = WalkStatus(WalkState.IDLE)
        self._mode: ControlMode | None = None
        self._mode_t0 = 0.0
        self.foot_speed_m_s = foot_speed_m_s
        self._foot_ref: FloatArray | None = None  # a phase-less policy's foot target
        self._foot_ref_t = 0.0
        self._rest = np.zeros(3)  # where that foot stood at the tripod request
        self._lift_point = np.zeros(3)  # above it: the end of the lift cue
        self._phaseless = not hasattr(policy, "phase")  # e.g. a learned policy
        self._lifted_s: float | None = None  # when a phase-less policy's foot was seen lifted
        self._leg: str | None = None
        self.policy_every = max(1, int(policy_every))
        self._tick = 0
        self._req = ControlRequest()
        self._contact = False
        self._tau_ext = np.zeros(3)  # the estimator's external torque on the lifted leg's joints
        self._estimated_s = -np.inf  # stamp of the last state fed to the estimator
        self.repeated_states = 0  # ticks that found no new state sample (estimator not fed)
        self.falls = 0  # times the body tilt went past FALL_TILT_DEG
        self._fallen = False

    def tick(self, now_s: float) -> None:
        """One state-stream tick: the contact estimator every tick, the policy every
        ``policy_every`` ticks (e.g. 250 Hz estimator, 50 Hz policy)."""
        try:
            state = self.robot.read_state()
        except StaleDataError as e:
            self.stale_ticks += 1
            log.warning("control: stale robot state, tick skipped (%s)", e)
            return
        self.latest_state.put(state)
        if self.on_state is not None:
            self.on_state(state)
        policy_tick = self._tick % self.policy_every == 0
        self._tick += 1
        if policy_tick:
            self._req = self.request()
        req = self._req
        if req.mode is ControlMode.STOP:
            if not self.stopped:
                log.warning("control: the executor aborted the run; commanding a safe stop")
                self.stopped = True
                self.in_joint_control = False
                self.robot.safe_stop()
            return
        if req.mode is not self._mode or req.leg != self._leg:
            self._mode, self._leg, self._mode_t0 = req.mode, req.leg, now_s
            self._foot_ref = None
            self._lifted_s = None
        if req.mode is ControlMode.WALK:
            if policy_tick:
                self._walk(req)
                self._publish(state, now_s, in_contact=False, tripod=None, ready=False, standing=True)
            return
        if not self.in_joint_control:
            self.robot.enter_joint_control()
            self.policy.reset()
            self.estimator.reset()
            self.in_joint_control = True
            policy_tick = True
            if self._phaseless:  # as its training episodes: on four legs first
                self._mode_t0 = now_s + STAND_FIRST_S
        leg = req.leg if req.mode is ControlMode.TRIPOD and now_s >= self._mode_t0 else None
        lifted = self._lifted_leg(state, leg, now_s)
        self.estimator.set_leg(lifted)
        if state.stamp_s > self._estimated_s:  # a stream sample may be read twice (robot jitter)
            est = self.estimator.update(state)
            self._contact = est.in_contact and lifted is not None
            self._tau_ext = est.residual_nm
            self._estimated_s = state.stamp_s
        else:
            self.repeated_states += 1
        if not policy_tick:
            return
        obs = self.builder.build(state, self._foot_target(state, req, leg, now_s), leg)
        try:
            self.robot.send_joint_command(self.policy.act(obs))
        except CommandRejectedError as e:
            if e.status != "INACTIVE":
                raise
            # the robot left joint control under us (a safe stop from another thread, e.g. the
            # executor aborting the run): it stands; joint control is re-entered on the next tick
            log.warning("control: robot no longer in joint control (%s); re-entering", e)
            self.in_joint_control = False
            return
        self.commands_sent += 1
        tripod = self._tripod_estimate(state, leg) if leg is not None else None
        phase = getattr(getattr(self.policy, "phase", None), "value", None)
        held = now_s - self._mode_t0
        ready = phase == "swing" if phase is not None else held >= READY_AFTER_S
        standing = phase == "stand" if phase is not None else held >= STANDING_AFTER_S
        self._publish(
            state,
            now_s,
            self._contact,
            tripod,
            ready and req.mode is ControlMode.TRIPOD,
            standing and req.mode is ControlMode.STAND,
        )

    def _lifted_leg(self, state: RobotState, leg: str | None, now_s: float) -> str | None:
        """The leg the contact estimator watches: the one really off the ground (before lift-off
        the foot's ground reaction would read as contact, and the estimator's mismatch fit would
        learn it). A policy with phases says which; for one without, the requested leg from the
        first state after its lift cue starts (LIFT_START_S) in which the robot reports that
        foot off the ground (a robot without contact flags: once the cue has risen), kept until
        the request changes (a foot brushing a tread does not restart the estimator)."""
        if not self._phaseless:
            return getattr(self.policy, "swing_leg", None) if leg is not None else None
        if leg is None:
            return None
        held = now_s - self._mode_t0
        if self._lifted_s is None and held >= LIFT_START_S:
            contacts = state.foot_contacts  # None: a robot that does not say; the cue's end then
            off = held >= LIFT_START_S + LIFT_TIME_S if contacts is None else not contacts[LEG_NAMES.index(leg)]
            if off:
                self._lifted_s = now_s
        return leg if self._lifted_s is not None else None

    def _foot_target(self, state: RobotState, req: ControlRequest, leg: str | None, now_s: float) -> FloatArray | None:
        """The request's foot target. A policy without phases gets the lift cue until it is
        taken as ready (``lift_cue``: the rest foot, then up to the lift point, as its training
        episodes), then a reference moving from the lift point toward the request at
        ``foot_speed_m_s``. The path's lift-off and touch-down segments (below the lift point,
        above the rest foot) are the policy's own lift and put-down, as for the model-based
        controller: the reference stays at the lift point."""
        if leg is None:
            return None
        if not self._phaseless:
            return req.foot_target
        held = now_s - self._mode_t0
        if self._foot_ref is None:
            q = self.rigid.config(state.body.position, state.body.quaternion, state.joints.position)
            self._rest = np.asarray(self.rigid.foot_positions(q)[("fl", "fr").index(leg)])
            self._lift_point = lift_cue(self._rest, np.inf)
            self._foot_ref = self._lift_point.copy()  # replaced by the cue while it runs
        if held < READY_AFTER_S:
            self._foot_ref = lift_cue(self._rest, held)
        elif req.foot_target is not None:
            lift = self._lift_point
            goal = np.asarray(req.foot_target, dtype=np.float64)
            if goal[2] < lift[2] and np.linalg.norm(goal[:2] - lift[:2]) < REST_RADIUS_M:
                goal = lift
            step = self.foot_speed_m_s * (now_s - self._foot_ref_t)
            self._foot_ref = rate_limit(self._foot_ref, goal, step)
        self._foot_ref_t = now_s
        return self._foot_ref

    def _tripod_estimate(self, state: RobotState, leg: str) -> TripodEstimate:
        """The manipulating foot from the measured joints and the robot's own body pose on the
        nominal model; while in contact also the stance feet, the CoM and the foot's push force
        f = −J⁻ᵀ τ_ext (τ_ext = Jᵀ f_ext: the estimator's external torque on the leg)."""
        li = ("fl", "fr").index(leg)
        q = self.rigid.config(state.body.position, state.body.quaternion, state.joints.position)
        feet = self.rigid.foot_positions(q)
        if not self._contact:
            return TripodEstimate(feet[li])
        jac = self.rigid.foot_jacobians(q)[li][:, 6 + 3 * li : 9 + 3 * li]
        f_ext, *_ = np.linalg.lstsq(jac.T, self._tau_ext, rcond=FORCE_RCOND)
        return TripodEstimate(feet[li], np.delete(feet, li, axis=0), self.rigid.com(q), -f_ext)

    def _walk(self, req: ControlRequest) -> None:
        if req.walk_id != self._walk_id and req.walk_goal is not None:
            if self.in_joint_control:
                self.robot.exit_joint_control()
                self.in_joint_control = False
            self.robot.start_walk(req.walk_goal)
            self._walk_id = req.walk_id
            self._walk_status = WalkStatus(WalkState.RUNNING, "started")
        if self._walk_status.state is WalkState.RUNNING:
            self._walk_status = self.robot.walk_status()

    def _publish(
        self,
        state: RobotState,
        now_s: float,
        in_contact: bool,
        tripod: TripodEstimate | None,
        ready: bool,
        standing: bool,
    ) -> None:
        tilt = tilt_deg(state.body.quaternion)
        fell = tilt > FALL_TILT_DEG
        if fell and not self._fallen:
            self.falls += 1
        self._fallen = fell
        pose = SE2(float(state.body.position[0]), float(state.body.position[1]), quat_yaw(state.body.quaternion))
        self.feedback.put(
            ControlFeedback(
                stamp_s=now_s,
                in_contact=in_contact,
                foot_position=None if tripod is None else tripod.foot,
                foot_force=None if tripod is None else tripod.force,
                stance_feet=None if tripod is None else tripod.stance_feet,
                com=None if tripod is None else tripod.com,
                tilt_deg=tilt,
                tripod_ready=ready,
                standing=standing,
                fell=fell,
                body_pose=pose,
                walk_id=self._walk_id,
                walk_status=self._walk_status,
            )
        )
