"""One trial's results from a finished PushSession: judged on ground truth (sim) or from the world model."""

from __future__ import annotations

from typing import Any

import numpy as np

from pedipush.eval.metrics import LEFT_BY_PLAN
from pedipush.eval.outcome import GroundTruth, Tolerances, match_initial, object_outcome, to_world
from pedipush.planning.executor_types import Phase, TaskOutcome, TaskRecord, Transition
from pedipush.runtime.session import RunResult
from pedipush.world.model import WorldModel
from pedipush.world.objects import Movability, ObjectStatus

#: the summary's ``mode`` for each ``tracking.predictor``
MODES = {"proprioceptive": "closed-loop", "open_loop": "open-loop"}


class IdentityMatcher:
    """Records which tracked id each scene object got when the plan was made."""

    def __init__(self, truth: GroundTruth) -> None:
        self.truth = truth
        self.ids: dict[int, int] = {}

    def __call__(self, world: WorldModel) -> None:
        self.ids = match_initial(world, self.truth.true_objects(), self.truth.odom_T_world())


class Judge:
    """Judges one sim trial on ground truth: matches the scene's objects to tracked ids when the plan
    is made, measures each push's prediction against the true pose when the push ends (the foot is
    back: the executor closes the push then) and rates every object at the end (shared/SCENES.md).
    """

    def __init__(self, truth: GroundTruth, tol: Tolerances) -> None:
        self.truth, self.tol = truth, tol
        self.matcher = IdentityMatcher(truth)
        self.ground_truth_errors_m: dict[int, list[float]] = {}  # tracked id → one error per push

    def on_plan(self, world: WorldModel) -> None:
        self.matcher(world)

    def on_transition(self, tr: Transition, world: WorldModel) -> None:
        """At a push's end (retreat → stand down): predicted box centre vs the true object centre."""
        oid = tr.object_id
        if tr.source is not Phase.RETREAT or tr.target is not Phase.STAND_DOWN or oid is None or oid not in world:
            return
        index = next((i for i, t in self.matcher.ids.items() if t == oid), None)
        true = {t.index: t for t in self.truth.true_objects()}.get(index) if index is not None else None
        if true is None:
            return  # not a scene object (a spurious track the plan still acted on)
        obj = world.get(oid)
        predicted = to_world(self.truth.odom_T_world(), (obj.predicted_box or obj.box).center)
        err = float(np.linalg.norm(predicted - true.box.center))
        self.ground_truth_errors_m.setdefault(oid, []).append(round(err, 4))

    def objects(self, result: RunResult) -> list[dict[str, Any]]:
        rows = trial_objects(result, self.truth, self.matcher.ids, self.tol)
        for row in rows:
            oid = row["tracked_id"]
            row["ground_truth_errors_m"] = list(self.ground_truth_errors_m.get(oid, [])) if oid is not None else []
        return rows


def _records_by_object(result: RunResult) -> dict[int, list[TaskRecord]]:
    by_object: dict[int, list[TaskRecord]] = {}
    for rec in result.records:
        by_object.setdefault(rec.task.object_id, []).append(rec)
    return by_object


def trial_objects(result: RunResult, truth: GroundTruth, ids: dict[int, int], tol: Tolerances) -> list[dict[str, Any]]:
    """Per scene object: outcome, pushes, prediction errors, tracking error, identity."""
    by_object = _records_by_object(result)
    stairs = truth.true_staircase()
    odom_T_world = truth.odom_T_world()
    out = []
    for t in truth.true_objects():
        oid = ids.get(t.index)
        row = object_outcome(t, stairs, result.world, oid, odom_T_world, tol)
        recs = by_object.get(oid, []) if oid is not None else []
        row["pushes"] = sum(r.pushes for r in recs)
        row["prediction_errors_m"] = [round(e, 4) for r in recs for e in r.prediction_errors_m]
        row["executor_outcome"] = recs[-1].outcome.value if recs and recs[-1].outcome else None
        row["executor_reason"] = recs[-1].reason if recs else (LEFT_BY_PLAN if oid else "never detected")
        if not recs and result.climbed and row["identity_kept"] and t.untouched():
            # outside the climb corridor and left alone (shared/SCENES.md): a success when the
            # world model knows it and the robot climbed past it without touching it
            row["outcome"] = "left"
            row["success"] = True
        elif not recs and row["outcome"] == "not_cleared" and row["expected"] == "cleared":
            row["outcome"] = "skipped"
            row["success"] = False
        out.append(row)
    return out


def _center(box: Any) -> list[float] | None:
    return None if box is None else [round(float(v), 4) for v in box.center]


def world_objects(result: RunResult) -> list[dict[str, Any]]:
    """Per tracked object, what the robot itself knows (no ground truth: a real robot).

    The outcome is the world model's and the executor's word; ``expected``, ``success``,
    ``identity_kept`` and the tracking error are unknown (None).
    """
    by_object = _records_by_object(result)
    out = []
    for index, o in enumerate(result.world.objects()):
        recs = by_object.get(o.id, [])
        last = recs[-1].outcome if recs else None
        if o.movability is Movability.STATIC:
            outcome = "marked_static"
        elif o.status is ObjectStatus.LOST:
            outcome = "lost"
        elif o.status is ObjectStatus.OFF_STAIRCASE or last is TaskOutcome.CLEARED:
            outcome = "cleared"
        else:
            outcome = "not_cleared" if recs else "left"
        initial = result.initial_ids.get(o.id)
        out.append(
            {
                "index": index,
                "kind": None,
                "mass_kg": None,
                "outcome": outcome,
                "expected": None,
                "success": None,
                "pushes": sum(r.pushes for r in recs),
                "prediction_errors_m": [round(e, 4) for r in recs for e in r.prediction_errors_m],
                "ground_truth_errors_m": [],
                "final_tracking_error_m": None,
                "identity_kept": None,
                "tracked_id": o.id,
                "id": o.id,
                "center": _center(o.box),
                "predicted_center": _center(o.predicted_box),
                "initial_center": _center(initial),  # when the plan was made
                "movability": o.movability.value,
                "status": o.status.value,
                "executor_outcome": last.value if last else None,
                "executor_reason": recs[-1].reason if recs else LEFT_BY_PLAN,
            }
        )
    return out


def trial_summary(
    scene: str | None,
    result: RunResult,
    objects: list[dict[str, Any]],
    *,
    robot: str = "sim",
    trial: int = 0,
    seed: int | None = None,
    predictor: str = "proprioceptive",
    expect_climb: bool = True,
) -> dict[str, Any]:
    """One trial's summary: every key of a results.json trial entry (shared/SCENES.md) plus extras
    (schema: pedipush/eval/schemas/summary.schema.json).

    ``success`` is every object's success (unknown ones, None, do not count against it), the climb
    as expected (``climbed == expect_climb``) and no run failure.
    """
    known = [o["success"] for o in objects if o["success"] is not None]
    return {
        "scene": scene,
        "trial": trial,
        "seed": seed,
        "mode": MODES[predictor],
        "robot": robot,
        "success": all(known) and result.climbed == expect_climb and not result.failure,
        "objects": objects,
        "climbed": result.climbed,
        "expect_climb": expect_climb,
        "falls": result.falls,
        "failure": result.failure or None,
        "sim_time_s": round(result.sim_time_s, 3),
        "wall_time_s": round(result.wall_time_s, 3),
        "perception_errors": result.perception_errors,
        "tasks": [
            {
                "object": r.task.object_id,
                "direction": r.task.direction.value,
                "outcome": r.outcome.value if r.outcome else None,
                "reason": r.reason,
                "pushes": r.pushes,
                "retries": r.retries,
                "raises": r.raises,
                "prediction_errors_m": [round(e, 4) for e in r.prediction_errors_m],
            }
            for r in result.records
        ],
        "rates": {
            k: {
                "p99_ms": v["p99_ms"],
                "overruns": v["overruns"],
                "calls": v["calls"],
                "mean_ms": v["mean_ms"],
                "max_ms": v["max_ms"],
            }
            for k, v in result.rates.items()
        },
        "out_dir": str(result.out_dir) if result.out_dir else None,
    }
