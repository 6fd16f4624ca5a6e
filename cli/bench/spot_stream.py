"""Joint-stream benchmark (bench code, app layer): the unmodified driver against an in-process fake Spot."""

from __future__ import annotations

import logging
import os
import secrets
import time
from pathlib import Path
from typing import Any

import numpy as np

from drivers.spot.robot import SpotRobot
from drivers.spot.session import PASSWORD_ENV, USER_ENV, SessionOptions, SpotSession
from hal.clock import WallClock
from hal.errors import SafetyStopError
from hal.robot_description import robot_description
from hal.types import JointCommand
from sim_backend.fake_spot.server import DEFAULT_USERNAME, FakeSpotServer, open_plant

log = logging.getLogger(__name__)

#: N·m/rad and N·m·s/rad per leg (hx, hy, kn): the Spot SDK example's joint gains, stiffer than
#: the description's sim defaults; the bench streams a hold at these to load the stream as the SDK does
SDK_EXAMPLE_KP = (624.0, 936.0, 286.0)
SDK_EXAMPLE_KD = (5.2, 5.2, 2.04)


def run_stream_bench(seconds: float, rate_hz: float, scene: Path | None = None) -> dict[str, Any]:
    """Stream ``rate_hz`` commands for ``seconds``; returns rates, latency and loss figures."""
    password = secrets.token_urlsafe(12)
    saved = {k: os.environ.get(k) for k in (USER_ENV, PASSWORD_ENV)}
    os.environ[USER_ENV], os.environ[PASSWORD_ENV] = DEFAULT_USERNAME, password
    server = FakeSpotServer(open_plant(scene), password=password)
    addr = server.start()
    desc = robot_description()  # the joint limits the driver clamps to
    robot = SpotRobot(
        SpotSession(SessionOptions(addr.host, addr.port, addr.ca_path)), WallClock(), desc.joint_lower, desc.joint_upper
    )
    try:
        robot.connect()
        q = robot.read_state().joints.position.copy()
        kp, kd = np.array(SDK_EXAMPLE_KP * 4), np.array(SDK_EXAMPLE_KD * 4)
        robot.enter_joint_control()
        period = 1.0 / rate_hz
        t0 = time.monotonic()
        next_t, n, late, stopped = t0, 0, 0, ""
        while time.monotonic() - t0 < seconds:
            try:
                robot.send_joint_command(JointCommand(q, np.zeros(12), np.zeros(12), kp, kd))
            except SafetyStopError as e:  # report it: a stop is a result, not a crash
                stopped = f"{e} after {time.monotonic() - t0:.1f} s"
                break
            n += 1
            next_t += period
            d = next_t - time.monotonic()
            if d > 0:
                time.sleep(d)
            else:
                late += 1
        elapsed = time.monotonic() - t0
        time.sleep(0.05)
        rep = robot.stream_report()
        stats = server.core.stats
        rx = np.asarray(stats.receive_times_local_s)
        gaps = np.diff(rx) * 1000 if len(rx) > 2 else np.zeros(1)
        if not stopped:
            robot.exit_joint_control()
        return {
            "target_rate_hz": rate_hz,
            "seconds": round(elapsed, 2),
            "submitted_per_s": n / elapsed,
            "received_at_robot_per_s": stats.messages / elapsed,
            "applied_at_robot": stats.applied,
            "expired_at_robot": stats.expired,
            "latency_p50_ms": rep["p50_ms"],
            "latency_p99_ms": rep["p99_ms"],
            "latency_max_ms": rep["max_ms"],
            "acknowledged": rep["acked"],
            "superseded_before_report": rep["superseded"],
            "not_acknowledged": rep["not_acknowledged"],
            "queue_drops": rep["dropped_queue_full"],
            "robot_gap_p99_ms": float(np.percentile(gaps, 99)),
            "robot_gap_max_ms": float(gaps.max()),
            "producer_overruns": late,
            "plant": "sim" if scene is not None else "hal fake",
            "stopped_by": stopped or "-",
        }
    finally:
        robot.disconnect()
        server.stop()
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
