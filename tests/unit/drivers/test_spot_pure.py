"""Pure pieces of the Spot driver: walk done-test, state conversion, pose history, credentials."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from bosdyn.api import basic_command_pb2, robot_command_pb2, robot_state_pb2

from drivers.spot.locomotion import walk_status_from_feedback
from drivers.spot.session import CredentialsError, SafetyFlags, _Redactor, credentials_from_env
from drivers.spot.state import PoseHistory, state_from_stream
from hal.errors import SafetyStopError
from hal.types import WalkState, yaw_to_quat

FB = basic_command_pb2.SE2TrajectoryCommand.Feedback


def _feedback(status, body, goal, processing=True):
    r = robot_command_pb2.RobotCommandFeedbackResponse()
    mob = r.feedback.synchronized_feedback.mobility_command_feedback
    mob.status = (
        basic_command_pb2.RobotCommandFeedbackStatus.STATUS_PROCESSING
        if processing
        else basic_command_pb2.RobotCommandFeedbackStatus.STATUS_COMMAND_OVERRIDDEN
    )
    se = mob.se2_trajectory_feedback
    se.status, se.body_movement_status, se.final_goal_status = status, body, goal
    return r


@pytest.mark.parametrize(
    ("status", "body", "goal", "timed_out", "expect", "reason"),
    [
        (FB.STATUS_STOPPED, FB.BODY_STATUS_SETTLED, FB.FINAL_GOAL_STATUS_ACHIEVABLE, False, WalkState.DONE, ""),
        (FB.STATUS_STOPPED, FB.BODY_STATUS_MOVING, FB.FINAL_GOAL_STATUS_ACHIEVABLE, False, WalkState.RUNNING, ""),
        (FB.STATUS_STOPPED, FB.BODY_STATUS_SETTLED, FB.FINAL_GOAL_STATUS_IN_PROGRESS, False, WalkState.FAILED, "short"),
        (
            FB.STATUS_GOING_TO_GOAL,
            FB.BODY_STATUS_MOVING,
            FB.FINAL_GOAL_STATUS_BLOCKED,
            False,
            WalkState.FAILED,
            "BLOCKED",
        ),
        (
            FB.STATUS_GOING_TO_GOAL,
            FB.BODY_STATUS_MOVING,
            FB.FINAL_GOAL_STATUS_IN_PROGRESS,
            True,
            WalkState.FAILED,
            "timed out",
        ),
        (FB.STATUS_STOPPING, FB.BODY_STATUS_SETTLED, FB.FINAL_GOAL_STATUS_ACHIEVABLE, False, WalkState.RUNNING, ""),
    ],
)
def test_walk_done_needs_stopped_settled_achievable(status, body, goal, timed_out, expect, reason) -> None:
    st = walk_status_from_feedback(_feedback(status, body, goal), timed_out)
    assert st.state == expect and reason in st.reason


def test_overridden_walk_fails() -> None:
    st = walk_status_from_feedback(
        _feedback(FB.STATUS_GOING_TO_GOAL, FB.BODY_STATUS_MOVING, FB.FINAL_GOAL_STATUS_IN_PROGRESS, processing=False),
        False,
    )
    assert st.state == WalkState.FAILED and "OVERRIDDEN" in st.reason


def test_state_from_stream_order_units_and_time() -> None:
    msg = robot_state_pb2.RobotStateStreamResponse()
    msg.joint_states.position.extend(np.arange(19) * 0.1)  # with an arm: 12 legs first
    msg.joint_states.velocity.extend(np.arange(19) * -0.1)
    msg.joint_states.load.extend(np.arange(19) * 1.0)
    msg.joint_states.acquisition_timestamp.seconds = 1000
    msg.joint_states.acquisition_timestamp.nanos = 500_000_000
    p = msg.kinematic_state.odom_tform_body
    p.position.x, p.position.y, p.position.z = 1.0, 2.0, 0.45
    q = yaw_to_quat(0.5)
    p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z = q
    msg.kinematic_state.velocity_of_body_in_odom.linear.x = 0.3
    made, lost = robot_state_pb2.FootState.CONTACT_MADE, robot_state_pb2.FootState.CONTACT_LOST
    msg.contact_states.extend([made, lost, made, made])
    st = state_from_stream(msg, lambda robot_s: robot_s - 990.0)
    assert st.stamp_s == pytest.approx(10.5)
    np.testing.assert_allclose(st.joints.position, np.arange(12) * 0.1)
    np.testing.assert_allclose(st.joints.load, np.arange(12))
    np.testing.assert_allclose(st.body.position, [1.0, 2.0, 0.45])
    assert st.body.linear_velocity[0] == pytest.approx(0.3)
    assert st.foot_contacts == (True, False, True, True)
    msg.joint_states.ClearField("position")
    with pytest.raises(ValueError, match="joints"):
        state_from_stream(msg, lambda s: s)


def test_pose_history_interpolates_and_refuses_outside() -> None:
    h = PoseHistory()
    for i, yaw in enumerate([0.0, 0.2, 0.4]):
        m = np.eye(4)
        c, s = np.cos(yaw), np.sin(yaw)
        m[:2, :2] = [[c, -s], [s, c]]
        m[0, 3] = i * 1.0
        h.add(float(i), m)
    mid = h.at(1.5)
    assert mid[0, 3] == pytest.approx(1.5)
    assert np.arctan2(mid[1, 0], mid[0, 0]) == pytest.approx(0.3)
    assert h.at(5.0) is None and h.at(-1.0) is None
    assert h.at(2.02)[0, 3] == pytest.approx(2.0)


def test_credentials_only_from_env(monkeypatch) -> None:
    monkeypatch.delenv("BOSDYN_CLIENT_USERNAME", raising=False)
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "x")
    with pytest.raises(CredentialsError, match="BOSDYN_CLIENT_USERNAME"):
        credentials_from_env()
    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", "u")
    assert credentials_from_env() == ("u", "x")


def test_redactor_scrubs_formatted_records() -> None:
    rec = logging.LogRecord("x", logging.DEBUG, __file__, 1, "request %s", ("password: 'hunter2'",), None)
    _Redactor("hunter2").filter(rec)
    assert "hunter2" not in rec.getMessage() and "***" in rec.getMessage()


def test_safety_flags_trip_once() -> None:
    f = SafetyFlags()
    f.raise_if_tripped()
    assert f.trip("estop", "E-Stop engaged")
    assert not f.trip("stream", "later")
    with pytest.raises(SafetyStopError, match="E-Stop") as e:
        f.raise_if_tripped()
    assert e.value.reason == "estop"


def test_joint_layout_from_the_robots_names() -> None:
    from drivers.spot.joints import HAL_JOINT_NAMES, joint_layout
    from hal.errors import BackendError

    legs = joint_layout(HAL_JOINT_NAMES)
    assert legs.n == 12 and list(legs.hal_index) == list(range(12)) and len(legs.extra_index) == 0
    arm = ("arm0.sh0", "arm0.sh1", "arm0.el0", "arm0.el1", "arm0.wr0", "arm0.wr1", "arm0.f1x")
    full = joint_layout(HAL_JOINT_NAMES + arm)
    assert full.n == 19 and list(full.extra_index) == list(range(12, 19))
    assert full.extra_kp[0] == 1020.0 and full.extra_kd[-1] == 0.32
    shuffled = joint_layout(arm + HAL_JOINT_NAMES)  # order as the robot reports it, whatever it is
    assert list(shuffled.hal_index) == list(range(7, 19))
    with pytest.raises(BackendError, match="13 joints"):
        joint_layout((*HAL_JOINT_NAMES, "arm0.sh0"))
    with pytest.raises(BackendError, match="do not match"):
        joint_layout((*HAL_JOINT_NAMES[:-1], "hr.knee"))


def test_state_from_an_arm_robots_stream_and_the_vision_frame() -> None:
    from drivers.spot.joints import HAL_JOINT_NAMES, joint_layout
    from hal.types import BodyState, JointState, RobotState
    from sim_backend.fake_spot.wire import ARM_JOINT_NAMES, odom_T_vision, stream_response

    q = np.linspace(-1.0, 1.0, 12)
    body = BodyState(np.array([1.0, 2.0, 0.5]), yaw_to_quat(0.3), np.array([0.2, 0.0, 0.0]), np.zeros(3))
    st = RobotState(stamp_s=0.0, joints=JointState(q, np.zeros(12), np.zeros(12)), body=body)
    msg = stream_response(st, 100.0, 7, 99.9, arm=True)
    assert len(msg.joint_states.position) == 19
    layout = joint_layout(HAL_JOINT_NAMES + ARM_JOINT_NAMES)
    out = state_from_stream(msg, lambda t: t, layout.hal_index)
    np.testing.assert_allclose(out.joints.position, q)
    v = msg.kinematic_state.vision_tform_body
    expect = np.linalg.inv(odom_T_vision()) @ body.matrix()
    np.testing.assert_allclose([v.position.x, v.position.y, v.position.z], expect[:3, 3], atol=1e-9)
    assert not np.allclose(expect[:3, 3], body.position)  # vision is not at the body pose


def test_a_lease_dropped_from_the_wallet_names_the_new_holder() -> None:
    """The SDK's wallet drops a lease another call found taken; the keep-alive then cannot retain
    it and asks the robot who holds the body now (real wallet and protos, a stand-in client)."""
    from bosdyn.api import lease_pb2
    from bosdyn.client.exceptions import ServiceUnavailableError
    from bosdyn.client.lease import Lease, LeaseWallet

    from drivers.spot.lease import LeaseRetainer

    class _Client:
        def __init__(self, listing_fails: bool) -> None:
            self.lease_wallet = LeaseWallet()
            ours = lease_pb2.Lease(resource="body", epoch="e", sequence=[1])
            self.lease_wallet.add(Lease(ours))
            # a command was refused (what the SDK's processors report): the wallet drops the lease
            self.lease_wallet.on_lease_use_result(lease_pb2.LeaseUseResult(
                status=lease_pb2.LeaseUseResult.STATUS_OLDER, attempted_lease=ours,
                latest_known_lease=lease_pb2.Lease(resource="body", epoch="e", sequence=[2])))  # fmt: skip
            self.listing_fails = listing_fails

        def retain_lease(self, lease, timeout=None):  # type: ignore[no-untyped-def]
            raise AssertionError("no lease to retain")

        def list_leases(self, timeout=None):  # type: ignore[no-untyped-def]
            if self.listing_fails:
                raise ServiceUnavailableError(None, "down")
            row = lease_pb2.LeaseResource(resource="body")
            row.lease_owner.client_name = "tablet-7"
            return [lease_pb2.LeaseResource(resource="arm"), row]

    for fails, expect in ((False, "lease revoked (LeaseNotOwnedByWallet, now held by tablet-7)"),
                          (True, "lease revoked (LeaseNotOwnedByWallet)")):  # fmt: skip
        lost: list[str] = []
        r = LeaseRetainer(_Client(fails), lost.append, interval_s=0.01)
        r.start()
        r._thread.join(timeout=2.0)
        assert lost == [expect]
