"""Body-lease keep-alive: retains the lease, tells a revocation from a network glitch."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

log = logging.getLogger(__name__)

#: How long retains may fail on transport errors (timeouts, UNAVAILABLE) before the lease counts
#: as lost. The robot itself drops a lease only after its own timeout without a retain (the fake's
#: LEASE_TIMEOUT_S is 3 s), so a shorter grace never hides a drop, and one lost packet is not a
#: revocation. A refusal by the robot (LeaseUseError: the lease is older, revoked, returned) is a
#: revocation at once, whatever the grace.
LEASE_RETAIN_GRACE_S = 2.0
#: RPC timeout of one retain: long enough for a loaded client or network (a retain answered late
#: is not a failure), short enough that a blackholed network uses up the grace in two attempts
LEASE_RETAIN_TIMEOUT_S = 1.0


class LeaseRetainer:
    """Retains the body lease every ``interval_s`` on its own thread (public LeaseClient API).

    ``on_lost(reason)`` is called once: at the first refusal by the robot, or when retains have
    failed on transport errors for ``grace_s``. Each retain has an RPC timeout of
    LEASE_RETAIN_TIMEOUT_S (so a blackholed network is noticed on time)."""

    def __init__(
        self,
        lease_client: Any,
        on_lost: Callable[[str], None],
        interval_s: float = 0.2,
        grace_s: float = LEASE_RETAIN_GRACE_S,
        resource: str = "body",
    ) -> None:
        self._client = lease_client
        self._on_lost = on_lost
        self.interval_s, self.grace_s, self.resource = interval_s, grace_s, resource
        self.last_ok_s = time.monotonic()
        self.transport_errors = 0  # retains that failed without the robot refusing them
        self.lost = ""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="spot-lease-retain", daemon=True)

    def start(self) -> None:
        self.last_ok_s = time.monotonic()
        self._thread.start()

    def _lose(self, reason: str) -> None:
        if not self.lost:
            self.lost = reason
            log.error("body lease: %s", reason)
            self._on_lost(reason)

    def _run(self) -> None:
        from bosdyn.client.exceptions import LeaseUseError, RpcError
        from bosdyn.client.lease import Error as LeaseError

        while not self._stop.wait(self.interval_s):
            try:
                lease = self._client.lease_wallet.get_lease(self.resource)
                self._client.retain_lease(lease, timeout=LEASE_RETAIN_TIMEOUT_S)
            except LeaseUseError as e:
                result = e.lease_use_result
                status = type(result).Status.Name(result.status) if result is not None else "?"
                owner = result.owner.client_name if result is not None else ""
                self._lose(
                    f"lease revoked: the robot refused the retain ({status}{f', now held by {owner}' if owner else ''})"
                )
                return
            except LeaseError as e:  # the wallet no longer holds it (NoSuchLease, not owned)
                owner = self._holder()
                self._lose(f"lease revoked ({type(e).__name__}{f', now held by {owner}' if owner else ''})")
                return
            except RpcError as e:
                self.transport_errors += 1
                silent = time.monotonic() - self.last_ok_s
                log.warning("lease retain failed (%s); no successful retain for %.2f s", type(e).__name__, silent)
                if silent > self.grace_s:
                    self._lose(
                        f"lease lost: no successful retain for {silent:.1f} s "
                        f"({type(e).__name__}; grace {self.grace_s:.1f} s)"
                    )
                    return
            else:
                self.last_ok_s = time.monotonic()

    def _holder(self) -> str:
        """The client now holding the resource, as the robot lists it ("" when unknown): the SDK's
        wallet drops a lease the robot refused to another call, so the retain alone cannot say."""
        from bosdyn.client.exceptions import Error as BosdynError

        try:
            rows = [r for r in self._client.list_leases(timeout=LEASE_RETAIN_TIMEOUT_S) if r.resource == self.resource]
        except BosdynError:
            return ""
        return rows[0].lease_owner.client_name if rows else ""

    def shutdown(self, return_lease: bool = True) -> None:
        """Stop retaining; return the lease when we still hold it."""
        from bosdyn.client.exceptions import Error as BosdynError
        from bosdyn.client.lease import Error as LeaseError

        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        if return_lease and not self.lost:
            try:
                self._client.return_lease(self._client.lease_wallet.get_lease(self.resource), timeout=2.0)
            except (BosdynError, LeaseError) as e:
                log.info("lease return: %s", type(e).__name__)
