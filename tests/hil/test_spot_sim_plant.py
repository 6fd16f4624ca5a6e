"""The fake Spot backed by the MuJoCo sim: walking, joint hold and body depth through the real API."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hil_helpers import TEST_PASSWORD, make_robot

from hal.types import JointCommand, WalkGoal, WalkState
from pedipush.config import DEFAULT_SCENE


@pytest.fixture
def sim_spot(monkeypatch):
    from sim_backend.fake_spot.server import DEFAULT_USERNAME, FakeSpotServer, open_plant

    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", DEFAULT_USERNAME)
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", TEST_PASSWORD)
    server = FakeSpotServer(open_plant(DEFAULT_SCENE), password=TEST_PASSWORD)
    server.start()
    robot = make_robot(server)
    robot.connect()
    try:
        yield robot, server
    finally:
        robot.disconnect()
        server.stop()


def test_walk_hold_and_depth_through_the_api(sim_spot) -> None:
    from bosdyn.client.image import ImageClient

    from drivers.spot.depth import SpotDepthCamera

    robot, _server = sim_spot
    s0 = robot.read_state()
    assert s0.body.position[2] > 0.4 and s0.foot_contacts == (True, True, True, True)
    robot.start_walk(WalkGoal(s0.body.position[0] + 0.4, s0.body.position[1], 0.0, timeout_s=10.0))
    t_end = time.monotonic() + 12.0
    st = robot.walk_status()
    while not st.finished and time.monotonic() < t_end:
        time.sleep(0.05)
        st = robot.walk_status()
    s1 = robot.read_state()
    print(f"sim walk: {st.state.value}, moved {s1.body.position[0] - s0.body.position[0]:.3f} m")
    assert st.state == WalkState.DONE
    assert s1.body.position[0] - s0.body.position[0] == pytest.approx(0.4, abs=0.08)

    robot.enter_joint_control()  # hold the current joints through the stream for 1 s
    q = s1.joints.position.copy()
    kp, kd = np.array([624.0, 936.0, 286.0] * 4), np.array([5.2, 5.2, 2.04] * 4)
    t_end = time.monotonic() + 1.0
    while time.monotonic() < t_end:
        robot.send_joint_command(JointCommand(q, np.zeros(12), np.zeros(12), kp, kd))
        time.sleep(0.005)
    s2 = robot.read_state()
    print(f"joint hold: body z {s1.body.position[2]:.3f} → {s2.body.position[2]:.3f} m, "
          f"max joint error {np.abs(s2.joints.position - q).max():.4f} rad")
    # a PD hold without feed-forward sags by load / kp (the servo law acts through the wire)
    knees = [2, 5, 8, 11]
    sag = np.abs(s2.joints.position - q)[knees]
    np.testing.assert_allclose(sag, np.abs(s2.joints.load[knees]) / kp[knees], rtol=0.3, atol=0.01)
    assert np.abs(s2.joints.position - q).max() < 0.15
    assert s2.body.position[2] > 0.4
    robot.exit_joint_control()

    cam = SpotDepthCamera(lambda: robot.session.robot.ensure_client(ImageClient.default_service_name),
                          robot.robot_to_clock, robot.clock.now_s)
    cam.connect()
    frame = cam.read_latest(max_age_s=2.0)
    assert frame is not None and len(frame) > 10000
    z = frame.points[:, 2]
    print(f"body depth cloud: {len(frame)} points, z {z.min():.3f} … {z.max():.3f} m")
    assert np.percentile(np.abs(z), 5) < 0.02  # flat ground is seen at odom z ≈ 0 …
    assert z.max() > 0.1  # … and so are the stairs ahead
