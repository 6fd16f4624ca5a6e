"""The rules a real Spot enforces, met through the fake with a second, real bosdyn-client:
lease (take, no lease, return), behaviour faults, licence, activation order, joint layout,
keep-alive glitches, time-sync health and connection errors."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest
from hil_helpers import KP, TEST_PASSWORD, Q, cmd, make_robot, stream_for

from hal.errors import BackendError


def wait_for(pred, timeout_s: float) -> bool:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if pred():
            return True
        time.sleep(0.005)
    return pred()


def second_client(server, name: str = "tablet"):
    """Another, unmodified bosdyn-client on the same robot (its own SDK, auth and time sync)."""
    import bosdyn.client
    from bosdyn.client.robot_command import RobotCommandStreamingClient

    from sim_backend.fake_spot.server import DEFAULT_USERNAME

    a = server.address
    sdk = bosdyn.client.create_standard_sdk(name, [RobotCommandStreamingClient])
    sdk.load_robot_cert(str(a.ca_path))
    robot = sdk.create_robot(a.host)
    robot.update_secure_channel_port(a.port)
    robot.authenticate(DEFAULT_USERNAME, TEST_PASSWORD, timeout=10.0)
    robot.time_sync.wait_for_sync(timeout_sec=10.0)
    return robot


def close_client(robot) -> None:
    keepalive = getattr(robot, "hil_estop", None)
    if keepalive is not None:
        keepalive.shutdown()
    robot.time_sync.stop()
    robot.shutdown()


def raw_updates(
    robot,
    client_name: str,
    n: int,
    kp: float = 1.0,
    key0: int = 10_000,
    period_s: float = 0.005,
    first_yielded: threading.Event | None = None,
) -> Iterator:
    """JointControlStreamRequests as the SDK example builds them (gains on the first only)."""
    from bosdyn.api import robot_command_pb2
    from bosdyn.util import seconds_to_duration, set_timestamp_from_now

    # held once, as the driver does: Robot.time_sync restarts a stopped thread on every access, and
    # grpc may still pull from this generator after close_client has stopped it
    time_sync = robot.time_sync
    for i in range(n):
        req = robot_command_pb2.JointControlStreamRequest()
        set_timestamp_from_now(req.header.request_timestamp)
        req.header.client_name = client_name
        u = req.joint_command
        if i == 0:
            u.gains.k_q_p.extend([kp] * 12)
            u.gains.k_qd_p.extend([0.1] * 12)
        u.position.extend(Q.tolist())
        u.velocity.extend([0.0] * 12)
        u.load.extend([0.0] * 12)
        u.end_time.CopyFrom(time_sync.robot_timestamp_from_local_secs(time.time() + 0.25))
        u.extrapolation_duration.CopyFrom(seconds_to_duration(0.005))
        u.user_command_key = key0 + i
        yield req
        if first_yielded is not None:
            first_yielded.set()
        time.sleep(period_s)


def lease_owner_name(robot) -> str:
    from bosdyn.client.lease import LeaseClient

    client = robot.ensure_client(LeaseClient.default_service_name)
    return next(r.lease_owner.client_name for r in client.list_leases() if r.resource == "body")


@pytest.fixture
def tolerant_spot(fake_spot):
    """The driver with the shared-box margins of hil_helpers.SHARED_BOX_SETS (a loaded 2-core box
    stalls this process for tens of ms: with the 50 ms default end_time a stall, not the rule
    under test, would end joint control)."""
    from drivers.spot.robot import SpotRobot
    from drivers.spot.session import SessionOptions, SpotSession
    from hal.clock import WallClock

    a = fake_spot.address
    robot = SpotRobot(
        SpotSession(SessionOptions(a.host, a.port, a.ca_path)),
        WallClock(),
        Q - 1.0,
        Q + 1.0,
        watchdog_s=0.5,
        stale_s=0.5,
        end_time_s=0.25,
    )
    robot.connect()
    try:
        yield robot
    finally:
        robot.disconnect()


def leaseless_command(robot):
    """A stand sent with no lease at all, straight through the gRPC stub (bosdyn-client itself
    refuses to send a command without a lease in its wallet)."""
    from bosdyn.api import robot_command_pb2, robot_command_service_pb2_grpc
    from bosdyn.client.robot_command import RobotCommandBuilder

    stub = robot_command_service_pb2_grpc.RobotCommandServiceStub(robot.ensure_channel("robot-command"))
    req = robot_command_pb2.RobotCommandRequest(command=RobotCommandBuilder.synchro_stand_command())
    req.header.client_name = "no-lease"
    req.clock_identifier = robot.time_sync.endpoint.clock_identifier
    return stub.RobotCommand(req, timeout=10.0)


# ---------------------------------------------------------------------------------------- lease
def test_take_lease_by_second_client_ends_joint_control_at_once(tolerant_spot, fake_spot) -> None:
    from bosdyn.client.lease import LeaseClient

    spot, core = tolerant_spot, fake_spot.core
    spot.enter_joint_control()
    assert stream_for(spot, 0.3) is None
    assert core.joint_active
    ours = spot.session.lease_client_name
    other = second_client(fake_spot)
    try:
        lease_client = other.ensure_client(LeaseClient.default_service_name)
        lease_client.take()
        t_reply = time.monotonic()
        applied_at_take = core.stats.applied_by.get(ours, 0)
        ended = core.events_matching("joint control ended: lease revoked")
        assert ended, "the takeover did not end joint control"
        print(
            f"\nTakeLease reply → joint control ended {(ended[0][0] - t_reply) * 1e3:+.1f} ms "
            "(negative: before the reply left)"
        )
        assert ended[0][0] - t_reply < 0.1
        assert not core.joint_active and core.lease_owner != ours
        err = stream_for(spot, 3.0)
        t_stop = time.monotonic()
        assert err is not None and err.reason == "lease", err
        assert "lease" in str(err) and "tablet" in str(err)
        print(f"driver stopped {(t_stop - t_reply) * 1e3:.0f} ms after the take: {err}")
        assert t_stop - t_reply < 1.5  # detection within 1 s, plus this loop's own polling
        assert core.stats.applied_by.get(ours, 0) == applied_at_take  # nothing applied after
    finally:
        close_client(other)


def test_leaseless_client_joint_messages_are_all_rejected(tolerant_spot, fake_spot) -> None:
    from bosdyn.api import lease_pb2, robot_command_pb2
    from bosdyn.client.robot_command import RobotCommandStreamingClient

    spot = tolerant_spot
    core = fake_spot.core
    spot.enter_joint_control()
    assert stream_for(spot, 0.2) is None
    other = second_client(fake_spot, "intruder")
    done = threading.Event()

    def keep_streaming() -> None:  # the owner's joint control stays active meanwhile
        while not done.is_set():
            spot.send_joint_command(cmd())
            time.sleep(0.005)

    feeder = threading.Thread(target=keep_streaming, daemon=True)
    feeder.start()
    try:
        streaming = other.ensure_client(RobotCommandStreamingClient.default_service_name)
        for name in ("intruder", spot.session.lease_client_name + "-not"):
            resp = streaming.send_joint_control_commands(raw_updates(other, name, 60))
            st = robot_command_pb2.JointControlStreamResponse
            assert resp.status == st.STATUS_INACTIVE and "lease" in resp.message, resp
        resp = leaseless_command(other)  # no lease: the command service refuses too
        assert resp.status != robot_command_pb2.RobotCommandResponse.STATUS_OK
        assert resp.lease_use_result.status == lease_pb2.LeaseUseResult.STATUS_INVALID_LEASE
        time.sleep(0.1)
        assert core.joint_active and core.joint_target is not None
        assert core.joint_target.kp[0] == KP[0]  # the intruder's gains (1.0) never applied
        assert set(core.stats.applied_by) == {spot.session.lease_client_name}
        assert core.stats.rejected_lease >= 2
    finally:
        done.set()
        feeder.join(timeout=2.0)
        close_client(other)
    assert spot.session.flags.reason == ""  # the owner was not disturbed
    spot.exit_joint_control()


def _bring_up(robot) -> None:
    from bosdyn.client.estop import EstopClient, EstopEndpoint, EstopKeepAlive
    from bosdyn.client.robot_command import RobotCommandClient, blocking_stand

    ep = EstopEndpoint(robot.ensure_client(EstopClient.default_service_name), "hil-estop", 9.0)
    ep.force_simple_setup()
    robot.hil_estop = EstopKeepAlive(ep)  # kept alive until close_client
    robot.power_on(timeout_sec=20)
    blocking_stand(robot.ensure_client(RobotCommandClient.default_service_name), timeout_sec=10)


def test_sdk_example_order_stream_then_activate_and_lease_return(fake_spot) -> None:
    """The spot-sdk joint-control example's order: open the stream (gains in its first message
    only), then activate from another thread; then the holder returns its lease."""
    from bosdyn.api import robot_command_pb2
    from bosdyn.client.exceptions import LeaseUseError
    from bosdyn.client.lease import LeaseClient
    from bosdyn.client.robot_command import (
        RobotCommandBuilder,
        RobotCommandClient,
        RobotCommandStreamingClient,
    )

    core = fake_spot.core
    robot = second_client(fake_spot, "JointControlClient")
    try:
        lease_client = robot.ensure_client(LeaseClient.default_service_name)
        lease = lease_client.acquire()
        _bring_up(robot)
        name = lease_owner_name(robot)
        command = robot.ensure_client(RobotCommandClient.default_service_name)
        streaming = robot.ensure_client(RobotCommandStreamingClient.default_service_name)
        started = threading.Event()

        def activate() -> None:
            started.wait(10.0)
            time.sleep(0.05)  # a few messages reach the robot before the joint_request
            command.robot_command(RobotCommandBuilder.joint_command())

        th = threading.Thread(target=activate, daemon=True)
        th.start()
        resp = streaming.send_joint_control_commands(raw_updates(robot, name, 200, kp=300.0, first_yielded=started))
        th.join(timeout=5.0)
        st = robot_command_pb2.JointControlStreamResponse
        print(
            f"\nSDK order: {core.stats.before_activation} messages before the activation, "
            f"{core.stats.applied} applied, status {st.Status.Name(resp.status)}"
        )
        assert resp.status == st.STATUS_OK, resp
        assert core.stats.before_activation >= 1 and core.stats.applied >= 100

        # activated, then silent for 0.6 s: the robot holds (no inactivity drop), a stream resumes
        command.robot_command(RobotCommandBuilder.joint_command())
        time.sleep(0.6)
        assert core.joint_active
        resp = streaming.send_joint_control_commands(raw_updates(robot, name, 20, kp=300.0))
        assert resp.status == st.STATUS_OK, resp

        # return the lease mid-control: joint control ends, the returned lease is refused
        applied = core.stats.applied
        stream_result: list = []
        th = threading.Thread(
            target=lambda: stream_result.append(
                streaming.send_joint_control_commands(raw_updates(robot, name, 400, kp=300.0))
            ),
            daemon=True,
        )
        command.robot_command(RobotCommandBuilder.joint_command())
        th.start()
        assert wait_for(lambda: core.stats.applied > applied + 10, 5.0)
        lease_client.return_lease(lease)
        th.join(timeout=10.0)
        assert stream_result and stream_result[0].status == st.STATUS_INACTIVE, stream_result
        assert "lease" in stream_result[0].message
        assert not core.joint_active and core.lease_owner == ""
        with pytest.raises(LeaseUseError):
            command.robot_command(RobotCommandBuilder.synchro_stand_command(), lease=lease.lease_proto)
    finally:
        close_client(robot)


# ---------------------------------------------------------------------------------------- faults
def test_injected_clearable_fault_is_cleared_and_the_robot_stands(tolerant_spot, fake_spot) -> None:
    spot = tolerant_spot
    core = fake_spot.core
    spot.enter_joint_control()
    assert stream_for(spot, 0.2) is None
    fid = core.raise_behavior_fault("CAUSE_COMMAND_FAILURE", "test: commanded motion unsafe")
    err = stream_for(spot, 3.0)
    assert err is not None and err.reason == "behavior_fault", err
    assert "cleared" in str(err) and "recovered to a stand" in str(err)
    assert core.behavior_faults == {}
    cleared = core.events_matching(f"behavior fault {fid} cleared")
    assert cleared and [t for t, e in core.events if t > cleared[0][0] and e.endswith(" stand")]


def test_unclearable_fault_ends_with_the_reason(tolerant_spot, fake_spot) -> None:
    spot = tolerant_spot
    core = fake_spot.core
    core.faults.unclearable_faults = True
    spot.enter_joint_control()
    assert stream_for(spot, 0.2) is None
    core.raise_behavior_fault("CAUSE_HARDWARE", "test: motor fault")
    err = stream_for(spot, 3.0)
    assert err is not None and err.reason == "behavior_fault", err
    assert "not cleared" in str(err) and "CAUSE_HARDWARE" in str(err)
    assert core.behavior_faults  # still there: a client cannot clear it


def test_check_reports_faults_and_lease_holder(fake_spot) -> None:
    from drivers.spot.check import run_check
    from drivers.spot.session import SessionOptions

    core = fake_spot.core
    core.faults.unclearable_faults = True
    core.raise_behavior_fault("CAUSE_HARDWARE", "test")
    core.lease_owner = "tablet"
    a = fake_spot.address
    rep = run_check(SessionOptions(a.host, a.port, a.ca_path))
    assert rep.behavior_faults == ["1 CAUSE_HARDWARE STATUS_UNCLEARABLE"]
    assert rep.lease_owner == "tablet" and rep.joint_control_licensed
    assert any("cannot be cleared" in b for b in rep.blockers)


# ---------------------------------------------------------------------------------------- licence
def test_unlicensed_robot_is_refused_before_it_powers_on(monkeypatch) -> None:
    from drivers.spot.licence import LicenceError
    from sim_backend.fake_spot.server import DEFAULT_USERNAME, FakeSpotServer, open_plant

    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", DEFAULT_USERNAME)
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", TEST_PASSWORD)
    server = FakeSpotServer(open_plant(), password=TEST_PASSWORD, licensed_features=("spot_cam",))
    server.start()
    try:
        robot = make_robot(server)
        with pytest.raises(LicenceError, match="joint-level control"):
            robot.connect()
        core = server.core
        assert not core.motors_on and not core.events_matching("motors on")
        assert core.lease_owner == "" and not core.estop_endpoints  # nothing was even acquired
    finally:
        server.stop()


# ---------------------------------------------------------------------------------------- layout
def test_arm_robot_gets_19_joints_in_its_order(monkeypatch) -> None:
    from sim_backend.fake_spot.server import DEFAULT_USERNAME, FakeSpotServer, open_plant

    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", DEFAULT_USERNAME)
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", TEST_PASSWORD)
    server = FakeSpotServer(open_plant(), password=TEST_PASSWORD, arm=True)
    server.start()
    robot = make_robot(server)
    try:
        robot.connect()
        assert robot.state.layout.n == 19
        robot.enter_joint_control()
        assert stream_for(robot, 0.3) is None
        core = server.core
        assert core.stats.applied > 20 and core.stats.invalid == 0
        np.testing.assert_allclose(core.joint_target.position, Q)  # legs mapped from hal order
        assert robot.read_state().joints.position.shape == (12,)
        robot.exit_joint_control()
    finally:
        robot.disconnect()
        server.stop()


# ---------------------------------------------------------------------------------------- keep-alive
def test_retain_glitch_is_not_a_revocation_but_a_take_is_seen_within_1s(tolerant_spot, fake_spot) -> None:
    spot, core = tolerant_spot, fake_spot.core
    spot.enter_joint_control()
    core.faults.retain_unavailable = True  # retains fail for 0.8 s (< the 2 s grace)
    assert stream_for(spot, 0.8) is None
    core.faults.retain_unavailable = False
    assert stream_for(spot, 0.5) is None and spot.session.flags.reason == ""
    assert spot.session._lease_keepalive.transport_errors >= 1
    spot.exit_joint_control()
    t0 = time.monotonic()
    core.revoke_lease("tablet")  # a real revocation, with no joint stream to tell the driver
    assert wait_for(lambda: spot.session.flags.kind == "lease", 3.0)
    print(f"\nrevocation seen by the keep-alive after {(time.monotonic() - t0) * 1e3:.0f} ms")
    assert spot.session.flags.at_s - t0 < 1.0


def test_retains_failing_past_the_grace_lose_the_lease(spot, fake_spot) -> None:
    fake_spot.core.faults.retain_unavailable = True
    assert wait_for(lambda: spot.session.flags.kind == "lease", 8.0)
    assert "no successful retain" in spot.session.flags.reason


# ---------------------------------------------------------------------------------------- time sync
def test_dead_time_sync_thread_is_noticed(tolerant_spot, fake_spot) -> None:
    spot = tolerant_spot
    spot.enter_joint_control()
    assert stream_for(spot, 0.2) is None
    spot.session.time_sync.stop()  # the thread ends; its last estimate still says "OK"
    assert spot.session.time_sync.has_established_time_sync
    assert not spot.session.time_sync_ok()
    err = stream_for(spot, 2.0)
    assert err is not None and err.reason == "timesync" and "not running" in str(err), err


# ---------------------------------------------------------------------------------------- connect
def test_tls_auth_and_unreachable_read_differently(fake_spot, tmp_path) -> None:
    from drivers.spot.robot import SpotRobot
    from drivers.spot.session import SessionOptions, SpotSession
    from hal.clock import WallClock
    from sim_backend.fake_spot.certs import generate_tls

    a = fake_spot.address
    other_ca = generate_tls().write_ca(tmp_path)  # a CA the robot's certificate is not from

    def connect_error(**kw) -> str:
        opts = {"hostname": a.host, "port": a.port, "ca_cert": a.ca_path, **kw}
        robot = SpotRobot(SpotSession(SessionOptions(**opts)), WallClock(), Q - 1, Q + 1)
        with pytest.raises(BackendError) as e:
            robot.connect()
        return str(e.value)

    tls = connect_error(ca_cert=other_ca)
    unreachable = connect_error(port=1)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("BOSDYN_CLIENT_PASSWORD", TEST_PASSWORD + "-wrong")
        auth = connect_error()
    print(f"\nTLS: {tls}\nunreachable: {unreachable}\nauth: {auth}")
    assert "TLS" in tls and "cannot reach" not in tls
    assert "cannot reach" in unreachable and "TLS" not in unreachable
    assert "authentication failed" in auth
