"""Tripod runs under random foot force impulses (up to 30 N per axis, 0.2 s, every 2–4 s)."""

from __future__ import annotations

import pytest

from cli.control_cmd import control_bench
from pedipush.config import load_config


def _check(runs: int) -> None:
    res = control_bench(load_config(), runs, seed=0)
    print(f"\ncontrol bench: {res}")
    assert res["falls"] == 0 and res["clean_falls"] == 0
    assert res["tracking_rms_m"] <= 0.02
    assert res["max_tilt_deg"] < 10.0
    # tick time is asserted in test_model_based (policy + estimator alone); here it includes the
    # sim harness (two SimRobot.read_state calls per tick) and is printed only
    assert res["impulses"] >= runs  # the disturbances really happened


def test_disturbed_runs_sample() -> None:
    _check(2)


@pytest.mark.slow
def test_disturbed_runs_100() -> None:
    _check(100)
