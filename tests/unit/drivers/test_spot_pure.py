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
    mob.status = (basic_command_pb2.RobotCommandFeedbackStatus.STATUS_PROCESSING if processing
                  else basic_command_pb2.RobotCommandFeedbackStatus.STATUS_COMMAND_OVERRIDDEN)
    se = mob.se2_trajectory_feedback
    se.status, se.body_movement_status, se.final_goal_status = status, body, goal
    return r


@pytest.mark.parametrize(("status", "body", "goal", "timed_out", "expect", "reason"), [
    (FB.STATUS_STOPPED, FB.BODY_STATUS_SETTLED, FB.FINAL_GOAL_STATUS_ACHIEVABLE, False, WalkState.DONE, ""),
    (FB.STATUS_STOPPED, FB.BODY_STATUS_MOVING, FB.FINAL_GOAL_STATUS_ACHIEVABLE, False, WalkState.RUNNING, ""),
    (FB.STATUS_STOPPED, FB.BODY_STATUS_SETTLED, FB.FINAL_GOAL_STATUS_IN_PROGRESS, False, WalkState.FAILED,
     "short"),
    (FB.STATUS_GOING_TO_GOAL, FB.BODY_STATUS_MOVING, FB.FINAL_GOAL_STATUS_BLOCKED, False, WalkState.FAILED,
     "BLOCKED"),
    (FB.STATUS_GOING_TO_GOAL, FB.BODY_STATUS_MOVING, FB.FINAL_GOAL_STATUS_IN_PROGRESS, True,
     WalkState.FAILED, "timed out"),
    (FB.STATUS_STOPPING, FB.BODY_STATUS_SETTLED, FB.FINAL_GOAL_STATUS_ACHIEVABLE, False,
     WalkState.RUNNING, ""),
])
def test_walk_done_needs_stopped_settled_achievable(status, body, goal, timed_out, expect, reason) -> None:
    st = walk_status_from_feedback(_feedback(status, body, goal), timed_out)
    assert st.state == expect and reason in st.reason


def test_overridden_walk_fails() -> None:
    st = walk_status_from_feedback(_feedback(FB.STATUS_GOING_TO_GOAL, FB.BODY_STATUS_MOVING,
                                             FB.FINAL_GOAL_STATUS_IN_PROGRESS, processing=False), False)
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
