"""The control task's contract with a policy that reports no phases (a learned one): it stands
on four legs for a moment after entering joint control, its foot target is the lifted rest point
until the policy is taken as ready, then moves from there toward
the request no faster than the model-based reference; the contact estimator watches the leg only
once the robot reports its foot off the ground."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from hal.fake import open_fake_backend
from hal.types import JointCommand, RobotState
from pedipush.config import load_config
from pedipush.control.contact import ResidualContactEstimator
from pedipush.control.learned import (
    LIFT_HEIGHT_M,
    LIFT_START_S,
    LIFT_TIME_S,
    READY_AFTER_S,
    STAND_FIRST_S,
    lift_cue,
)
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


def _run(goal_of: Callable[[np.ndarray], np.ndarray], seconds: float,
         off_ground: Callable[[float], bool] = lambda t: t >= LIFT_START_S + 0.2) -> dict[str, Any]:  # fmt: skip
    """A tripod request for fr whose target is ``goal_of(rest foot)``, ticked at 50 Hz; the
    robot reports fr off the ground when ``off_ground(time since the tripod request)``."""
    cfg = load_config()
    backend = open_fake_backend()
    read_state = backend.robot.read_state
    t_req: list[float] = []

    def reading() -> RobotState:
        st = read_state()
        if t_req and off_ground(backend.clock.now_s() - t_req[0]):
            return dataclasses.replace(st, foot_contacts=(True, False, True, True))
        return st

    backend.robot.read_state = reading  # type: ignore[method-assign]
    rigid = RigidBodyModel()
    est = ResidualContactEstimator(cfg.control.contact, rigid, JointLimits(cfg.robot))
    watched: list[str | None] = []
    set_leg = est.set_leg
    est.set_leg = lambda leg: (watched.append(leg), set_leg(leg))[1]  # type: ignore[method-assign]
    policy = _Holding()
    try:
        st = backend.robot.read_state()
        q = rigid.config(st.body.position, st.body.quaternion, st.joints.position)
        rest = rigid.foot_positions(q)[1]
        req = ControlRequest(mode=ControlMode.TRIPOD, leg="fr", foot_target=goal_of(rest))
        task = ControlTask(backend.robot, policy, est, ObservationBuilder(cfg.control.height_scan), rigid,
                           request=lambda: req)  # fmt: skip
        t0 = backend.clock.now_s()
        t_req.append(t0 + STAND_FIRST_S)
        stamps, ready = [], []
        while backend.clock.now_s() - t0 < seconds:
            backend.clock.sleep_until(backend.clock.now_s() + 0.02)
            task.tick(backend.clock.now_s())
            stamps.append(backend.clock.now_s() - t0)
            ready.append(task.feedback.get().tripod_ready)  # type: ignore[union-attr]
    finally:
        backend.close()
    first = np.array([t is None for t in policy.targets])  # on four legs after entering joint control
    assert first[: int(STAND_FIRST_S / 0.02) - 1].all() and first.sum() <= int(STAND_FIRST_S / 0.02) + 1
    assert not any(np.array(ready)[first]) and not any(np.array(watched[-len(stamps) :])[first])
    keep = ~first
    targets = np.array([t for t, k in zip(policy.targets, keep, strict=True) if k])
    return {"stamps": np.array(stamps)[keep] - STAND_FIRST_S, "targets": targets, "ready": np.array(ready)[keep],
            "watched": list(np.array(watched[-len(stamps):], dtype=object)[keep]),
            "rest": rest, "lift_point": rest + np.array([0.0, 0.0, LIFT_HEIGHT_M]),
            "goal": req.foot_target}  # fmt: skip


def test_phaseless_policy_gets_the_lift_cue_then_a_rate_limited_request_and_is_watched_after_lift_off() -> None:
    r = _run(lambda _rest: np.array([1.0, -0.3, 0.25]), STAND_FIRST_S + READY_AFTER_S + 3.0)
    early = r["stamps"] < READY_AFTER_S - 0.03
    late = r["stamps"] > READY_AFTER_S + 0.03
    # the rest foot while the expert would shift and unload, then up along its lift, then held
    cue = np.array([lift_cue(r["rest"], t) for t in r["stamps"][early]])
    np.testing.assert_allclose(r["targets"][early], cue, atol=0.01)
    before_lift = r["stamps"][early] < LIFT_START_S - 0.03
    np.testing.assert_allclose(r["targets"][early][before_lift], np.tile(r["rest"], (before_lift.sum(), 1)), atol=0.01)
    np.testing.assert_allclose(r["targets"][early][-1], r["lift_point"], atol=0.01)
    moving = r["targets"][late]
    steps = np.linalg.norm(np.diff(moving, axis=0), axis=1)
    assert steps.max() <= 0.4 * 0.02 + 1e-6  # the model-based reference's speed, per 50 Hz tick
    assert np.all(np.diff(np.linalg.norm(moving - r["goal"], axis=1)) <= 1e-9)  # straight toward the request
    np.testing.assert_allclose(moving[-1], r["goal"])  # and on it once caught up
    assert not r["ready"][early].any() and r["ready"][late].all()
    lifted_at = [s for s, leg in zip(r["stamps"], r["watched"], strict=True) if leg == "fr"]
    assert r["watched"][0] is None and min(lifted_at) == pytest.approx(LIFT_START_S + 0.2, abs=0.03)


def test_phaseless_leg_is_watched_from_the_robots_lift_off_flag_and_kept() -> None:
    """The estimator starts on the leg when the robot reports its foot off the ground (not
    before the lift cue starts: a flag flickering during the shift is ignored), and a foot that
    brushes a tread later does not restart it."""
    flicker = lambda t: 0.3 <= t < 0.4 or 1.5 <= t < 1.6  # noqa: E731
    r = _run(lambda _rest: np.array([1.0, -0.3, 0.25]), STAND_FIRST_S + 2.5, flicker)
    watched = np.array([leg == "fr" for leg in r["watched"]])
    assert not watched[r["stamps"] < 1.5 - 0.03].any()
    assert watched[r["stamps"] > 1.5 + 0.03].all()  # the flag came back at 1.6 s: still watched


def test_phaseless_policy_is_not_sent_back_to_the_ground_by_a_path_starting_at_the_rest_foot() -> None:
    """The planner's approach starts at the resting foot (its lift-off segment): the lifted
    foot's reference stays at the lift point instead of touching down again."""
    r = _run(lambda rest: rest + np.array([0.01, 0.0, 0.0]), STAND_FIRST_S + READY_AFTER_S + 0.6)
    lifted = r["stamps"] >= LIFT_START_S + LIFT_TIME_S
    np.testing.assert_allclose(r["targets"][lifted], np.tile(r["lift_point"], (lifted.sum(), 1)), atol=0.01)
