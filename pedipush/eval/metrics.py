"""Campaign metrics: success with Wilson intervals, prediction errors, trial figures, failure causes."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

from pedipush.config import EvalSettings

#: world-model centre vs true centre beyond this: the tracked box is off the object (eval default)
TRACKING_TOLERANCE_M = EvalSettings().tracking_tolerance_m
#: two-sided 95 % normal quantile (Wilson score interval)
Z95 = 1.959963984540054

#: Every failed object and every failed trial gets exactly one of these (README: "Failure causes").
#: The first ten are the issue's list; the last five name what none of them covers.
#: the executor reason of an object the task plan leaves where it is (outside the climb corridor)
LEFT_BY_PLAN = "not in the task plan"
FAILURE_CAUSES: tuple[str, ...] = (
    "perception miss",  # the object was never matched to a tracked object
    "tracking lost after push",  # lost its identity (not re-detected, or re-detected as another object)
    "box grew / wrong size",  # still tracked, but the world-model box is off the true object
    "wrongly static",  # a movable object marked static
    "planner: no stance / no foot path",  # no foot path or no primitive for the push
    "walk blocked",  # the local planner failed or timed out walking to the push stance
    "fell",  # the robot fell
    "climb failed",  # objects done (or left in place by the plan), but the robot did not climb when it should have
    "timeout",  # the sim trial timeout or the campaign's wall-clock limit
    "crash",  # the trial process raised or died
    "not marked static",  # an immovable object that was never marked static
    "partial push",  # pushes fell short after every retry
    "stopped short of the edge",  # the push reached its primitive's end, but that end is not the edge
    "leg caught on approach",  # the approach stopped: contact or a tilt before the foot reached the object
    "other",  # anything else (climbed where it should not, unexplained outcome)
)


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (0, 1 when n = 0)."""
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def mean_std(values: Iterable[float | None]) -> dict[str, float | int | None]:
    """Mean and sample standard deviation (ddof 1; 0 for one value) of the non-null values."""
    v = [float(x) for x in values if x is not None and not math.isnan(float(x))]
    if not v:
        return {"mean": None, "std": None, "n": 0}
    m = sum(v) / len(v)
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0
    return {"mean": round(m, 4), "std": round(sd, 4), "n": len(v)}


def _failure_text(entry: dict[str, Any]) -> str:
    return str(entry.get("failure") or "").lower()


def _trial_level_cause(entry: dict[str, Any]) -> str | None:
    """A cause that decides every undecided object of the trial (crash, timeout, fall)."""
    text = _failure_text(entry)
    if text.startswith("crash"):
        return "crash"
    if text.startswith("timeout") or "timed out" in text:
        return "timeout"
    if (entry.get("falls") or 0) > 0 or "fell" in text:
        return "fell"
    return None


def object_cause(obj: dict[str, Any], entry: dict[str, Any]) -> str | None:
    """The failure cause of one object of a trial entry; None when the object succeeded."""
    if obj.get("success") is not False:
        return None
    reason = str(obj.get("executor_reason") or "").lower()
    outcome, expected = obj.get("outcome"), obj.get("expected")
    if outcome == "skipped" and obj.get("tracked_id") is None:
        return _trial_level_cause(entry) or "perception miss"
    if outcome == "skipped" and reason == LEFT_BY_PLAN:
        # tracked, and left where it is by the plan: it succeeds once the robot climbs past it
        return _trial_level_cause(entry) or "climb failed"
    if reason == "the robot fell":
        return "fell"  # the fall ended this object's task (whatever its box says after)
    err = obj.get("final_tracking_error_m")
    if outcome == "lost":
        if obj.get("executor_outcome") == "lost" or err is None:
            return "tracking lost after push"
        if err > TRACKING_TOLERANCE_M:
            return "box grew / wrong size"
        # known within the tolerance, only unseen at the end: the reason its task ended with
        # decides (a planner failure, a partial push …), below
    if outcome == "marked_static" and expected != "marked_static":
        return "wrongly static"
    if expected == "marked_static" and outcome != "marked_static":
        return _trial_level_cause(entry) or "not marked static"
    trial_cause = _trial_level_cause(entry)
    if trial_cause is not None:
        return trial_cause
    if reason.startswith("no foot path") or ("primitive" in reason and reason.startswith("no ")):
        return "planner: no stance / no foot path"
    if reason.startswith("walk"):
        return "walk blocked"
    if reason.startswith("partial push"):
        return "partial push"
    if reason.startswith("approach aborted"):
        return "leg caught on approach"
    if outcome == "not_cleared" and obj.get("executor_outcome") == "cleared":
        # the executor finished the primitive, the true object is not at the edge: a box off the
        # true object (tracking error past the tolerance), else a primitive that ended early
        if err is not None and err > TRACKING_TOLERANCE_M:
            return "box grew / wrong size"
        return "stopped short of the edge"
    if outcome == "skipped":
        return "perception miss"
    if outcome == "lost":
        return "tracking lost after push"
    return "other"


def trial_cause(entry: dict[str, Any]) -> str | None:
    """The one failure cause of a trial: its own crash/timeout/fall, else its first failed object's,
    else a climb that did not happen; None for a successful trial."""
    if entry.get("success"):
        return None
    cause = _trial_level_cause(entry)
    if cause is not None:
        return cause
    causes = [c for c in (object_cause(obj, entry) for obj in entry.get("objects", [])) if c is not None]
    # an object left in place fails only because the robot did not climb past it: another
    # object's failure, if any, is why
    for c in causes:
        if c != "climb failed":
            return c
    if causes or (not entry.get("climbed") and entry.get("expect_climb", True)):
        return "climb failed"
    return "other"


def _retries(obj: dict[str, Any], entry: dict[str, Any]) -> int | None:
    """Retries of the tasks on this object (summary ``tasks``, keyed by tracked id); None when untracked."""
    oid = obj.get("tracked_id")
    if oid is None:
        return None
    return sum(int(t.get("retries") or 0) for t in entry.get("tasks", []) if t.get("object") == oid)


def kind_summary(objects: Sequence[tuple[dict[str, Any], dict[str, Any]]]) -> dict[str, Any]:
    """results.json ``summary[mode][kind]`` from (object, its trial entry) pairs of one kind."""
    n = len(objects)
    k = sum(1 for o, _ in objects if o.get("success"))
    lo, hi = wilson_interval(k, n)
    pred = [e for o, _ in objects for e in o.get("prediction_errors_m", [])]
    gt = [e for o, _ in objects for e in o.get("ground_truth_errors_m", [])]
    retries = [r for r in (_retries(o, e) for o, e in objects) if r is not None]
    return {
        "trials": n,
        "successes": k,
        "success_rate": round(k / n, 4) if n else None,
        "success_ci95": [round(lo, 4), round(hi, 4)],
        "prediction_error_m": mean_std(pred),
        "ground_truth_error_m": mean_std(gt),
        "final_tracking_error_m": mean_std(o.get("final_tracking_error_m") for o, _ in objects),
        "pushes_mean": round(sum(o.get("pushes", 0) for o, _ in objects) / n, 3) if n else None,
        "retries_mean": round(sum(retries) / len(retries), 3) if retries else None,
        "identity_kept_rate": round(sum(bool(o.get("identity_kept")) for o, _ in objects) / n, 4) if n else None,
    }


def trial_figures(entries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per-trial figures of one mode: success, pushes, retries, identity, falls, wall and sim time."""
    n = len(entries)
    k = sum(1 for e in entries if e.get("success"))
    lo, hi = wilson_interval(k, n)
    objs = [o for e in entries for o in e.get("objects", [])]
    retries = [r for r in (_retries(o, e) for e in entries for o in e.get("objects", [])) if r is not None]
    return {
        "trials": n,
        "successes": k,
        "success_rate": round(k / n, 4) if n else None,
        "success_ci95": [round(lo, 4), round(hi, 4)],
        "climbed": sum(1 for e in entries if e.get("climbed")),
        "falls": sum(int(e.get("falls") or 0) for e in entries),
        "pushes_per_trial": mean_std(sum(o.get("pushes", 0) for o in e.get("objects", [])) for e in entries),
        "retries_per_object": mean_std(retries) if retries else {"mean": None, "std": None, "n": 0},
        "identity_kept_rate": round(sum(bool(o.get("identity_kept")) for o in objs) / len(objs), 4) if objs else None,
        "wall_time_s": mean_std(e.get("wall_time_s") for e in entries),
        "sim_time_s": mean_std(e.get("sim_time_s") for e in entries),
    }


def failure_table(entries: Sequence[dict[str, Any]]) -> dict[str, dict[str, int]]:
    """``{cause: {"objects": n, "trials": m}}`` for one mode (only causes that occurred)."""
    out: dict[str, dict[str, int]] = {}
    for e in entries:
        c = trial_cause(e)
        if c is not None:
            out.setdefault(c, {"objects": 0, "trials": 0})["trials"] += 1
        for o in e.get("objects", []):
            oc = object_cause(o, e)
            if oc is not None:
                out.setdefault(oc, {"objects": 0, "trials": 0})["objects"] += 1
    return {c: out[c] for c in FAILURE_CAUSES if c in out}


def modes_of(entries: Iterable[dict[str, Any]]) -> list[str]:
    order = ("closed-loop", "open-loop")
    seen = {str(e.get("mode")) for e in entries}
    return [m for m in order if m in seen] + sorted(seen - set(order))


def summarize(entries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """``summary`` (SCENES.md: per mode and object kind) plus ``trial_summary`` and ``failure_causes``."""
    summary: dict[str, Any] = {}
    trials: dict[str, Any] = {}
    causes: dict[str, Any] = {}
    for mode in modes_of(entries):
        mine = [e for e in entries if e.get("mode") == mode]
        by_kind: dict[str, list[tuple[dict[str, Any], dict[str, Any]]]] = {}
        for e in mine:
            for o in e.get("objects", []):
                by_kind.setdefault(str(o.get("kind")), []).append((o, e))
        summary[mode] = {kind: kind_summary(objs) for kind, objs in sorted(by_kind.items())}
        trials[mode] = trial_figures(mine)
        causes[mode] = failure_table(mine)
    return {"summary": summary, "trial_summary": trials, "failure_causes": causes}
