"""The one trial runner: config layering, user errors, the robot path (no ground truth) and the judge."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest

from pedipush.config import DEFAULT_SCENE, SCENES_DIR, ConfigError, load_scene
from pedipush.eval.outcome import Tolerances, TrueObject
from pedipush.eval.runner import SUMMARY_SCHEMA, Trial, TrialSpec, run_trial, trial_config, trial_name
from pedipush.eval.trial import Judge, trial_objects, trial_summary, world_objects
from pedipush.planning.executor_types import Phase, TaskOutcome, TaskRecord, Transition
from pedipush.planning.task_plan import PushTask
from pedipush.runtime.session import RunResult
from pedipush.world.geometry import OrientedBox
from pedipush.world.model import WorldModel
from pedipush.world.objects import Movability, PushDirection
from pedipush.world.staircase import Staircase

VALIDATOR = jsonschema.Draft202012Validator(json.loads(SUMMARY_SCHEMA.read_text()))


def test_config_layers_scene_trial_then_overrides(tmp_path: Path) -> None:
    odd = tmp_path / "it's a: scene.yaml"  # quotes and a colon survive as a path
    odd.write_text(DEFAULT_SCENE.read_text())
    cfg = trial_config(TrialSpec(odd, trial=3, overrides=("tracking.predictor=open_loop",)))
    assert cfg.sim.scene == odd and cfg.sim.trial == 3 and cfg.tracking.predictor == "open_loop"
    assert cfg.backend == "sim"
    assert trial_config(TrialSpec(None, trial=3, overrides=("sim.trial=5",))).sim.trial == 5  # --set wins
    extra = tmp_path / "extra.yaml"
    extra.write_text("eval:\n  trial_timeout_s: 7\n")
    assert trial_config(TrialSpec(None, config_files=(extra,))).eval.trial_timeout_s == 7
    assert trial_name(TrialSpec(SCENES_DIR / "open-crate.yaml")) == load_scene(SCENES_DIR / "open-crate.yaml").name
    assert trial_name(TrialSpec(None, robot="fake")) == "fake"


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        (TrialSpec(None, plan="1:up"), r"--plan: plan entry '1:up'"),
        (TrialSpec(None, robot="rover"), r"backend: got 'rover'"),
        (TrialSpec(None, overrides=("eval.trial_timeout_s=-1",)), r"eval\.trial_timeout_s"),
        (TrialSpec(Path("/nonexistent/scene.yaml")), r"/nonexistent/scene\.yaml: file not found"),
    ],
)
def test_user_errors_are_one_line_config_errors(spec: TrialSpec, match: str) -> None:
    with pytest.raises(ConfigError, match=match) as e:
        run_trial(spec)
    assert "\n" not in str(e.value)


def test_fake_robot_trial_has_no_judge_and_reports_the_world_model(tmp_path: Path) -> None:
    with Trial(TrialSpec(None, robot="fake", overrides=("eval.trial_timeout_s=2",), out_dir=tmp_path)) as trial:
        assert trial.judge is None and trial.seed is None
        summary = trial.run()
        robot = trial.backend.robot
    events = list(robot.events)  # type: ignore[attr-defined]
    VALIDATOR.validate(summary)
    assert summary["robot"] == "fake" and summary["scene"] is None and summary["objects"] == []
    assert summary["failure"] == "timed out after 2 s" and summary["success"] is False
    assert events[-2:] == ["safe_stop", "disconnect"]  # stopped, then closed with the trial
    assert json.loads((tmp_path / "summary.json").read_text())["failure"] == summary["failure"]
    assert not list((tmp_path / "snapshots").glob("*.png"))  # nothing planned: no snapshot


def _result(world: WorldModel, records: list[TaskRecord], climbed: bool = True, failure: str = "") -> RunResult:
    return RunResult(
        success_run=not failure,
        failure=failure,
        climbed=climbed,
        sim_time_s=10.0,
        wall_time_s=2.0,
        rates={},
        records=records,
        world=world,
    )


def _box(x: float, y: float) -> OrientedBox:
    return OrientedBox(np.array([x, y, 0.27]), np.array([0.3, 0.22, 0.2]), 0.0)


def test_world_objects_without_ground_truth() -> None:
    world = WorldModel()
    pushed = world.add_object(_box(1.3, 0.0), np.zeros((0, 3)), 0.0)
    rock = world.add_object(_box(1.6, 0.3), np.zeros((0, 3)), 0.0, Movability.STATIC)
    aside = world.add_object(_box(1.6, -0.5), np.zeros((0, 3)), 0.0)
    rec = TaskRecord(
        PushTask(pushed.id, PushDirection.LEFT, 0.4, "corridor"),
        TaskOutcome.CLEARED,
        "at the end",
        2,
        prediction_errors_m=[0.01, 0.02],
    )
    rows = {r["id"]: r for r in world_objects(_result(world, [rec]))}
    assert rows[pushed.id]["outcome"] == "cleared" and rows[pushed.id]["pushes"] == 2
    assert rows[pushed.id]["prediction_errors_m"] == [0.01, 0.02]
    assert rows[rock.id]["outcome"] == "marked_static" and rows[aside.id]["outcome"] == "left"
    assert all(r["success"] is None and r["expected"] is None for r in rows.values())
    summary = trial_summary(None, _result(world, [rec]), list(rows.values()), robot="spot")
    VALIDATOR.validate(summary)
    assert summary["success"]  # unknown object successes do not count against it
    assert not trial_summary(None, _result(world, [rec], climbed=False), [], robot="spot")["success"]


@pytest.mark.parametrize(
    ("climbed", "expect_climb", "ok", "failure", "success"),
    [
        (True, True, True, "", True),
        (False, True, True, "", False),  # the climb is part of success
        (False, False, True, "", True),  # a scene without a corridor: not climbing is right
        (True, False, True, "", False),
        (True, True, False, "", False),
        (True, True, True, "the robot fell", False),
    ],
)
def test_success_rule(climbed: bool, expect_climb: bool, ok: bool, failure: str, success: bool) -> None:
    objects = [{"success": ok}]
    s = trial_summary("s", _result(WorldModel(), [], climbed, failure), objects, expect_climb=expect_climb)
    assert s["success"] is success


class _Truth:
    """Ground truth for the judge without a simulator: one box that moves when told."""

    def __init__(self) -> None:
        self.center = np.array([1.3, 0.0, 0.27])

    def true_objects(self) -> list[TrueObject]:
        return [
            TrueObject(0, "box", 1.5, OrientedBox(self.center.copy(), np.array([0.3, 0.22, 0.2]), 0.0), 1, "cleared")
        ]

    def true_staircase(self) -> Staircase:
        raise NotImplementedError  # not asked by on_plan / on_transition

    def odom_T_world(self) -> Any:
        return np.eye(4)


def test_judge_measures_each_push_at_its_end() -> None:
    truth = _Truth()
    judge = Judge(truth, Tolerances())
    world = WorldModel()
    obj = world.add_object(_box(1.32, 0.0), np.zeros((0, 3)), 0.0)
    judge.on_plan(world)
    assert judge.matcher.ids == {0: obj.id}
    judge.on_transition(Transition(5.0, Phase.APPROACH, Phase.PUSH, "push 1", obj.id), world)  # not an end
    truth.center = np.array([1.3, 0.2, 0.27])
    world.update_object(obj.id, "predicted", predicted_box=_box(1.3, 0.23))
    judge.on_transition(Transition(9.0, Phase.RETREAT, Phase.STAND_DOWN, "foot back", obj.id), world)
    assert judge.ground_truth_errors_m == {obj.id: [pytest.approx(0.03, abs=1e-4)]}


class _StairTruth(_Truth):
    """One box on tread 1 of a 1.2 m wide staircase, started at ``start``."""

    def __init__(self, start: np.ndarray) -> None:
        super().__init__()
        self.start = start

    def true_objects(self) -> list[TrueObject]:
        (o,) = super().true_objects()
        return [replace(o, start_center=self.start, start_yaw=0.0)]

    def true_staircase(self) -> Staircase:
        return Staircase(0, np.array([1.2, 0.0, -0.01]), 0.0, 0.18, 0.3, 1.2, 3)  # tread 1 at 0.17 m


@pytest.mark.parametrize(
    ("moved_m", "climbed", "tracked_off_m", "outcome"),
    [
        (0.0, True, 0.02, "left"),  # outside the corridor, known, untouched, climbed past: a success
        (0.03, True, 0.02, "skipped"),  # something pushed it: not left alone
        (0.0, False, 0.02, "skipped"),  # no climb past it
        (0.0, True, 0.2, "lost"),  # the world model does not know where it is
    ],
)
def test_an_object_left_alone_is_a_success_only_untouched_known_and_passed(
    moved_m: float, climbed: bool, tracked_off_m: float, outcome: str
) -> None:
    truth = _StairTruth(np.array([1.3, -moved_m, 0.27]))
    world = WorldModel()
    obj = world.add_object(_box(1.3 + tracked_off_m, 0.0), np.zeros((0, 3)), 0.0)
    rows = trial_objects(_result(world, [], climbed), truth, {0: obj.id}, Tolerances())
    assert rows[0]["outcome"] == outcome and rows[0]["success"] is (outcome == "left")
