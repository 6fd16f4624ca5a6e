"""Real-robot checks (deselected by default; run with -m hardware and PEDIPUSH_SPOT_HOST set)."""

from __future__ import annotations

import os

import pytest

pytestmark = pytest.mark.hardware


@pytest.fixture
def host() -> str:
    h = os.environ.get("PEDIPUSH_SPOT_HOST", "")
    if not h:
        pytest.skip("set PEDIPUSH_SPOT_HOST (and BOSDYN_CLIENT_USERNAME/PASSWORD) to run on a robot")
    return h


def test_real_robot_check_has_no_blockers(host: str) -> None:
    from drivers.spot.check import run_check
    from drivers.spot.session import SessionOptions

    rep = run_check(SessionOptions(hostname=host))
    print(rep.as_json())
    assert rep.serial and rep.software_version.startswith(("4.", "5."))
    assert rep.blockers == [], rep.blockers


def test_real_robot_state_stream_rate(host: str) -> None:
    import time

    import numpy as np

    from drivers.spot.robot import SpotRobot
    from drivers.spot.session import SessionOptions, SpotSession
    from hal.clock import WallClock

    lo, hi = np.array([-0.785, -0.899, -2.793] * 4), np.array([0.785, 2.295, -0.255] * 4)
    robot = SpotRobot(SpotSession(SessionOptions(hostname=host)), WallClock(), lo, hi)
    robot.connect()  # powers on and stands: only with the robot on flat ground and an operator
    try:
        time.sleep(1.0)
        assert robot.state is not None and robot.state.rate_hz() > 250
    finally:
        robot.disconnect()
