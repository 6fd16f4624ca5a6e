"""The whole runtime (perception → tracking → executor → control) on the in-memory fake backend."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

from typer.testing import CliRunner

from cli.main import app
from hal.fake import open_fake_backend
from pedipush.config import load_config
from pedipush.runtime.session import PushSession, RunOptions
from pedipush.scene import CameraSpec

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "perception"))
from synthetic_stairs import cloud, staircase


def frames(n: int = 400):
    base = cloud(staircase(yaw=0.0, origin=(1.2, 0.0), width=1.2, steps=4))
    return [dataclasses.replace(base, stamp_s=round(0.1 * k, 3)) for k in range(n)]


def test_empty_staircase_plans_no_push_and_climbs(tmp_path: Path) -> None:
    cfg = load_config(overrides=["backend=fake"])
    backend = open_fake_backend(cfg, frames=frames())
    session = PushSession(
        cfg,
        backend.robot,
        backend.camera,
        backend.clock,
        CameraSpec(),
        RunOptions(out_dir=tmp_path, timeout_s=60, rerun=False),
    )
    result = session.run()
    assert result.success_run and result.climbed, result.failure
    assert session.world.staircase() is not None
    assert result.records == []  # nothing in the corridor
    robot = backend.robot
    assert "enter_joint_control" in robot.events and any(e.startswith("walk") for e in robot.events)
    assert len(robot.commands) > 0 and all(c.is_finite() for c in robot.commands)
    assert result.rates["control"]["calls"] > 0 and result.rates["perception"]["calls"] > 0
    session.close({"success": True})
    assert (tmp_path / "events.jsonl").read_text().count('"phase"') >= 2


def test_blocked_climb_ends_the_run_cleanly(tmp_path: Path) -> None:
    cfg = load_config(overrides=["backend=fake"])
    backend = open_fake_backend(cfg, frames=frames())
    backend.handle.walk_fails = "BLOCKED: obstacle in the way"
    session = PushSession(
        cfg, backend.robot, backend.camera, backend.clock, CameraSpec(), RunOptions(timeout_s=60, rerun=False)
    )
    result = session.run()
    assert not result.climbed and not result.failure  # the run ends, with the reason logged
    last = session.executor.transitions[-1]
    assert last.target.value == "done" and "climb failed: BLOCKED" in last.reason


def test_run_verb_on_fake_backend_exits_1_with_one_json_summary(tmp_path: Path) -> None:
    """The CLI surface: --json prints exactly one object; a failed run exits 1 (behaviour: test_runner)."""
    res = CliRunner().invoke(
        app, ["run", "--robot", "fake", "--out", str(tmp_path), "--json", "--set", "eval.trial_timeout_s=3"]
    )
    assert res.exit_code == 1
    lines = [ln for ln in res.stdout.splitlines() if ln.strip()]
    assert len(lines) == 1
    summary = json.loads(lines[0])
    assert summary["robot"] == "fake" and summary["success"] is False and "timed out" in summary["failure"]


def test_run_verb_spot_needs_a_hostname() -> None:
    res = CliRunner().invoke(app, ["run", "--robot", "spot"])
    assert res.exit_code == 2
    assert "--hostname is required" in res.output
