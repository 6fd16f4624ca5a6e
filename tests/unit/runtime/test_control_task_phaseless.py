"""The control task's contract with a policy that reports no phases (a learned one): the foot
target is the lifted rest point until the policy is taken as ready, then moves from there toward
the request no faster than the model-based reference; the contact estimator watches the leg only
once its foot is taken as off the ground."""

from __future__ import annotations

import numpy as np

from hal.fake import open_fake_backend
from hal.types import JointCommand
from pedipush.config import load_config
from pedipush.control.contact import ResidualContactEstimator
from pedipush.control.learned import LIFT_HEIGHT_M, LIFTED_AFTER_S, READY_AFTER_S
from pedipush.control.observation import Observation, ObservationBuilder
from pedipush.control.pedipulator import JointLimits
from pedipush.control.rigid_body import RigidBodyModel
from pedipush.planning.executor_ports import ControlMode, ControlRequest
from pedipush.runtime.control_task import ControlTask


class _Holding:
    """A phase-less policy that holds the measured joints and records the targets it was given."""

    def __init__(self) -> None:
        self.targets: list[np.ndarray | None] = []

    def reset(self) -> None:
        pass

    def act(self, observation: Observation) -> JointCommand:
        t = observation.foot_target_odom
        self.targets.append(None if t is None else np.array(t))
        q = observation.state.joints.position
        z = np.zeros(12)
        return JointCommand(q, z, z, np.full(12, 60.0), np.full(12, 1.5), observation.state.stamp_s)


def test_phaseless_policy_gets_the_lift_point_then_a_rate_limited_request_and_is_watched_after_lift_off() -> None:
    cfg = load_config()
    backend = open_fake_backend()
    rigid = RigidBodyModel()
    est = ResidualContactEstimator(cfg.control.contact, rigid, JointLimits(cfg.robot))
    watched: list[str | None] = []
    set_leg = est.set_leg
    est.set_leg = lambda leg: (watched.append(leg), set_leg(leg))[1]  # type: ignore[method-assign]
    goal = np.array([1.0, -0.3, 0.25])
    req = ControlRequest(mode=ControlMode.TRIPOD, leg="fr", foot_target=goal)
    policy = _Holding()
    task = ControlTask(backend.robot, policy, est, ObservationBuilder(cfg.control.height_scan), rigid,
                       request=lambda: req)  # fmt: skip
    try:
        st = backend.robot.read_state()
        q = rigid.config(st.body.position, st.body.quaternion, st.joints.position)
        lift_point = rigid.foot_positions(q)[1] + np.array([0.0, 0.0, LIFT_HEIGHT_M])
        t0 = backend.clock.now_s()
        stamps, ready = [], []
        while backend.clock.now_s() - t0 < READY_AFTER_S + 3.0:
            backend.clock.sleep_until(backend.clock.now_s() + 0.02)
            task.tick(backend.clock.now_s())
            stamps.append(backend.clock.now_s() - t0)
            ready.append(task.feedback.get().tripod_ready)  # type: ignore[union-attr]
    finally:
        backend.close()
    stamps_a = np.array(stamps)
    early = stamps_a < READY_AFTER_S - 0.03
    late = stamps_a > READY_AFTER_S + 0.03
    np.testing.assert_allclose(
        np.array([policy.targets[i] for i in np.flatnonzero(early)]), lift_point[None].repeat(early.sum(), 0), atol=0.01
    )
    moving = np.array([policy.targets[i] for i in np.flatnonzero(late)])
    steps = np.linalg.norm(np.diff(moving, axis=0), axis=1)
    assert steps.max() <= 0.4 * 0.02 + 1e-6  # the model-based reference's speed, per 50 Hz tick
    assert np.all(np.diff(np.linalg.norm(moving - goal, axis=1)) <= 1e-9)  # straight toward the request
    np.testing.assert_allclose(moving[-1], goal)  # and on it once caught up
    assert not any(np.array(ready)[early]) and all(np.array(ready)[late])
    lifted_at = [s for s, leg in zip(stamps, watched[-len(stamps) :], strict=True) if leg == "fr"]
    assert watched[0] is None and min(lifted_at) >= LIFTED_AFTER_S - 0.03
