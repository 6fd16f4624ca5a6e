"""``pedipush bench tracking --json`` prints the documented object."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from cli.main import app


def test_bench_tracking_json() -> None:
    res = CliRunner().invoke(app, ["bench", "tracking", "--json", "--cycles", "10", "--points", "500"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert set(out["update_ms"]) == {"p50", "p95", "max"}
    assert 0 < out["update_ms"]["p50"] <= out["update_ms"]["p95"] <= out["update_ms"]["max"]
    assert out["objects"] == 5 and out["points_per_object"] == 500 and out["ids_kept"] is True


def test_bench_tracking_bad_override_is_one_line() -> None:
    res = CliRunner().invoke(app, ["bench", "tracking", "--set", "tracking.predictor=nope"])
    assert res.exit_code == 2 and "tracking.predictor" in res.output
