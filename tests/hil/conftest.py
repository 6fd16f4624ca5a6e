"""Fixtures: an in-process fake Spot on an ephemeral 127.0.0.1 port and a driver connected to it."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from hil_helpers import TEST_PASSWORD, make_robot


@pytest.fixture
def fake_spot(monkeypatch: pytest.MonkeyPatch) -> Iterator[object]:
    from sim_backend.fake_spot.server import DEFAULT_USERNAME, FakeSpotServer, open_plant

    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", DEFAULT_USERNAME)
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", TEST_PASSWORD)
    server = FakeSpotServer(open_plant(), password=TEST_PASSWORD)
    server.start()
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture
def spot(fake_spot: object) -> Iterator[object]:
    robot = make_robot(fake_spot)
    robot.connect()  # type: ignore[attr-defined]
    try:
        yield robot
    finally:
        robot.disconnect()  # type: ignore[attr-defined]
