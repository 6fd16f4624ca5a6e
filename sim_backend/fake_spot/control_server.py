"""A fake Spot in its own process, driven by tests over stdin: ``python -m sim_backend.fake_spot.control_server``.

The runtime under test and the fake then have a GIL each (as a robot and its client have a
machine each). Credentials come from the BOSDYN_CLIENT_* environment. The first stdout line
is ``{"host": .., "port": .., "ca": ..}``; then each stdin line is one command answered by
one JSON line: ``revoke-lease``, ``estop``, ``truth`` (the sim's true object poses and
physical outcome, a test hook), ``stats`` (joint-stream counters, events), ``quit``.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)


def _answer(obj: dict[str, Any]) -> None:
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


def _command(server: Any, line: str) -> dict[str, Any]:
    core = server.core
    cmd = line.strip()
    if cmd == "revoke-lease":
        core.revoke_lease("tablet")
        return {"ok": True}
    if cmd == "estop":
        core.trigger_estop("test operator pressed E-Stop")
        return {"ok": True}
    if cmd == "truth":
        return {"ok": True, "objects": server.object_truth()}
    if cmd == "stats":
        with core.lock:
            s = core.stats
            events = [e[1] for e in core.events]
            stats = {"messages": s.messages, "applied": s.applied, "expired": s.expired,
                     "invalid": s.invalid, "while_unsynced": s.while_unsynced, "streams": s.streams,
                     "max_receive_gap_ms": round(s.max_receive_gap_s * 1e3, 1)}
        return {"ok": True, "joint_stream": stats, "events": events, "motors_on": core.motors_on}
    return {"ok": False, "error": f"unknown command {cmd!r}"}


def main(argv: list[str] | None = None) -> int:
    from sim_backend.fake_spot.server import DEFAULT_USERNAME, FakeSpotServer, open_plant

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scene", type=Path, default=None)
    ap.add_argument("--log", type=Path, default=None, help="log file (INFO)")
    args = ap.parse_args(argv)
    if args.log is not None:
        logging.basicConfig(level=logging.INFO, filename=args.log, filemode="w",
                            format="%(asctime)s %(name)s %(levelname)s %(message)s")
    password = os.environ.get("BOSDYN_CLIENT_PASSWORD", "")
    if not password:
        sys.stderr.write("BOSDYN_CLIENT_PASSWORD must be set\n")
        return 2
    user = os.environ.get("BOSDYN_CLIENT_USERNAME") or DEFAULT_USERNAME
    server = FakeSpotServer(open_plant(args.scene), password=password, username=user)
    addr = server.start()
    try:
        _answer({"host": addr.host, "port": addr.port, "ca": str(addr.ca_path)})
        for line in sys.stdin:
            if line.strip() == "quit":
                break
            if line.strip():
                _answer(_command(server, line))
    finally:
        server.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
