"""End-to-end dry runs in the sim: perceive → plan → push (Algorithm 1) → climb, judged on ground truth."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest

from pedipush.config import SCENES_DIR
from pedipush.eval.runner import SUMMARY_SCHEMA, Trial, TrialSpec, run_trial

SUMMARY = jsonschema.Draft202012Validator(json.loads(SUMMARY_SCHEMA.read_text()))

DRY_RUN_KEYS = {"scene", "success", "objects", "climbed", "sim_time_s", "wall_time_s", "rates"}
OBJECT_KEYS = {
    "index",
    "kind",
    "outcome",
    "pushes",
    "prediction_errors_m",
    "final_true_center",
    "final_tracked_center",
    "identity_kept",
}


def _report(summary: dict) -> str:
    rows = [
        f"{o['kind']}: {o['outcome']} (expected {o['expected']}), pushes {o['pushes']}, "
        f"prediction errors {o['prediction_errors_m']}, tracking error {o['final_tracking_error_m']}, "
        f"{o['executor_reason']}"
        for o in summary["objects"]
    ]
    return f"{summary['scene']} success={summary['success']} climbed={summary['climbed']}: " + "; ".join(rows)


def test_default_scene_dry_run_clears_the_box_and_climbs(tmp_path: Path) -> None:
    summary = run_trial(TrialSpec(None, out_dir=tmp_path / "run"))
    print(_report(summary))
    SUMMARY.validate(summary)
    assert DRY_RUN_KEYS <= set(summary)
    assert OBJECT_KEYS <= set(summary["objects"][0])
    box = summary["objects"][0]
    assert box["outcome"] == "cleared", box
    assert box["identity_kept"] and box["tracked_id"] == 1  # tracked under its first id
    assert box["final_tracking_error_m"] <= 0.10
    assert box["pushes"] >= 1 and len(box["prediction_errors_m"]) >= 1
    assert len(box["ground_truth_errors_m"]) == box["pushes"]  # one per push, at its end
    assert all(e <= 0.10 for e in box["ground_truth_errors_m"]), box["ground_truth_errors_m"]
    assert summary["climbed"] and summary["expect_climb"] and summary["success"]
    assert summary["mode"] == "closed-loop" and summary["seed"] == 1 and summary["falls"] == 0
    assert summary["rates"]["control"]["calls"] > 0 and "p99_ms" in summary["rates"]["perception"]
    run = tmp_path / "run"
    recorded = json.loads((run / "summary.json").read_text())
    SUMMARY.validate(recorded)
    assert recorded["success"] is True
    events = [json.loads(line) for line in (run / "events.jsonl").read_text().splitlines()]
    assert any(e["kind"] == "phase" and e["target"] == "push" for e in events)
    assert all(e["reason"] for e in events if e["kind"] == "phase")  # every transition says why
    names = sorted(p.name for p in (run / "snapshots").glob("*.png"))
    for moment in ("before_push", "predicted_during_push", "after_visual_update"):
        assert any(moment in n for n in names), names
    assert (run / "run.rrd").stat().st_size > 10_000


def _last_phase_reason(run_dir: Path) -> str:
    events = [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]
    return [e for e in events if e["kind"] == "phase"][-1]["reason"]


#: shipped scenes issue 15 wants cleared in every seed that do not yet: the measured miss (slow
#: suite's trials through ``pedipush eval configs/scenes/*.yaml --trials 3``, docs/results/dev-s20)
OPEN_CRATE_MISS = "issue 15: open-crate succeeds in 1 of 3 seeds (the crate lost after a push, or a partial push)"
STEEP_BOX_MISS = (
    "issue 15: steep-rock-box's box is cleared in 0 of 3 seeds: with the rock static on tread 1 no stance "
    "reaches the box's push (every stance's footholds blocked); so since session 18 at least"
)


@pytest.mark.slow
@pytest.mark.parametrize(
    "scene",
    [
        "default",
        "walled-box-can",
        "wall-left-frame",
        pytest.param("open-crate", marks=pytest.mark.xfail(strict=True, reason=OPEN_CRATE_MISS)),
    ],
)
def test_movable_scenes_succeed_in_every_one_of_three_seeds(scene: str, tmp_path: Path) -> None:
    """Acceptance (issue 15): each shipped scene with movable objects succeeds (every object at the
    edge or off the stairs, tracked under its first id, and the robot climbs) in every one of 3
    seeds, and no seed's run fails (no fall, no crash)."""
    outcomes = []
    for trial in range(3):
        s = run_trial(TrialSpec(SCENES_DIR / f"{scene}.yaml", trial, out_dir=tmp_path / str(trial), rerun=False))
        print(f"trial {trial}: " + _report(s))
        SUMMARY.validate(s)
        assert not s["failure"], s["failure"]  # the run itself never fails (no fall, no crash)
        outcomes.append(bool(s["success"] and s["climbed"]))
    assert all(outcomes), outcomes


@pytest.fixture(scope="module")
def steep_rock_box(tmp_path_factory: pytest.TempPathFactory) -> list[tuple[dict, Path]]:
    """steep-rock-box's 3 seeds, run once for the tests below: (summary, run directory)."""
    out = []
    for trial in range(3):
        run_dir = tmp_path_factory.mktemp("steep") / str(trial)
        s = run_trial(TrialSpec(SCENES_DIR / "steep-rock-box.yaml", trial, out_dir=run_dir, rerun=False))
        print(f"trial {trial}: " + _report(s))
        out.append((s, run_dir))
    return out


@pytest.mark.slow
def test_heavy_rock_is_marked_static_in_every_seed(steep_rock_box: list[tuple[dict, Path]]) -> None:
    """Acceptance: the rock is marked static after the stall window in every seed, the run reports
    both objects, and no run fails."""
    for s, _ in steep_rock_box:
        assert not s["failure"], s["failure"]
        by_kind = {o["kind"]: o for o in s["objects"]}
        assert set(by_kind) == {"rock", "box"}  # both reported
        rock = by_kind["rock"]
        assert rock["outcome"] == "marked_static" and "stalled" in rock["executor_reason"], rock
        assert rock["pushes"] >= 1


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=STEEP_BOX_MISS)
def test_beside_the_heavy_rock_the_box_is_cleared_in_every_seed(steep_rock_box: list[tuple[dict, Path]]) -> None:
    """Acceptance (issue 15): the movable box is cleared in every seed. With the rock static on tread
    1 and the box against the wall on tread 2 no corridor is left for the robot, so it does not
    climb and says why."""
    for s, run_dir in steep_rock_box:
        box = next(o for o in s["objects"] if o["kind"] == "box")
        assert box["outcome"] == "cleared" and box["success"] and s["success"], box
        assert not s["climbed"] and "not climbing" in _last_phase_reason(run_dir)


@pytest.mark.slow
def test_open_loop_baseline_runs_and_reports_prediction_errors(tmp_path: Path) -> None:
    """The open-loop baseline runs and reports its prediction: against the sim's truth at the end
    of every push, and against the next visual update when there is one. At 97663a9 and at
    871f4c2 the default scene's baseline pushed the box off the open edge in its one push, never
    to be seen again (ground-truth error 0.10 m, no visual update): the visual error is asked only
    per re-detection, the ground-truth one for every push."""
    s = run_trial(TrialSpec(None, overrides=("tracking.predictor=open_loop",), out_dir=tmp_path, rerun=False))
    assert s["mode"] == "open-loop"
    print(_report(s))
    box = s["objects"][0]
    assert box["pushes"] >= 1
    assert len(box["ground_truth_errors_m"]) == box["pushes"]  # one per push, at its end
    assert len(box["prediction_errors_m"]) <= box["pushes"]  # one per push seen again


@pytest.mark.slow
def test_partial_push_triggers_a_retry_and_still_clears(tmp_path: Path) -> None:
    """Test hook: the box's friction jumps to 3.0 and its mass (and inertia) to 2.5 times part-way
    through the first push (it stops under the foot: at friction 3.0 alone the foot's bounded push
    still slid the 1.5 kg box on; friction 8.0 tipped it over), and both are restored once the foot
    has retreated."""
    import numpy as np

    from pedipush.planning.executor import Phase

    trial = Trial(TrialSpec(None, out_dir=tmp_path, rerun=False))
    session = trial.session
    assert session is not None
    model = trial.backend.handle.world.model  # the test hook: the sim's model (ground-truth side)
    body = model.body("object_0").id
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]
    mu0 = model.geom_friction[geoms, 0].copy()
    mass0, inertia0 = float(model.body_mass[body]), model.body_inertia[body].copy()
    state = {"raised": False, "restored": False}
    after = session._after_tick

    def hook(now_s: float) -> None:
        ex = session.executor
        if ex.phase is Phase.PUSH and not state["raised"] and ex.records and ex.records[0].pushes == 1:
            seg = ex.segment
            if seg is not None and now_s - ex.transitions[-1].t_s > 0.4 * seg.push.duration_s:
                model.geom_friction[geoms, 0] = 3.0
                model.body_mass[body], model.body_inertia[body] = 2.5 * mass0, 2.5 * inertia0
                state["raised"] = True
        if state["raised"] and not state["restored"] and ex.phase is Phase.STAND_DOWN:
            model.geom_friction[geoms, 0] = mu0
            model.body_mass[body], model.body_inertia[body] = mass0, inertia0
            state["restored"] = True
        after(now_s)

    session._after_tick = hook  # type: ignore[method-assign]
    with trial:
        objs = trial.run()["objects"]
    print(objs, [t.reason for t in session.executor.transitions if "partial" in t.reason])
    assert state["raised"] and state["restored"]
    rec = session.executor.records[0]
    assert rec.retries >= 1, "the partial push must take the retry path"
    assert any("partial push" in t.reason for t in session.executor.transitions)
    assert objs[0]["outcome"] == "cleared" and objs[0]["identity_kept"]
    assert np.all(model.geom_friction[geoms, 0] == mu0) and model.body_mass[body] == mass0
    assert np.all(model.body_inertia[body] == inertia0)
