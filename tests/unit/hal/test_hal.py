"""hal: value-type validation, the backend registry and the scripted fake backend."""

from __future__ import annotations

import numpy as np
import pytest

import hal
from hal.errors import CommandRejectedError, NotConnectedError, SafetyStopError, UnknownBackendError
from hal.fake import default_state, open_fake_backend
from hal.types import (
    BodyState,
    JointCommand,
    JointState,
    PointCloudFrame,
    WalkGoal,
    WalkState,
    quat_to_matrix,
    quat_yaw,
    tilt_deg,
    yaw_to_quat,
)

Z12 = np.zeros(12)


def _cmd(**kw: object) -> JointCommand:
    base = {"position": Z12, "velocity": Z12, "load": Z12, "kp": np.full(12, 100.0), "kd": np.ones(12)}
    base.update(kw)
    return JointCommand(**base)  # type: ignore[arg-type]


def test_value_types_validate_shapes_and_copy() -> None:
    with pytest.raises(ValueError, match="position must have shape"):
        JointState(np.zeros(11), Z12, Z12)
    with pytest.raises(ValueError, match="quaternion"):
        BodyState(np.zeros(3), np.zeros(4), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match=r"points must have shape \(N, 3\)"):
        PointCloudFrame(0.0, np.zeros((5, 2)), np.eye(4))
    with pytest.raises(ValueError, match="sensor_pose"):
        PointCloudFrame(0.0, np.zeros((5, 3)), np.eye(3))
    src = np.arange(12.0)
    js = JointState(src, Z12, Z12)
    src[0] = 99.0
    assert js.position[0] == 0.0 and not js.position.flags.writeable
    body = BodyState([1, 2, 3], [2.0, 0, 0, 0], np.zeros(3), np.zeros(3))
    assert np.allclose(body.quaternion, [1, 0, 0, 0])  # normalised
    assert not _cmd(kp=np.full(12, np.nan)).is_finite() and _cmd().is_finite()


def test_rotation_helpers() -> None:
    q = yaw_to_quat(0.7)
    assert quat_yaw(q) == pytest.approx(0.7)
    assert np.allclose(quat_to_matrix(q)[:2, :2], [[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]])
    pitch = np.array([np.cos(0.05), 0, np.sin(0.05), 0])  # 0.1 rad about y
    assert tilt_deg(pitch) == pytest.approx(np.degrees(0.1))
    body = BodyState([1, 2, 3], q, np.zeros(3), np.zeros(3))
    assert np.allclose(body.matrix()[:3, 3], [1, 2, 3])


def test_registry_unknown_name_lists_registered() -> None:
    with pytest.raises(UnknownBackendError) as e:
        hal.open_backend("nonesuch", None)
    for name in ("fake", "sim", "spot"):
        assert name in str(e.value)
    with pytest.raises(ValueError, match="module:function"):
        hal.register_backend("bad", "no_colon")


def test_registry_imports_lazily_and_registers() -> None:
    hal.register_backend("fake2", "hal.fake:open_fake_backend")
    try:
        b = hal.open_backend("fake2", None)
        assert b.name == "fake" and "fake2" in hal.registered_backends()
    finally:
        hal.registry._REGISTRY.pop("fake2")


def test_fake_backend_scripted_robot_and_camera() -> None:
    frame = PointCloudFrame(0.0, np.zeros((4, 3)), np.eye(4))
    b = open_fake_backend(None, states=[default_state(0.0, (1.0, 0.0, 0.0))], frames=[frame])
    robot, cam, clock = b.robot, b.camera, b.clock
    assert isinstance(robot, hal.Robot) and isinstance(cam, hal.DepthCamera) and isinstance(clock, hal.Clock)
    assert robot.read_state().body.position[0] == 1.0
    with pytest.raises(CommandRejectedError, match="INACTIVE"):
        robot.send_joint_command(_cmd())
    robot.enter_joint_control()
    sent = robot.send_joint_command(_cmd(position=np.full(12, 5.0)))
    assert sent.position.max() == pytest.approx(2.295)  # clamped
    with pytest.raises(CommandRejectedError, match="INVALID_REQUEST"):
        robot.send_joint_command(_cmd(kp=np.full(12, np.inf)))
    clock.advance(1.0)  # no command for longer than the watchdog
    with pytest.raises(SafetyStopError):
        robot.read_state()
    assert cam.read_latest(0.5) is None  # the queued frame (t=0) is older than 0.5 s now
    assert cam.read_latest(2.0) is frame
    robot.start_walk(WalkGoal(2.0, 0.5, 0.1))
    states = [robot.walk_status().state for _ in range(4)]
    assert states[:3] == [WalkState.RUNNING] * 3 and states[3] is WalkState.DONE
    assert robot.read_state().body.position[1] == pytest.approx(0.5)
    b.handle.walk_fails = "blocked"
    robot.start_walk(WalkGoal(0, 0, 0))
    assert robot.walk_status().state is WalkState.FAILED
    b.close()
    with pytest.raises(NotConnectedError):
        robot.read_state()
    with pytest.raises(NotConnectedError):
        cam.read_latest(1.0)
