"""Metrics (Wilson interval, failure causes, summaries), results schema and the report, on synthetic entries."""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import jsonschema
import pytest

from pedipush.eval.campaign import (
    CampaignTrial,
    aborted_entry,
    build_campaign,
    finished_entries,
    load_campaign,
    results_document,
    save_campaign,
    trial_path,
    validate_results,
    write_outputs,
)
from pedipush.eval.metrics import FAILURE_CAUSES, object_cause, summarize, trial_cause, wilson_interval
from pedipush.eval.report import render_markdown

SCENE = Path(__file__).resolve().parents[3] / "configs" / "scenes" / "walled-box-can.yaml"


def _obj(index: int, kind: str, outcome: str, success: bool, **kw: Any) -> dict[str, Any]:
    o = {
        "index": index,
        "kind": kind,
        "mass_kg": 1.0,
        "outcome": outcome,
        "expected": "marked_static" if kind == "rock" else "cleared",
        "success": success,
        "pushes": 1,
        "prediction_errors_m": [0.05],
        "ground_truth_errors_m": [0.04],
        "final_tracking_error_m": 0.02,
        "identity_kept": True,
        "tracked_id": index + 1,
        "executor_outcome": outcome,
        "executor_reason": "",
    }
    o.update(kw)
    return o


def _entry(mode: str, objects: list[dict[str, Any]], trial: int = 0, **kw: Any) -> dict[str, Any]:
    e = {
        "scene": "s",
        "trial": trial,
        "seed": 7 + trial,
        "mode": mode,
        "robot": "sim",
        "objects": objects,
        "climbed": True,
        "expect_climb": True,
        "success": all(o["success"] for o in objects),
        "falls": 0,
        "sim_time_s": 50.0,
        "wall_time_s": 20.0,
        "failure": None,
        "perception_errors": 0,
        "rates": {},
        "out_dir": None,
        "tasks": [
            {
                "object": o["tracked_id"],
                "outcome": None,
                "reason": "",
                "pushes": 1,
                "retries": 1,
                "prediction_errors_m": [],
            }
            for o in objects
            if o["tracked_id"] is not None
        ],
    }
    e.update(kw)
    return e


def test_wilson_interval_matches_the_textbook_values() -> None:
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(0, 10)[1] == pytest.approx(0.2775, abs=1e-4)
    assert wilson_interval(10, 10)[1] == pytest.approx(1.0)
    assert wilson_interval(0, 0) == (0.0, 1.0)


@pytest.mark.parametrize(
    ("obj", "entry_kw", "cause"),
    [
        (dict(outcome="skipped", tracked_id=None, executor_reason="never detected"), {}, "perception miss"),
        (dict(outcome="lost", executor_outcome="lost", final_tracking_error_m=None), {}, "tracking lost after push"),
        (dict(outcome="lost", executor_outcome="cleared", final_tracking_error_m=0.3), {}, "box grew / wrong size"),
        (
            dict(
                outcome="lost",
                executor_outcome="not_cleared",
                final_tracking_error_m=0.02,
                executor_reason="no foot path: x",
            ),
            {},
            "planner: no stance / no foot path",
        ),
        (dict(outcome="lost", executor_outcome="cleared", final_tracking_error_m=0.02), {}, "tracking lost after push"),
        (
            dict(
                outcome="lost",
                executor_outcome="not_cleared",
                final_tracking_error_m=0.3,
                executor_reason="the robot fell",
            ),
            {"falls": 1, "failure": "the robot fell"},
            "fell",
        ),
        (dict(outcome="marked_static", executor_outcome="marked_static"), {}, "wrongly static"),
        (
            dict(outcome="not_cleared", executor_reason="no foot path: goal in collision"),
            {},
            "planner: no stance / no foot path",
        ),
        (dict(outcome="not_cleared", executor_reason="walk failed: blocked"), {}, "walk blocked"),
        (
            dict(outcome="not_cleared", executor_reason="approach aborted: the leg touched something 15 cm before"),
            {},
            "leg caught on approach",
        ),
        (dict(outcome="not_cleared", executor_reason="partial push: 0.1 of 0.4 m after 2 retries"), {}, "partial push"),
        (dict(outcome="not_cleared"), {"falls": 1, "failure": "the robot fell"}, "fell"),
        (dict(outcome="not_cleared"), {"failure": "timed out after 400 s"}, "timeout"),
        (dict(outcome="not_cleared"), {"failure": "crash: RuntimeError: x"}, "crash"),
        (
            dict(outcome="not_cleared", executor_outcome="cleared", final_tracking_error_m=0.2),
            {},
            "box grew / wrong size",
        ),
        (dict(outcome="not_cleared", executor_outcome="cleared"), {}, "stopped short of the edge"),
    ],
)
def test_each_failed_object_gets_one_documented_cause(
    obj: dict[str, Any], entry_kw: dict[str, Any], cause: str
) -> None:
    o = _obj(0, "box", success=False, **obj)
    e = _entry("closed-loop", [o], **entry_kw)
    assert object_cause(o, e) == cause
    assert trial_cause(e) == cause
    assert cause in FAILURE_CAUSES


def test_static_check_and_climb_causes() -> None:
    rock = _obj(0, "rock", "cleared", False)
    assert object_cause(rock, _entry("closed-loop", [rock])) == "not marked static"
    ok = _obj(0, "box", "cleared", True)
    e = _entry("closed-loop", [ok], climbed=False, success=False)
    assert object_cause(ok, e) is None
    assert trial_cause(e) == "climb failed"
    assert trial_cause(_entry("closed-loop", [ok])) is None
    # an object the plan left in place fails only with the climb past it: not a perception miss,
    # and another object's failure is the trial's cause
    left = _obj(0, "can", "skipped", False, tracked_id=3, executor_reason="not in the task plan")
    caught = _obj(1, "box", "not_cleared", False, executor_reason="approach aborted: the leg touched something")
    e = _entry("closed-loop", [left, caught], climbed=False, success=False)
    assert object_cause(left, e) == "climb failed"
    assert trial_cause(e) == "leg caught on approach"
    assert trial_cause(_entry("closed-loop", [left], climbed=False, success=False)) == "climb failed"


def _entries() -> list[dict[str, Any]]:
    cl = [
        _entry("closed-loop", [_obj(0, "box", "cleared", True, prediction_errors_m=[0.02, 0.04])], trial=k)
        for k in range(4)
    ]
    cl.append(
        _entry(
            "closed-loop",
            [_obj(0, "box", "lost", False, executor_outcome="lost", final_tracking_error_m=None)],
            trial=4,
        )
    )
    ol = [
        _entry(
            "open-loop",
            [
                _obj(
                    0,
                    "box",
                    "lost",
                    False,
                    executor_outcome="lost",
                    final_tracking_error_m=None,
                    prediction_errors_m=[0.3],
                )
            ],
            trial=k,
        )
        for k in range(3)
    ]
    ol.append(_entry("open-loop", [_obj(0, "can", "cleared", True)], trial=3))
    return cl + ol


def test_summary_per_mode_and_kind() -> None:
    res = summarize(_entries())
    box = res["summary"]["closed-loop"]["box"]
    assert box["trials"] == 5 and box["successes"] == 4 and box["success_rate"] == 0.8
    assert box["success_ci95"] == [round(v, 4) for v in wilson_interval(4, 5)]
    pe = box["prediction_error_m"]
    assert pe["n"] == 9  # 4 trials × 2 pushes + 1
    assert pe["mean"] == pytest.approx((4 * 0.06 + 0.05) / 9, abs=1e-4)
    assert box["retries_mean"] == 1.0
    assert res["summary"]["open-loop"]["box"]["success_rate"] == 0.0
    assert res["summary"]["open-loop"]["can"]["trials"] == 1
    assert res["failure_causes"]["open-loop"] == {"tracking lost after push": {"objects": 3, "trials": 3}}
    assert res["trial_summary"]["closed-loop"]["trials"] == 5
    assert res["trial_summary"]["closed-loop"]["wall_time_s"]["mean"] == 20.0


def test_results_validate_and_a_broken_one_does_not(tmp_path: Path) -> None:
    entries = _entries()
    doc = results_document(entries)
    validate_results(doc)
    json.loads(json.dumps(doc))
    bad = json.loads(json.dumps(doc))
    bad["trials"][0]["objects"][0]["outcome"] = "vanished"
    with pytest.raises(jsonschema.ValidationError):
        validate_results(bad)
    bad = json.loads(json.dumps(doc))
    del bad["trials"][1]["climbed"]
    with pytest.raises(jsonschema.ValidationError):
        validate_results(bad)


def test_aborted_entries_validate_and_fail_every_object() -> None:
    t = CampaignTrial(str(SCENE), "walled-box-can", 2, "open-loop", ("sim.seed=100",))
    e = aborted_entry(t, "timeout: no result within the 60 s wall-clock limit", 61.0)
    assert e["seed"] == 102 and len(e["objects"]) == 2 and not any(o["success"] for o in e["objects"])
    validate_results(results_document([e]))
    assert summarize([e])["failure_causes"]["open-loop"]["timeout"] == {"objects": 2, "trials": 1}


def test_campaign_file_roundtrip_and_finished_entries(tmp_path: Path) -> None:
    c = build_campaign([SCENE], trials=2, modes=("closed-loop", "open-loop"), seed=5, overrides=["a.b=1"])
    assert len(c.trials) == 4
    assert len({t.id for t in c.trials}) == 4
    assert all(t.overrides[-1].startswith("tracking.predictor=") and "sim.seed=5" in t.overrides for t in c.trials)
    save_campaign(tmp_path, c)
    assert load_campaign(tmp_path) == c
    trial_path(tmp_path, c.trials[1]).write_text(json.dumps({"x": 1}))
    assert list(finished_entries(tmp_path, c)) == [c.trials[1].id]


def test_report_and_plots(tmp_path: Path) -> None:
    doc = write_outputs(tmp_path, _entries())
    for name in ("results.json", "report.md", "success_rate.png", "prediction_error.png", "failures.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    md = (tmp_path / "report.md").read_text()
    assert "| box | — | — | 80 % (4/5; " in md  # no published box success; ours with the interval
    assert "0.09 ± 0.04 | 0.26 ± 0.33" in md  # the paper's box prediction errors, both modes
    assert "| tracking lost after push | 1 | 3 | 1 | 3 |" in md
    assert render_markdown(doc) == md
    assert not math.isnan(doc["summary"]["closed-loop"]["box"]["prediction_error_m"]["mean"])


def test_a_trial_process_timeout_or_crash_is_that_trials_outcome(tmp_path: Path) -> None:
    from pedipush.eval.campaign import run_isolated

    slow = CampaignTrial(str(SCENE), "walled-box-can", 0, "closed-loop", ("tracking.predictor=proprioceptive",))
    t0 = time.monotonic()
    e = run_isolated(slow, timeout_s=1.0, log_file=tmp_path / "slow.log")
    assert time.monotonic() - t0 < 30  # killed at the limit, not run to its end
    assert e["failure"].startswith("timeout") and e["mode"] == "closed-loop" and e["sim_time_s"] is None
    assert [o["kind"] for o in e["objects"]] == ["can", "box"] and not e["success"]
    missing = replace(slow, scene=str(tmp_path / "nope.yaml"), scene_name="nope")
    c = run_isolated(missing, timeout_s=300.0, log_file=tmp_path / "crash.log")
    assert c["failure"].startswith("crash") and "nope.yaml" in c["failure"], c["failure"]
    validate_results(results_document([e, c]))
    assert trial_cause(e) == "timeout" and trial_cause(c) == "crash"
