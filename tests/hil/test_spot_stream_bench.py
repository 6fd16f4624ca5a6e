"""``pedipush bench spot-stream``'s harness: the driver streams a hold to an in-process fake Spot."""

from __future__ import annotations

import os

from cli.bench.spot_stream import run_stream_bench
from drivers.spot.session import PASSWORD_ENV, USER_ENV


def test_stream_bench_reports_a_clean_short_run() -> None:
    saved = {k: os.environ.get(k) for k in (USER_ENV, PASSWORD_ENV)}
    figures = run_stream_bench(1.0, 50.0)
    assert figures["plant"] == "hal fake" and figures["stopped_by"] == "-"
    assert figures["submitted_per_s"] > 0 and figures["acknowledged"] > 0
    assert figures["applied_at_robot"] > 0 and figures["not_acknowledged"] == 0
    assert {k: os.environ.get(k) for k in (USER_ENV, PASSWORD_ENV)} == saved  # credentials put back
