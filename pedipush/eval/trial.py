"""One trial's results from a finished PushSession and the simulator's ground truth."""

from __future__ import annotations

from typing import Any

from pedipush.eval.outcome import GroundTruth, Tolerances, match_initial, object_outcome
from pedipush.planning.executor import TaskRecord
from pedipush.runtime.session import RunResult
from pedipush.world.model import WorldModel


class IdentityMatcher:
    """Records which tracked id each scene object got when the plan was made."""

    def __init__(self, truth: GroundTruth) -> None:
        self.truth = truth
        self.ids: dict[int, int] = {}

    def __call__(self, world: WorldModel) -> None:
        self.ids = match_initial(world, self.truth.true_objects(), self.truth.odom_T_world())


def trial_objects(
    result: RunResult, truth: GroundTruth, ids: dict[int, int], tol: Tolerances
) -> list[dict[str, Any]]:
    """Per scene object: outcome, pushes, prediction errors, tracking error, identity."""
    by_object: dict[int, list[TaskRecord]] = {}
    for rec in result.records:
        by_object.setdefault(rec.task.object_id, []).append(rec)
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
        row["executor_reason"] = (
            recs[-1].reason if recs else ("not in the task plan" if oid else "never detected")
        )
        if not recs and row["outcome"] == "not_cleared" and row["expected"] == "cleared":
            row["outcome"] = "skipped"
            row["success"] = False
        out.append(row)
    return out


def trial_summary(scene: str, result: RunResult, objects: list[dict[str, Any]]) -> dict[str, Any]:
    """The dry run's JSON object (issue contract) plus a few extra keys."""
    return {
        "scene": scene,
        "success": all(o["success"] for o in objects) and not result.failure,
        "objects": objects,
        "climbed": result.climbed,
        "failure": result.failure or None,
        "sim_time_s": round(result.sim_time_s, 3),
        "wall_time_s": round(result.wall_time_s, 3),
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
        "perception_errors": result.perception_errors,
        "out_dir": str(result.out_dir) if result.out_dir else None,
    }
