"""The fake judges joint-command expiry on the time it was running (its own stalls are excused)."""

from __future__ import annotations

import pytest

from hal.fake import open_fake_backend
from sim_backend.fake_spot.core import STALL_THRESHOLD_S, FakeSpotCore


@pytest.fixture
def core() -> FakeSpotCore:
    plant = open_fake_backend()
    plant.robot.connect()
    return FakeSpotCore(plant)


def test_expiry_is_strict_while_the_fake_runs(core: FakeSpotCore) -> None:
    now = core.robot_now_s()
    with core.lock:
        core._last_tick_robot_s = now  # the plant loop ticks on time
        assert not core.expired(now + 0.001, now)
        assert core.expired(now - 0.0005, now)  # no grace at all without a stall
    assert core.stats.stall_excused == 0


def test_a_stall_of_the_fake_is_not_charged_to_the_client(core: FakeSpotCore) -> None:
    core._note_tick(core._period + 0.060)  # the fake did not run for 60 ms, up to now
    now = core.robot_now_s()
    assert core.stats.fake_stalls == 1
    with core.lock:
        assert not core.expired(now - 0.040, now)  # it ran out inside the stall: excused
        assert core.expired(now - 0.080, now)  # it ran out 20 ms before the stall began
    assert core.stats.stall_excused == 1


def test_an_ongoing_stall_counts_before_the_loop_sees_it(core: FakeSpotCore) -> None:
    now = core.robot_now_s()
    with core.lock:
        core._last_tick_robot_s = now - 0.050  # the plant loop has not ticked for 50 ms
        assert not core.expired(now - 0.030, now)
        core._last_tick_robot_s = now - core._period - STALL_THRESHOLD_S / 2  # ordinary jitter
        assert core.expired(now - 0.001, now)
