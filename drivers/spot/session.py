"""Spot session: SDK, auth from the environment, time sync, E-Stop, lease, power, stand, shutdown."""

from __future__ import annotations

import logging
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drivers.spot.lease import LEASE_RETAIN_GRACE_S, LeaseRetainer
from hal.errors import BackendError, SafetyStopError

log = logging.getLogger(__name__)

USER_ENV, PASSWORD_ENV = "BOSDYN_CLIENT_USERNAME", "BOSDYN_CLIENT_PASSWORD"
CLIENT_NAME = "pedipush"


#: a time-sync answer older than this many sync intervals means the sync thread is not running
TIME_SYNC_STALE_INTERVALS = 10.0


class CredentialsError(BackendError):
    """Spot credentials are missing from the environment."""


class BehaviorFaultError(BackendError):
    """The robot has a behaviour fault this client could not clear (or it would not stand after)."""


class ConnectError(BackendError):
    """The robot could not be reached, its TLS certificate was refused, or login failed."""


def connect_failure(host: str, port: int | None, e: Exception) -> ConnectError:
    """One distinct message per cause: TLS (certificate/handshake), login, or not reachable."""
    from bosdyn.client.auth import InvalidLoginError
    from bosdyn.client.exceptions import (
        InvalidClientCertificateError,
        TimedOutError,
        UnauthenticatedError,
        UnknownDnsNameError,
    )

    where = f"{host}:{port or 443}"
    details = str(getattr(e, "error_message", "") or "")
    grpc_error = getattr(e, "error", None)
    if grpc_error is not None and hasattr(grpc_error, "details"):
        details += " " + str(grpc_error.details() or "")
    low = details.lower()
    if isinstance(e, InvalidClientCertificateError) or any(
        k in low for k in ("ssl", "tls", "certificate", "handshake")
    ):
        return ConnectError(
            f"TLS handshake with Spot at {where} failed: the robot's certificate was "
            "not accepted (check --ca-cert / spot.ca_cert and the hostname)"
        )
    if isinstance(e, InvalidLoginError | UnauthenticatedError):
        return ConnectError(f"authentication failed at {where}: check {USER_ENV}/{PASSWORD_ENV}")
    if isinstance(e, UnknownDnsNameError):
        return ConnectError(f"cannot reach Spot: unknown host name {host!r}")
    if isinstance(e, TimedOutError):
        return ConnectError(f"cannot reach Spot at {where}: no answer (timed out)")
    return ConnectError(
        f"cannot reach Spot at {where}: {type(e).__name__} (robot off, wrong address or port, or network down)"
    )


@dataclass(frozen=True)
class SessionOptions:
    hostname: str
    port: int | None = None
    ca_cert: Path | None = None
    take_lease: bool = False
    use_existing_estop: bool = False
    estop_timeout_s: float = 9.0
    time_sync_interval_s: float = 0.2
    lease_keepalive_s: float = 0.2
    lease_retain_grace_s: float = LEASE_RETAIN_GRACE_S
    sync_timeout_s: float = 5.0


class _Redactor(logging.Filter):
    """Replaces a secret in log records (bosdyn logs whole requests, auth included, at DEBUG)."""

    def __init__(self, secret: str) -> None:
        super().__init__()
        self._secret = secret

    def filter(self, record: logging.LogRecord) -> bool:
        msg = record.getMessage()
        if self._secret and self._secret in msg:
            record.msg, record.args = msg.replace(self._secret, "***"), ()
        return True


def credentials_from_env() -> tuple[str, str]:
    """(username, password) from the environment; a clear error naming the variables if missing."""
    user, password = os.environ.get(USER_ENV, ""), os.environ.get(PASSWORD_ENV, "")
    missing = [n for n, v in ((USER_ENV, user), (PASSWORD_ENV, password)) if not v]
    if missing:
        raise CredentialsError(
            f"Spot credentials missing: set {' and '.join(missing)} in the "
            "environment (they are never read from config files)"
        )
    return user, password


@dataclass
class SafetyFlags:
    """Why the session can no longer command motion (set from keep-alive threads)."""

    reason: str = ""
    kind: str = ""  # "lease", "estop", "watchdog", "stream", "timesync"
    at_s: float = 0.0
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def trip(self, kind: str, reason: str) -> bool:
        with self.lock:
            if self.reason:
                return False
            self.kind, self.reason, self.at_s = kind, reason, time.monotonic()
        log.error("spot safety stop (%s): %s", kind, reason)
        return True

    def raise_if_tripped(self) -> None:
        if self.reason:
            raise SafetyStopError(f"{self.kind}: {self.reason}", reason=self.kind)


def sdk_errors() -> tuple[type[Exception], ...]:
    """bosdyn's two error roots (client errors and lease-wallet errors)."""
    from bosdyn.client.exceptions import Error as BosdynError
    from bosdyn.client.lease import Error as LeaseError

    return (BosdynError, LeaseError)


def _sdk_error(action: str, e: Exception) -> BackendError:
    """A hal error for a bosdyn error, without echoing request contents."""
    return BackendError(f"{action} failed: {type(e).__name__}: {getattr(e, 'error_message', '') or e}")


class SpotSession:
    """Owns the bosdyn Robot and its keep-alives. ``open()`` brings up, ``close()`` tears down."""

    def __init__(self, options: SessionOptions) -> None:
        self.options = options
        self.flags = SafetyFlags()
        self.sdk: Any = None
        self.robot: Any = None
        self._estop_keepalive: Any = None
        self._estop_endpoint: Any = None
        self._lease_keepalive: LeaseRetainer | None = None
        self.lease_client_name = ""  # our name as the robot records the lease owner
        self._powered = False
        self._last_skew: float | None = None
        self.command_client: Any = None
        self.time_sync: Any = None  # the robot's TimeSyncThread, once connected

    # ------------------------------------------------------------------ bring-up
    def connect(self) -> None:
        """SDK, robot, auth, time sync (no lease, no E-Stop, no power): enough for ``check``."""
        import bosdyn.client
        from bosdyn.client.exceptions import Error as BosdynError
        from bosdyn.client.exceptions import RpcError
        from bosdyn.client.robot_command import RobotCommandClient, RobotCommandStreamingClient
        from bosdyn.client.robot_state import RobotStateStreamingClient

        user, password = credentials_from_env()
        opts = self.options
        try:
            self.sdk = bosdyn.client.create_standard_sdk(
                CLIENT_NAME, [RobotCommandStreamingClient, RobotStateStreamingClient]
            )
            if opts.ca_cert is not None:
                self.sdk.load_robot_cert(str(opts.ca_cert))
            self.robot = self.sdk.create_robot(opts.hostname)
            if opts.port is not None:
                self.robot.update_secure_channel_port(opts.port)
        except (OSError, BosdynError) as e:
            raise _sdk_error("creating the SDK", e) from None
        auth_logger = logging.getLogger(f"{self.robot.logger.name}.AuthService.GetAuthToken")
        redactor = _Redactor(password)
        auth_logger.addFilter(redactor)
        try:
            self.robot.authenticate(user, password, timeout=5.0)
        except RpcError as e:
            raise connect_failure(opts.hostname, opts.port, e) from None
        except BosdynError as e:
            raise ConnectError(
                f"authentication failed for user {user!r} ({type(e).__name__}); check {USER_ENV}/{PASSWORD_ENV}"
            ) from None
        finally:
            auth_logger.removeFilter(redactor)
        del password, redactor
        try:
            # held once: Robot.time_sync restarts a stopped thread on every access, which would
            # hide a dead one from time_sync_health
            self.time_sync = self.robot.time_sync
            self.time_sync.time_sync_interval_sec = opts.time_sync_interval_s
            self.time_sync.wait_for_sync(timeout_sec=opts.sync_timeout_s)
            self.command_client = self.robot.ensure_client(RobotCommandClient.default_service_name)
        except BosdynError as e:
            raise _sdk_error("time sync", e) from e

    def acquire(self) -> None:
        """E-Stop endpoint (or attach), lease (acquire, or take when configured) and keep-alives."""
        from bosdyn.client.estop import EstopClient, EstopEndpoint, EstopKeepAlive
        from bosdyn.client.exceptions import Error as BosdynError
        from bosdyn.client.lease import LeaseClient

        opts = self.options
        try:
            estop_client = self.robot.ensure_client(EstopClient.default_service_name)
            if opts.use_existing_estop:
                status = estop_client.get_status()
                if not status.endpoints:
                    raise BackendError(
                        "use_existing_estop is set but no E-Stop endpoint is "
                        "registered on the robot (start the tablet or estop GUI)"
                    )
            else:
                self._estop_endpoint = EstopEndpoint(estop_client, f"{CLIENT_NAME}-estop", opts.estop_timeout_s)
                self._estop_endpoint.force_simple_setup()
                self._estop_keepalive = EstopKeepAlive(self._estop_endpoint)
                self._estop_keepalive.allow()
            lease_client = self.robot.ensure_client(LeaseClient.default_service_name)
            if opts.take_lease:
                lease_client.take()
            else:
                lease_client.acquire()
            self._lease_keepalive = LeaseRetainer(
                lease_client, self._lease_failed, interval_s=opts.lease_keepalive_s, grace_s=opts.lease_retain_grace_s
            )
            self._lease_keepalive.start()
            body = [r for r in lease_client.list_leases(timeout=2.0) if r.resource == "body"]
            self.lease_client_name = body[0].lease_owner.client_name if body else ""
        except BackendError:
            raise
        except BosdynError as e:
            hint = " (another client holds it; use --take-lease)" if "Claimed" in type(e).__name__ else ""
            raise _sdk_error(f"E-Stop/lease setup{hint}", e) from None

    def _lease_failed(self, reason: str) -> None:
        # refused once another client (the tablet, --take-lease) holds the body lease, or retains
        # failed on transport errors for longer than the grace
        self.flags.trip("lease", reason)

    def require_joint_licence(self) -> None:
        """Before anything moves: the licence must enable joint-level control (LicenceError)."""
        from drivers.spot.licence import require_joint_control

        rep = require_joint_control(self.robot)
        log.info("licence %s: joint-level control enabled", rep.status)

    def power_on_and_stand(self) -> None:
        from bosdyn.client.exceptions import Error as BosdynError
        from bosdyn.client.robot_command import blocking_stand
        from bosdyn.client.robot_state import RobotStateClient

        try:
            self.robot.power_on(timeout_sec=20, update_frequency=20.0)
            self._powered = True
            rs = self.robot.ensure_client(RobotStateClient.default_service_name).get_robot_state(timeout=3.0)
            if rs.behavior_fault_state.faults:  # left by an earlier client: a faulted robot won't stand
                log.warning("at bring-up: %s", self.recover_behavior_faults(rs.behavior_fault_state.faults))
            else:
                blocking_stand(self.command_client, timeout_sec=10, update_frequency=20.0)
        except BosdynError as e:
            raise _sdk_error("power on / stand", e) from None

    def open(self) -> None:
        """Full bring-up (licence checked before anything is acquired or powered); on any
        failure, tears down what was brought up."""
        try:
            self.connect()
            self.require_joint_licence()
            self.acquire()
            self.power_on_and_stand()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ queries
    def robot_time_s(self, local_epoch_s: float | None = None) -> float:
        """Robot clock (s) of a local epoch time via time sync; raises when sync is lost."""
        from bosdyn.client.time_sync import NotEstablishedError

        t = time.time() if local_epoch_s is None else local_epoch_s
        try:
            skew = self._sync().endpoint.clock_skew
        except NotEstablishedError:
            raise BackendError("no time sync with the robot") from None
        return t + skew.seconds + skew.nanos * 1e-9

    def _sync(self) -> Any:
        if self.time_sync is None:
            raise BackendError("no time sync with the robot (not connected)")
        return self.time_sync

    def time_sync_health(self) -> str:
        """ "" when time sync is alive; else why not: not established, its thread died (with the
        thread's exception), or its last answer is older than TIME_SYNC_STALE_INTERVALS."""
        if self.robot is None:
            return "not connected"
        ts = self._sync()
        if ts.stopped:
            exc = ts.thread_exception
            return f"time-sync thread is not running{f' ({type(exc).__name__})' if exc else ''}"
        endpoint = ts.endpoint
        if not endpoint.has_established_time_sync:
            return "time sync not established"
        resp = endpoint.response
        stamp = resp.header.response_timestamp
        robot_now = self.robot_time_s()
        age = robot_now - (stamp.seconds + stamp.nanos * 1e-9)
        limit = TIME_SYNC_STALE_INTERVALS * max(self.options.time_sync_interval_s, 0.05)
        if age > limit:
            return f"last time-sync answer {age:.1f} s old (> {limit:.1f} s)"
        return ""

    def time_sync_health_or_error(self) -> str:
        """time_sync_health(), with a conversion failure as the reason instead of an exception."""
        try:
            return self.time_sync_health()
        except BackendError as e:
            return str(e)

    def time_sync_ok(self) -> bool:
        return not self.time_sync_health_or_error()

    def skew_s(self) -> float:
        """Robot − local clock (s); the last good estimate while time sync is lost."""
        from bosdyn.client.time_sync import NotEstablishedError

        try:
            skew = self._sync().endpoint.clock_skew
        except NotEstablishedError:
            if self._last_skew is None:
                raise BackendError("no time sync with the robot") from None
            return self._last_skew
        self._last_skew = float(skew.seconds + skew.nanos * 1e-9)
        return self._last_skew

    def diagnose(self) -> tuple[str, str]:
        """(kind, reason) for why motion stopped, asked from the robot: E-Stop, power, lease."""
        from bosdyn.api import robot_state_pb2
        from bosdyn.client.exceptions import Error as BosdynError
        from bosdyn.client.robot_state import RobotStateClient

        if self.flags.kind == "lease":
            return "lease", self.flags.reason
        lost = self.lease_lost()
        if lost:
            return "lease", lost
        try:
            rs = self.robot.ensure_client(RobotStateClient.default_service_name).get_robot_state(timeout=1.0)
        except BosdynError as e:
            return "stream", f"robot unreachable ({type(e).__name__})"
        for es in rs.estop_states:
            if es.state == robot_state_pb2.EStopState.STATE_ESTOPPED:
                return "estop", f"E-Stop engaged ({es.name})"
        if rs.power_state.motor_power_state != robot_state_pb2.PowerState.MOTOR_POWER_STATE_ON:
            return "power", "motors are off"
        if rs.behavior_fault_state.faults:
            try:
                return "behavior_fault", self.recover_behavior_faults(rs.behavior_fault_state.faults)
            except BehaviorFaultError as e:
                return "behavior_fault", str(e)
        return "", ""

    def recover_behavior_faults(self, faults: Any) -> str:
        """Clear every clearable behaviour fault (ClearBehaviorFault with our lease) and stand.
        Returns what faulted and that the robot recovered to a stand; raises BehaviorFaultError
        (with the reason) when a fault cannot be cleared or the stand fails."""
        from bosdyn.api import robot_state_pb2
        from bosdyn.client.robot_command import blocking_stand

        bf = robot_state_pb2.BehaviorFault
        described, unclearable = [], []
        for f in faults:
            what = f"fault {f.behavior_fault_id} {bf.Cause.Name(f.cause)}"
            described.append(what)
            if f.status != bf.STATUS_CLEARABLE:
                unclearable.append(what)
                continue
            try:
                self.command_client.clear_behavior_fault(f.behavior_fault_id, timeout=2.0)
                log.warning("cleared behaviour %s", what)
            except sdk_errors() as e:
                unclearable.append(f"{what} ({type(e).__name__})")
        faults_text = ", ".join(described)
        if unclearable:
            raise BehaviorFaultError(
                f"behaviour fault not cleared: {', '.join(unclearable)}; the "
                "robot refuses motion (power it off or clear it from the tablet)"
            )
        try:
            blocking_stand(self.command_client, timeout_sec=5, update_frequency=20.0)
        except sdk_errors() as e:
            raise BehaviorFaultError(
                f"behaviour fault cleared ({faults_text}) but the stand failed ({type(e).__name__})"
            ) from None
        return f"behaviour fault cleared ({faults_text}); the robot recovered to a stand"

    def behavior_faults(self) -> list[str]:
        """The robot's behaviour faults, one line each (for ``check``)."""
        from bosdyn.api import robot_state_pb2
        from bosdyn.client.robot_state import RobotStateClient

        bf = robot_state_pb2.BehaviorFault
        rs = self.robot.ensure_client(RobotStateClient.default_service_name).get_robot_state(timeout=3.0)
        return [
            f"{f.behavior_fault_id} {bf.Cause.Name(f.cause)} {bf.Status.Name(f.status)}"
            for f in rs.behavior_fault_state.faults
        ]

    def lease_lost(self) -> str:
        """Non-empty reason when the robot's active body lease is no longer ours."""
        from bosdyn.client.lease import Lease, LeaseClient, LeaseNotOwnedByWallet

        try:
            client = self.robot.ensure_client(LeaseClient.default_service_name)
            body = [r for r in client.list_leases(timeout=1.0) if r.resource == "body" and r.HasField("lease")]
            owner = (body[0].lease_owner.client_name if body else "") or "?"
            try:
                ours = client.lease_wallet.get_lease("body")
            except LeaseNotOwnedByWallet:  # the keep-alive already dropped it
                return f"lease revoked (now held by {owner})"
            if body and ours.compare(Lease(body[0].lease)) in (
                Lease.CompareResult.OLDER,
                Lease.CompareResult.DIFFERENT_EPOCHS,
            ):
                return f"lease revoked (now held by {owner})"
        except sdk_errors() as e:
            return f"lease lost ({type(e).__name__})"
        return ""

    # ------------------------------------------------------------------ teardown
    def stand(self, blocking: bool = False) -> None:
        from bosdyn.client.robot_command import RobotCommandBuilder, blocking_stand

        if self.command_client is None:
            return
        try:
            if blocking:
                blocking_stand(self.command_client, timeout_sec=5, update_frequency=20.0)
            else:
                self.command_client.robot_command(RobotCommandBuilder.synchro_stand_command(), timeout=1.0)
        except sdk_errors() as e:
            log.warning("stand command failed: %s", type(e).__name__)

    def close(self) -> None:
        """Stand, safe power off, return the lease, release the E-Stop endpoint, stop time sync."""
        from bosdyn.client.exceptions import Error as BosdynError

        if self._powered and not self.flags.kind == "lease":
            self.stand(blocking=False)
            try:
                self.robot.power_off(cut_immediately=False, timeout_sec=10, update_frequency=20.0)
            except sdk_errors() as e:  # LeaseNotOwnedByWallet too: the lease went meanwhile
                log.warning("safe power off failed: %s", type(e).__name__)
        self._powered = False
        if self._lease_keepalive is not None:
            self._lease_keepalive.shutdown()
            self._lease_keepalive = None
        if self._estop_keepalive is not None:
            self._estop_keepalive.shutdown()
            self._estop_keepalive = None
            try:
                self._estop_endpoint.deregister()
            except BosdynError as e:
                log.info("E-Stop deregister: %s", type(e).__name__)
        if self.robot is not None:
            if self.time_sync is not None and not self.time_sync.stopped:
                self.time_sync.stop()
            self.time_sync = None
            # leaving the Robot's context is the SDK's own teardown: it also stops the token
            # refresher thread, which shutdown() (channels only) leaves running
            self.robot.__exit__(None, None, None)
            self.robot.shutdown()
            self.robot = None
