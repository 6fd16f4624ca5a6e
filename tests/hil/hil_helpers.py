"""Shared helpers for the HIL tests (the driver pointed at an in-process fake Spot)."""

from __future__ import annotations

import numpy as np

from hal.clock import WallClock

TEST_PASSWORD = "s3cret-hil-Pa55word"


def make_robot(server: object, **kw: object) -> object:
    from drivers.spot.robot import SpotRobot
    from drivers.spot.session import SessionOptions, SpotSession

    addr = server.address  # type: ignore[attr-defined]
    session = SpotSession(SessionOptions(hostname=addr.host, port=addr.port, ca_cert=addr.ca_path,
                                         **kw))  # type: ignore[arg-type]
    lo = np.array([-0.785, -0.899, -2.793] * 4)
    hi = np.array([0.785, 2.295, -0.255] * 4)
    return SpotRobot(session, WallClock(), lo, hi)
