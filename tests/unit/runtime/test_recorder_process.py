"""RecorderProcess: same files as the Recorder, state copied at request time, nothing lost, clean shutdown."""

from __future__ import annotations

import json
import logging
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from test_perception_worker import _children

from hal.types import PointCloudFrame
from pedipush.runtime.recorder import Recorder
from pedipush.runtime.recorder_process import RecorderProcess
from pedipush.world import Movability, OrientedBox, Staircase, WorldModel


def _world() -> tuple[WorldModel, int, OrientedBox]:
    w = WorldModel()
    w.set_staircase(Staircase(1, np.array([1.0, 0.0, 0.0]), 0.2, 0.17, 0.3, 1.2, 4, wall_left=True))
    box = OrientedBox(np.array([1.15, 0.05, 0.27]), np.array([0.2, 0.25, 0.2]), 0.2)
    a = w.add_object(box, np.random.default_rng(0).normal(size=(300, 3)), 0.0)
    b = w.add_object(box.translated([0.3, -0.3, 0.17]), np.zeros((0, 3)), 0.0)
    w.set_movability(b.id, Movability.STATIC, "stalled")
    return w, a.id, box


def test_same_pictures_as_the_recorder_with_the_state_at_request_time(tmp_path: Path) -> None:
    w, a, box = _world()
    path = np.array([[1.0, 0.0, 0.3], [1.1, 0.2, 0.3]])
    sync = Recorder(tmp_path / "sync", rerun=False)
    want = sync.snapshot("before", w, initial={a: box}, foot_path=path, title="t")
    sync.finish({"ok": True})
    rp = RecorderProcess(tmp_path / "proc", rerun=True)
    t0 = time.perf_counter()
    got = rp.snapshot("before", w, initial={a: box}, foot_path=path, title="t")
    call_s = time.perf_counter() - t0
    w.update_object(a, "moved", predicted_box=box.translated([0.0, 0.4, 0.0]))  # after the request
    rp.event(0.0, "phase", source="start", target="align")
    rp.log_cloud(PointCloudFrame(0.1, np.random.default_rng(1).normal(size=(500, 3)), np.eye(4)))
    rp.log_world(0.1, w)
    rp.log_foot_path(0.1, path)
    rp.finish({"success": True})
    assert got.name == want.name == "001_before.png"
    # the child drew the world as it was when asked, pixel for pixel what the Recorder draws
    assert got.read_bytes() == want.read_bytes()
    assert call_s < 0.2, f"snapshot() took {call_s * 1e3:.0f} ms in the caller"
    assert json.loads((tmp_path / "proc" / "summary.json").read_text()) == {"success": True}
    assert json.loads((tmp_path / "proc" / "events.jsonl").read_text().splitlines()[0])["target"] == "align"
    assert (tmp_path / "proc" / "run.rrd").stat().st_size > 1000
    assert rp.pid not in _children()


def test_nothing_asked_for_is_lost_when_the_queue_is_full(tmp_path: Path) -> None:
    w, a, box = _world()
    rp = RecorderProcess(tmp_path, rerun=True, queue_size=4)
    paths = []
    for k in range(12):
        w.update_object(a, "step", predicted_box=box.translated([0.0, 0.02 * k, 0.0]))
        paths.append(rp.snapshot(f"s{k}", w))
        rp.log_cloud(PointCloudFrame(float(k), np.random.default_rng(k).normal(size=(2000, 3)), np.eye(4)))
        rp.log_world(float(k), w)
    rp.finish(None)
    assert [p.name for p in paths] == sorted(p.name for p in (tmp_path / "snapshots").iterdir())
    assert all(p.stat().st_size > 10_000 for p in paths)
    assert rp.dropped > 0  # stream logs gave way; the snapshots did not
    assert len({p.read_bytes() for p in paths}) == len(paths)  # each drawn from its own moment


def test_close_without_summary_and_idempotent(tmp_path: Path) -> None:
    before = _children()
    rp = RecorderProcess(tmp_path, rerun=False)
    pid = rp.pid
    assert pid in _children()
    rp.snapshot("only", _world()[0])
    rp.close()
    rp.close()
    assert (tmp_path / "snapshots" / "001_only.png").exists()
    assert not (tmp_path / "summary.json").exists()
    assert _children() <= before
    with pytest.raises(RuntimeError, match="finished"):
        rp.snapshot("late", _world()[0])


def test_dead_recorder_does_not_hang_the_end_of_the_run(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    rp = RecorderProcess(tmp_path, rerun=False, drain_timeout_s=3.0)
    time.sleep(0.5)
    os.kill(rp.pid, signal.SIGKILL)
    time.sleep(0.5)
    for k in range(3):
        rp.snapshot(f"s{k}", _world()[0])
    t0 = time.monotonic()
    with caplog.at_level(logging.ERROR):
        rp.finish({"success": False})
    assert time.monotonic() - t0 < 10
    assert "did not write everything" in caplog.text
    assert json.loads((tmp_path / "summary.json").read_text()) == {"success": False}
