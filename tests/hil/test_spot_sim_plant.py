"""The fake Spot backed by the MuJoCo sim: walking, joint hold and body depth through the real API."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hil_helpers import TEST_PASSWORD, make_robot

from hal.errors import SafetyStopError
from hal.types import JointCommand, WalkGoal, WalkState
from pedipush.config import DEFAULT_SCENE

#: The fake runs in this process (one GIL with its physics): a stall of tens of ms on a loaded
#: 2-core box expires a 50 ms end_time (seen: 27 of 32 joint commands expired in the overspeed
#: test with two other processes busy); the margins are not under test here (test_spot_rules).
RELAXED = {"watchdog_s": 0.5, "stale_s": 0.5, "end_time_s": 0.25}


@pytest.fixture
def sim_spot(monkeypatch):
    from sim_backend.fake_spot.server import DEFAULT_USERNAME, FakeSpotServer, open_plant

    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", DEFAULT_USERNAME)
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", TEST_PASSWORD)
    server = FakeSpotServer(open_plant(DEFAULT_SCENE), password=TEST_PASSWORD)
    server.start()
    robot = make_robot(server, robot_kw=RELAXED)
    robot.connect()
    try:
        yield robot, server
    finally:
        robot.disconnect()
        server.stop()


def _sim_s(server) -> float:
    """The plant's sim time: on a slow box the realtime physics falls behind the wall clock
    (real-time factor < 1), so what the robot did is timed in sim seconds, not wall seconds."""
    return float(server.core.plant.clock.now_s())


def _realtime(server) -> str:
    st = server.core.plant.clock.stats()
    return f"physics real-time factor {st.rtf:.2f}, {st.slips} slips ({st.slipped_s:.2f} s given up)"


def _stream(server) -> str:
    s = server.core.stats
    return f"fake applied {s.applied} joint commands, {s.expired} expired; {_realtime(server)}"


def test_walk_hold_and_depth_through_the_api(sim_spot) -> None:
    from bosdyn.api.spot import robot_command_pb2 as spot_command_pb2
    from bosdyn.client.image import ImageClient

    from drivers.spot.depth import SpotDepthCamera

    robot, server = sim_spot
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
    params = server.core.last_mobility_params  # what the robot received with the walk
    assert params.locomotion_hint == spot_command_pb2.HINT_AUTO
    vel = params.vel_limit
    assert vel.max_vel.linear.x > 0 and vel.min_vel.linear.x == -vel.max_vel.linear.x
    assert vel.min_vel.angular < 0 < vel.max_vel.angular
    assert s1.body.position[0] - s0.body.position[0] == pytest.approx(0.4, abs=0.08)

    robot.enter_joint_control()  # hold the current joints through the stream for 1 sim second
    q = s1.joints.position.copy()
    kp, kd = np.array([624.0, 936.0, 286.0] * 4), np.array([5.2, 5.2, 2.04] * 4)
    sim_end, wall_end = _sim_s(server) + 1.0, time.monotonic() + 20.0
    while _sim_s(server) < sim_end and time.monotonic() < wall_end:
        robot.send_joint_command(JointCommand(q, np.zeros(12), np.zeros(12), kp, kd))
        time.sleep(0.005)
    time.sleep(0.05)  # a state sample from after the last tick
    s2 = robot.read_state()
    print(
        f"joint hold: body z {s1.body.position[2]:.3f} → {s2.body.position[2]:.3f} m, "
        f"max joint error {np.abs(s2.joints.position - q).max():.4f} rad; {_stream(server)}"
    )
    assert _sim_s(server) >= sim_end, f"the sim did not advance 1 s in 20 s of wall time: {_realtime(server)}"
    # a PD hold without feed-forward sags by load / kp (the servo law acts through the wire)
    knees = [2, 5, 8, 11]
    sag = np.abs(s2.joints.position - q)[knees]
    np.testing.assert_allclose(
        sag, np.abs(s2.joints.load[knees]) / kp[knees], rtol=0.3, atol=0.01, err_msg=_stream(server)
    )
    assert np.abs(s2.joints.position - q).max() < 0.15
    assert s2.body.position[2] > 0.4
    robot.exit_joint_control()

    cam = SpotDepthCamera(
        lambda: robot.session.robot.ensure_client(ImageClient.default_service_name),
        robot.robot_to_clock,
        robot.clock.now_s,
        timeout_s=15.0,
    )  # ray casting 2 × 100k rays on a loaded 2-core box
    cam.connect()
    frame = cam.read_latest(max_age_s=20.0)
    assert frame is not None and len(frame) > 10000
    z = frame.points[:, 2]
    print(f"body depth cloud: {len(frame)} points, z {z.min():.3f} … {z.max():.3f} m")
    # flat ground is seen at odom z ≈ 0 and nothing below it (a wrong odom transform shifts or
    # tilts it); its share of the view depends on where the walk stopped (0.37-0.43 m seen: at
    # 0.43 m under 5 % of the points are ground)
    ground = int((np.abs(z) < 0.02).sum())
    print(f"ground points (|z| < 2 cm): {ground}, lowest 0.1 %: {np.percentile(z, 0.1):.3f} m")
    assert ground > 1000 and np.percentile(z, 0.1) > -0.05
    assert z.max() > 0.1  # … and so are the stairs ahead


@pytest.fixture(scope="module")
def near_stairs(tmp_path_factory):
    """The default scene with the robot 0.3 m before the first riser (body x = 0.9 m)."""
    import os

    import yaml

    from sim_backend.fake_spot.server import DEFAULT_USERNAME, FakeSpotServer, open_plant

    scene = yaml.safe_load(DEFAULT_SCENE.read_text())
    scene["robot"]["start"] = [0.9, 0.0, 0.0]
    path = tmp_path_factory.mktemp("scene") / "near_stairs.yaml"
    path.write_text(yaml.safe_dump(scene))
    saved = {k: os.environ.get(k) for k in ("BOSDYN_CLIENT_USERNAME", "BOSDYN_CLIENT_PASSWORD")}
    os.environ["BOSDYN_CLIENT_USERNAME"], os.environ["BOSDYN_CLIENT_PASSWORD"] = (DEFAULT_USERNAME, TEST_PASSWORD)
    server = FakeSpotServer(open_plant(path), password=TEST_PASSWORD)
    server.start()
    robot = make_robot(server, robot_kw=RELAXED)
    robot.connect()
    try:
        yield robot, server, scene
    finally:
        robot.disconnect()
        server.stop()
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def test_body_depth_near_the_stairs_contains_the_treads(near_stairs) -> None:
    from bosdyn.client.image import ImageClient

    from drivers.spot.depth import SpotDepthCamera

    robot, _server, scene = near_stairs
    rise = scene["staircase"]["rise_m"]
    cam = SpotDepthCamera(
        lambda: robot.session.robot.ensure_client(ImageClient.default_service_name),
        robot.robot_to_clock,
        robot.clock.now_s,
        timeout_s=15.0,
    )  # ray casting 2 × 100k rays on a loaded 2-core box
    cam.connect()
    frame = cam.read_latest(max_age_s=20.0)
    assert frame is not None
    z = frame.points[:, 2]
    on = {k: int((np.abs(z - k * rise) < 0.02).sum()) for k in (1, 2)}
    print(
        f"\nbody depth at x = 0.9 m: {len(frame)} points, {int((z > 0.1).sum())} above 0.1 m, "
        f"on tread 1 / 2 heights: {on[1]} / {on[2]}"
    )
    assert (z > 0.1).sum() > 0.3 * len(frame)  # the staircase fills most of the view …
    assert on[1] > 500 and on[2] > 500  # … and its treads are where the scene puts them


def test_overspeed_raises_a_behaviour_fault_the_driver_clears(near_stairs) -> None:
    robot, server, _scene = near_stairs
    core = server.core
    q = robot.read_state().joints.position.copy()
    kp, kd = np.array([624.0, 936.0, 286.0] * 4), np.array([5.2, 5.2, 2.04] * 4)
    robot.enter_joint_control()
    robot.streamer.velocity_limit = 1.0  # rad/s: a 0.6 rad hip step reaches several rad/s
    err = None
    t_step, sim_end, wall_end = _sim_s(server) + 0.3, _sim_s(server) + 5.0, time.monotonic() + 30.0
    while _sim_s(server) < sim_end and time.monotonic() < wall_end and err is None:
        target = q.copy()
        if _sim_s(server) > t_step:
            target[1] += 0.6  # fl.hy
        try:
            robot.send_joint_command(JointCommand(target, np.zeros(12), np.zeros(12), kp, kd))
        except SafetyStopError as e:
            err = e
        time.sleep(0.005)
    faults = core.events_matching("behavior fault 1 CAUSE_COMMAND_FAILURE")
    print(
        f"\noverspeed: {faults[0][1] if faults else 'no fault'}; driver: {err}; fastest joint "
        f"under joint control {core.stats.max_joint_speed_rad_s:.2f} rad/s; {_stream(server)}"
    )
    assert faults, f"the robot raised no behaviour fault ({_stream(server)})"
    assert err is not None and err.reason == "behavior_fault", err
    assert "cleared" in str(err) and "recovered to a stand" in str(err)
    assert core.behavior_faults == {} and core.events_matching("behavior fault 1 cleared")
    time.sleep(0.5)
    assert core.state.body.position[2] > 0.4  # standing again (the robot's own state)
