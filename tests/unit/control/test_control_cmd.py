"""CLI: ``pedipush calibrate contact`` writes a threshold from the free-swing noise floor."""

from __future__ import annotations

import json
from pathlib import Path

import yaml
from typer.testing import CliRunner

from cli.main import app


def test_calibrate_contact_json_and_write(tmp_path: Path) -> None:
    out = tmp_path / "contact.yaml"
    res = CliRunner().invoke(app, ["calibrate", "contact", "--swings", "5", "--json", "--write", str(out)])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout.strip().splitlines()[-1])
    print(f"\ncalibration: {data}")
    assert data["samples"] > 100 and data["noise_p99_9_nm"] > 0
    assert data["threshold_nm"] >= data["noise_floor_factor"] * data["noise_p99_9_nm"] - 1e-9
    assert data["threshold_nm"] > data["noise_max_nm"]  # no false positives on the calibration swings
    written = yaml.safe_load(out.read_text())
    assert written["control"]["contact"]["threshold_nm"] == round(data["threshold_nm"], 4)


def test_bad_leg_is_one_line_error() -> None:
    res = CliRunner().invoke(app, ["calibrate", "contact", "--leg", "hl"])
    assert res.exit_code == 2
    assert "allowed: fl, fr" in res.output
