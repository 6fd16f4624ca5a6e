"""TaskPlanExecutor state machine against the fake robot and a scripted tracker/planner."""

from __future__ import annotations

import math
import weakref
from dataclasses import replace

import numpy as np
import pytest

from hal.fake import open_fake_backend
from hal.protocols import Robot
from hal.types import WalkState, WalkStatus
from pedipush.planning.executor import PHASES, Phase, TaskOutcome, TaskPlanExecutor
from pedipush.planning.executor_motion import fallback_retreat, retrace
from pedipush.planning.executor_ports import (
    Carried,
    ChainPush,
    ControlFeedback,
    ControlMode,
    FootTrajectory,
    PlanningError,
    SegmentPlan,
)
from pedipush.planning.settings_executor import ExecutorSettings
from pedipush.planning.task_plan import TaskPlan, explicit_plan, plan_tasks
from pedipush.world import (
    Movability,
    MovablePrimitive,
    ObjectStatus,
    OrientedBox,
    PrimitiveEnd,
    PushDirection,
    Staircase,
    WorldModel,
)
from pedipush.world.geometry import SE2

DT = 0.05
#: the fake robot each executor's scripted control task walks (the executor itself has none)
ROBOTS: weakref.WeakKeyDictionary[TaskPlanExecutor, Robot] = weakref.WeakKeyDictionary()


def line(a: np.ndarray, b: np.ndarray, duration: float) -> FootTrajectory:
    return FootTrajectory(np.array([0.0, duration]), np.vstack([a, b]))


class ScriptedTracker:
    """Moves the box with the foot projected on the primitive (what the real tracker predicts)."""

    def __init__(self, world: WorldModel, push_fraction: list[float]) -> None:
        self.world = world
        self.fractions = push_fraction  # how much of the commanded segment really moves, per push
        self.visual = 0
        self.prim: MovablePrimitive | None = None
        self.calls: list[str] = []
        self.pushes = 0
        self._start_box: OrientedBox | None = None
        self._d = 0.0

    def begin_push(self, object_id: int, primitive: MovablePrimitive) -> None:
        self.prim = primitive
        self._start_box = self.world.get(object_id).box
        self._d = 0.0
        self.calls.append("begin")

    def contact(self, object_id: int, foot_position: np.ndarray) -> None:
        assert self.prim is not None and self._start_box is not None
        frac = self.fractions[min(self.pushes, len(self.fractions) - 1)]
        d0 = float(np.dot(self._start_box.center - self.prim.path[0].center, self.prim.direction_vec))
        d = min(self.prim.project(foot_position), self.prim.length_m) - d0
        self._d = max(self._d, d * frac)
        self.world.update_object(
            object_id,
            "predicted",
            predicted_box=self._start_box.translated(self.prim.direction_vec * self._d),
        )

    def end_push(self, object_id: int) -> None:
        self.calls.append("end")
        self.pushes += 1

    def mark_static(self, object_id: int, reason: str) -> None:
        self.world.set_movability(object_id, Movability.STATIC, reason)

    def visual_update_count(self, object_id: int) -> int:
        return self.visual

    def reobservation_pose(self, object_id: int) -> SE2 | None:
        return None

    def see(self) -> None:
        """A visual update confirms the predicted box."""
        for o in self.world.objects():
            if o.predicted_box is not None:
                self.world.update_object(
                    o.id,
                    "visual_update",
                    box=o.predicted_box,
                    predicted_box=None,
                    status=ObjectStatus.VISIBLE,
                )
        self.visual += 1


class Planner:
    def __init__(self, fail: bool = False, fail_direction: PushDirection | None = None) -> None:
        self.fail, self.fail_direction = fail, fail_direction
        self.calls = 0
        self.raises: list[float] = []  # push_raise_m of every call

    def plan_segment(
        self,
        world: WorldModel,
        object_id: int,
        primitive: MovablePrimitive,
        pushed_m: float,
        target_m: float,
        carried: tuple[int, ...] = (),
        push_raise_m: float = 0.0,
    ) -> SegmentPlan:
        self.calls += 1
        self.raises.append(push_raise_m)
        if self.fail or primitive.direction is self.fail_direction:
            raise PlanningError("goal voxel occupied")
        a = primitive.contact_at(pushed_m) - primitive.direction_vec * 0.05
        b = primitive.contact_at(target_m)
        rest = a + np.array([-0.2, 0.0, 0.0])
        return SegmentPlan(
            "fr",
            SE2(0.5, 0.0, 0.0),
            pushed_m,
            target_m,
            line(rest, a, 0.5),
            line(a, b, 2.0),
            line(b, rest, 0.5),
        )

    def chain_push(self, world: WorldModel, object_id: int) -> None:
        return None


def world_with_box(y: float = 0.0, world: WorldModel | None = None, step: int = 1) -> tuple[WorldModel, int]:
    """A 0.2 × 0.25 × 0.2 m box in the middle of tread ``step`` (added to ``world`` when given)."""
    w = world or WorldModel()
    if world is None:
        w.set_staircase(Staircase(1, np.array([1.0, 0.0, 0.0]), 0.0, 0.17, 0.3, 1.2, 4))
    box = OrientedBox(np.array([1.15 + 0.3 * (step - 1), y, 0.1 + 0.17 * step]), np.array([0.2, 0.25, 0.2]), 0.0)
    oid = w.add_object(box, np.zeros((0, 3)), 0.0, step_index=step).id
    prims = []
    for d, s in ((PushDirection.LEFT, 1.0), (PushDirection.RIGHT, -1.0)):
        v = np.array([0.0, s, 0.0])
        length = 0.6 - 0.125 - s * y
        path = tuple(box.translated(v * t) for t in np.linspace(0.0, length, 10))
        prims.append(MovablePrimitive(d, v, box.center - v * 0.125, path, PrimitiveEnd.EDGE))
    w.set_primitives(oid, tuple(prims))
    return w, oid


def run(
    ex: TaskPlanExecutor,
    tracker: ScriptedTracker,
    contact: bool = True,
    foot_moves: bool = True,
    max_ticks: int = 4000,
    foot_stops_at_m: float = 0.0,
    push_force_n: float = 40.0,  # below the 45 N limit (a push above it backs off to no lead)
    approach_tilt_deg: float = 0.0,
    approach_contact_m: float | None = None,
    caught_holds_foot: bool = True,
    approach_force_n: float = 0.0,
    trace: list[tuple[Phase, np.ndarray | None]] | None = None,
    push_tilt_deg_s: float = 0.0,
    retreat_floor_above_end_m: float | None = None,
) -> None:
    """Plays the control task: walks via the robot, reports contact and stance feedback
    (``trace`` collects each tick's phase and foot target; ``retreat_floor_above_end_m``: within
    15 cm of its path's end the retreating foot meets something this far above it and presses)."""
    robot = ROBOTS[ex]
    t = 0.0
    walk_id = 0
    status = WalkStatus(WalkState.IDLE)
    caught_at = None  # where a caught leg holds the foot on the approach
    for _ in range(max_ticks):
        if ex.finished:
            return
        req = ex.request
        if req.mode is ControlMode.WALK and req.walk_goal is not None and req.walk_id != walk_id:
            robot.start_walk(req.walk_goal)
            walk_id, status = req.walk_id, WalkStatus(WalkState.RUNNING)
        if status.state is WalkState.RUNNING:
            status = robot.walk_status()
        foot = req.foot_target
        if foot is not None and not foot_moves and ex.phase is Phase.PUSH:
            foot = tracker.prim.contact_at(foot_stops_at_m) if tracker.prim else foot
        pressing = contact and ex.phase is Phase.PUSH
        force = None
        if retreat_floor_above_end_m is not None and ex.phase is Phase.RETREAT and foot is not None:
            assert ex.segment is not None
            end = ex.segment.retreat.points[-1]
            floor = float(end[2]) + retreat_floor_above_end_m
            if (
                foot[2] < floor and np.linalg.norm(foot[:2] - end[:2]) < 0.15
            ):  # held on it, pressed down the more the target sinks below it
                force = np.array([0.0, 0.0, -2000.0 * (floor - float(foot[2]))])
                foot = np.array([foot[0], foot[1], floor])
        if approach_contact_m is not None and ex.phase is Phase.APPROACH and ex.segment is not None:
            # something touches the leg once this much of the approach path is left
            pressing = ex.segment.approach.remaining_m(t - ex.phase_started_s) < approach_contact_m
            if pressing and caught_holds_foot:
                caught_at = foot if caught_at is None else caught_at
                foot = caught_at
        ex.feedback = ControlFeedback(
            t,
            in_contact=pressing,
            foot_position=foot,
            # a foot held by an immovable object presses at the limit (the estimator's force)
            foot_force=force
            if force is not None
            else (
                np.array([0.0, 0.0, approach_force_n])
                if pressing and ex.phase is Phase.APPROACH
                else tracker.prim.direction_vec * push_force_n
                if pressing and tracker.prim is not None
                else None
            ),
            tripod_ready=req.mode is ControlMode.TRIPOD,
            tilt_deg=approach_tilt_deg
            if ex.phase is Phase.APPROACH
            else push_tilt_deg_s * (t - ex.phase_started_s)
            if ex.phase is Phase.PUSH
            else 0.0,
            standing=req.mode is not ControlMode.TRIPOD,
            walk_id=walk_id,
            walk_status=status,
        )
        if ex.phase is Phase.OBSERVE:
            tracker.see()
        ex.tick(t)
        if trace is not None:
            trace.append((ex.phase, None if ex.request.foot_target is None else np.array(ex.request.foot_target)))
        t += DT
    raise AssertionError(f"executor did not finish: {ex.phase}")


def make(world: WorldModel, tracker: ScriptedTracker, planner: Planner, plan: str | None = None, **settings: object):
    backend = open_fake_backend()
    backend.handle.walk_ticks = 2
    ex = TaskPlanExecutor(
        world,
        tracker,
        planner,
        ExecutorSettings(**settings),
        plan_factory=plan_tasks if plan is None else (lambda w: explicit_plan(w, plan)),
        climb_goal=lambda w: [SE2(0.4, 0.0, 0.0), SE2(3.0, 0.0, 0.0)],
    )
    ROBOTS[ex] = backend.robot
    return ex, backend


def test_full_push_clears_and_climbs() -> None:
    w, _oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, _backend = make(w, tr, Planner())
    run(ex, tr)
    rec = ex.records[0]
    assert rec.outcome is TaskOutcome.CLEARED, rec.reason
    assert rec.pushes == 1 and rec.retries == 0
    assert ex.climbed and ex.phase is Phase.DONE
    assert tr.calls == ["begin", "end"]
    assert rec.prediction_errors_m == [pytest.approx(0.0)]
    phases = [t.target for t in ex.transitions]
    for p in (
        Phase.ALIGN,
        Phase.TRIPOD_ENTER,
        Phase.APPROACH,
        Phase.PUSH,
        Phase.RETREAT,
        Phase.STAND_DOWN,
        Phase.OBSERVE,
        Phase.EVALUATE,
        Phase.CLIMB,
        Phase.DONE,
    ):
        assert p in phases
    assert all(t.reason for t in ex.transitions)  # every transition says why


def test_partial_push_retries_then_clears() -> None:
    w, _oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [0.4, 1.0])  # first push only moves the box 40 % of the way
    ex, _ = make(w, tr, Planner())
    run(ex, tr)
    rec = ex.records[0]
    assert rec.outcome is TaskOutcome.CLEARED
    assert rec.pushes == 2 and rec.retries == 1
    assert any("partial push" in t.reason for t in ex.transitions)


def test_retries_are_bounded() -> None:
    w, _oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [0.0])
    ex, _ = make(w, tr, Planner(), max_retries=2)
    run(ex, tr)
    rec = ex.records[0]
    assert rec.outcome is TaskOutcome.NOT_CLEARED and rec.pushes == 3
    assert "after 2 retries" in rec.reason


def test_a_push_whose_foot_met_nothing_retries_at_the_object_top_edge() -> None:
    """Development seeds: at 7 cm the foot went through the open side of hollow frames (bars at
    the edges only), 0–4 N, and every retry at that height did the same. A push that met nothing
    and left the object short is re-planned at the object's top edge (push_raise_m = inf), once
    per task and without using a retry."""
    w, _oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [0.0])
    planner = Planner()
    ex, _ = make(w, tr, planner, max_retries=2)
    run(ex, tr, contact=False)
    rec = ex.records[0]
    assert planner.raises[0] == 0.0 and all(math.isinf(r) for r in planner.raises[1:])
    assert rec.at_top and rec.pushes == 4 and "after 2 retries" in rec.reason
    assert sum("the foot met nothing" in t.reason for t in ex.transitions) == 1


def test_no_push_at_the_top_edge_falls_back_to_the_planned_height() -> None:
    class LowOnly(Planner):
        def plan_segment(self, world, object_id, primitive, pushed_m, target_m, carried=(), push_raise_m=0.0):  # type: ignore[no-untyped-def]
            if math.isinf(push_raise_m):
                self.raises.append(push_raise_m)
                raise PlanningError("the push cannot go higher")
            return super().plan_segment(world, object_id, primitive, pushed_m, target_m, carried, push_raise_m)

    w, _oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [0.0])
    planner = LowOnly()
    ex, _ = make(w, tr, planner, max_retries=1)
    run(ex, tr, contact=False)
    assert planner.raises.count(math.inf) == 1 and planner.raises[-1] == 0.0
    assert ex.records[0].outcome is TaskOutcome.NOT_CLEARED and not ex.records[0].at_top


def test_stall_marks_static_and_returns_to_stance() -> None:
    w, oid = world_with_box(0.05)
    box0 = w.get(oid).box
    tr = ScriptedTracker(w, [1.0])  # the predictor moves the box with the foot's few centimetres
    ex, _ = make(w, tr, Planner(), stall_window_s=1.0)
    ex.planner = Planner()
    run(ex, tr, foot_moves=False, foot_stops_at_m=0.03)
    rec = ex.records[0]
    assert rec.outcome is TaskOutcome.MARKED_STATIC
    assert w.get(oid).movability is Movability.STATIC
    # it did not move: the prediction is dropped and the box seen before the push stands
    assert w.get(oid).predicted_box is None and np.allclose(w.get(oid).box.center, box0.center)
    phases = [t.target for t in ex.transitions]
    assert phases.index(Phase.RETREAT) < phases.index(Phase.STAND_DOWN) < phases.index(Phase.NEXT_TASK, 1)


def test_a_push_that_tips_the_tripod_ends_at_once() -> None:
    """Development seeds: with the force backed off to nothing, the tilt of a tripod pressed by
    a shin or a leaning crate went on from 4° to 40° within a second while the push waited for
    its 5 s stall window. A tilt past the margin plus ``push_tilt_end_deg`` ends the push on that
    tick; an object that tips the tripod before it moves is immovable for this robot."""
    w, oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, _ = make(w, tr, Planner(), stall_window_s=5.0)
    run(ex, tr, foot_moves=False, foot_stops_at_m=0.0, push_tilt_deg_s=10.0)
    i = next(k for k, t in enumerate(ex.transitions) if t.target is Phase.PUSH)
    end = ex.transitions[i + 1]
    assert end.target is Phase.RETREAT and end.t_s - ex.transitions[i].t_s < 0.7  # 6° at 10°/s
    assert ex.records[0].outcome is TaskOutcome.MARKED_STATIC
    assert "tipped the tripod" in w.get(oid).movability_reason


def test_a_retreat_that_presses_down_on_something_hands_the_foot_to_the_controller() -> None:
    """gen-200-0004 (development seeds): the retreat lowered the foot onto a frame's top bar and
    went on lowering its target, 13 cm below the foot at the end; the foot pressed 240 N into
    the frame and the tripod fell. A retreating foot held 2 cm above its path while pressing down
    25 N ends the retreat: the controller's own return (up, back, down) takes it home."""
    w, _ = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, _ = make(w, tr, Planner())
    trace: list[tuple[Phase, np.ndarray | None]] = []
    run(ex, tr, retreat_floor_above_end_m=0.05, trace=trace)
    ends = [t for t in ex.transitions if t.target is Phase.STAND_DOWN]
    assert ends and "pressed" in ends[0].reason and "controller's return" in ends[0].reason
    assert ex.records[0].outcome is TaskOutcome.CLEARED
    # it ended on the first tick that pressed, well before its path's end
    assert ex.segment is not None
    end = ex.segment.retreat.points[-1]
    last = [tgt for ph, tgt in trace if ph is Phase.RETREAT and tgt is not None][-1]
    assert np.linalg.norm(last[:2] - end[:2]) > 0.1


def test_a_retreat_on_its_path_runs_to_its_end() -> None:
    w, _ = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, _ = make(w, tr, Planner())
    run(ex, tr)
    assert all("pressed" not in t.reason for t in ex.transitions)
    assert any(t.reason == "foot back at the safe stance" for t in ex.transitions)


def test_stall_after_the_object_gave_way_is_a_blocked_push_not_a_static_object() -> None:
    """The box moved most of the primitive, then stopped against the wall: the foot stalls, but the
    box is not immovable; the push ends, the visual update shows it at the end: cleared."""
    w, oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    task = plan_tasks(w).tasks[0]
    prim = w.get(oid).primitive(task.direction)
    assert prim is not None
    ex, _ = make(w, tr, Planner(), stall_window_s=1.0)
    run(ex, tr, foot_moves=False, foot_stops_at_m=prim.length_m - 0.03)
    rec = ex.records[0]
    assert rec.outcome is TaskOutcome.CLEARED, rec.reason
    assert w.get(oid).movability is not Movability.STATIC
    assert any("blocked, not immovable" in t.reason for t in ex.transitions)


def test_a_model_moved_before_the_first_push_is_not_motion_for_the_stall_test() -> None:
    """gen-200-0048 (development seeds): views from closer on the walk in moved a 58 kg rock's
    model 8 cm along the push after its task began. Counted from the task's start, the rock read
    as moved 8 cm when the foot stalled at the force limit: "blocked, not immovable", four
    pushes, never marked static. The object's motion in its task counts from its first push."""

    class NewViewOnTheWalkIn(Planner):
        def plan_segment(self, world, object_id, primitive, pushed_m, target_m, carried=(), push_raise_m=0.0):  # type: ignore[no-untyped-def]
            if not self.raises:
                box = world.get(object_id).box
                world.update_object(object_id, "visual_update", box=box.translated(primitive.direction_vec * 0.08))
            return super().plan_segment(world, object_id, primitive, pushed_m, target_m, carried, push_raise_m)

    w, oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, _ = make(w, tr, NewViewOnTheWalkIn(), stall_window_s=1.0)
    run(ex, tr, foot_moves=False, foot_stops_at_m=0.01)
    assert ex.records[0].outcome is TaskOutcome.MARKED_STATIC, ex.records[0].reason
    assert w.get(oid).movability is Movability.STATIC
    assert not any("blocked, not immovable" in t.reason for t in ex.transitions)


class RoomySeeingTracker(ScriptedTracker):
    """After the first push the visual update finds 0.10 m more room in the push's direction (the
    tread's end was hidden behind the box when the task began)."""

    extended = False

    def see(self) -> None:
        super().see()
        if not self.extended and self.prim is not None:
            self.extended = True
            obj = next(iter(self.world.objects()))
            v = self.prim.direction_vec
            path = tuple(obj.box.translated(v * t) for t in np.linspace(0.0, 0.10, 5))
            more = MovablePrimitive(self.prim.direction, v, obj.box.center - v * 0.125, path, PrimitiveEnd.COLLISION)
            self.world.set_primitives(obj.id, (more,))


def test_push_goes_on_when_a_newer_view_has_more_room() -> None:
    w, _oid = world_with_box(0.05)
    tr = RoomySeeingTracker(w, [1.0])
    ex, _ = make(w, tr, Planner())
    run(ex, tr)
    rec = ex.records[0]
    assert rec.outcome is TaskOutcome.CLEARED and rec.extensions == 1 and rec.pushes == 2, rec
    assert any("newest view leaves 0.10 m more" in t.reason for t in ex.transitions)


def test_push_without_foot_path_turns_to_the_other_primitive() -> None:
    """Before the first push, a direction no stance reaches (a static object takes the footholds
    beside the box) is swapped for the object's other primitive, once; an explicit plan is kept."""
    w, _oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    planned = plan_tasks(w).tasks[0].direction
    ex, _ = make(w, tr, Planner(fail_direction=planned))
    run(ex, tr)
    rec = ex.records[0]
    assert rec.switched and rec.task.direction is not planned and rec.outcome is TaskOutcome.CLEARED
    assert any("trying push" in t.reason for t in ex.transitions)
    w2, oid2 = world_with_box(0.05)
    tr2 = ScriptedTracker(w2, [1.0])
    ex2, _ = make(w2, tr2, Planner(fail_direction=planned), plan=f"{oid2}:{planned.value}")
    run(ex2, tr2)
    assert not ex2.records[0].switched and ex2.records[0].outcome is TaskOutcome.NOT_CLEARED


class BlockedUntilPushed(Planner):
    """No foot path for ``blocked`` until another object has had a push planned (a neighbour on
    its footholds that the other task moves away)."""

    def __init__(self, blocked: int) -> None:
        super().__init__()
        self.blocked, self.others, self.refused = blocked, 0, 0

    def plan_segment(
        self,
        world: WorldModel,
        object_id: int,
        primitive: MovablePrimitive,
        pushed_m: float,
        target_m: float,
        carried: tuple[int, ...] = (),
        push_raise_m: float = 0.0,
    ) -> SegmentPlan:
        if object_id == self.blocked and not self.others:
            self.refused += 1
            raise PlanningError("every stance's footholds are blocked")
        self.others += object_id != self.blocked
        return super().plan_segment(world, object_id, primitive, pushed_m, target_m)


def test_task_without_foot_path_waits_once_behind_the_others() -> None:
    """Before its first push, a task no foot path serves in either direction goes to the back of
    the queue, once; after the other task's push it is planned again and succeeds. A task that is
    still blocked then (or has no task behind it) fails as before."""
    w, first = world_with_box(0.05)
    _, second = world_with_box(-0.05, world=w, step=2)
    tr = ScriptedTracker(w, [1.0])
    planner = BlockedUntilPushed(first)
    ex, _ = make(w, tr, planner)
    run(ex, tr, max_ticks=8000)
    assert [r.task.object_id for r in ex.records] == [second, first]
    assert all(r.outcome is TaskOutcome.CLEARED for r in ex.records)
    assert planner.refused == 2  # both directions tried once before it waited
    assert any(f"object {first} now" in t.reason and "waits behind 1" in t.reason for t in ex.transitions)
    # alone in the queue there is nothing to wait for: the task fails on four legs
    w1, oid = world_with_box(0.05)
    tr1 = ScriptedTracker(w1, [1.0])
    ex1, _ = make(w1, tr1, BlockedUntilPushed(oid))
    run(ex1, tr1)
    assert ex1.records[0].outcome is TaskOutcome.NOT_CLEARED and not any("waits" in t.reason for t in ex1.transitions)


class ChainTracker(ScriptedTracker):
    """Moves the pushed box as before and records what the executor tells it about carried ones."""

    def __init__(self, world: WorldModel, target: int) -> None:
        super().__init__(world, [1.0])
        self.target = target
        self.carried: dict[int, list[tuple[str, np.ndarray | None]]] = {}

    def begin_push(self, object_id: int, primitive: MovablePrimitive) -> None:
        if object_id == self.target:
            return super().begin_push(object_id, primitive)
        self.carried.setdefault(object_id, []).append(("begin", None))

    def contact(self, object_id: int, foot_position: np.ndarray) -> None:
        if object_id == self.target:
            return super().contact(object_id, foot_position)
        self.carried[object_id].append(("contact", np.array(foot_position)))

    def end_push(self, object_id: int) -> None:
        if object_id == self.target:
            return super().end_push(object_id)
        self.carried[object_id].append(("end", None))


class ChainPlanner(Planner):
    """No foot path for ``target`` unless the push carries ``neighbour`` (a chain push to the left)."""

    def __init__(self, world: WorldModel, target: int, neighbour: int) -> None:
        super().__init__()
        t = world.get(target)
        prim = t.primitive(PushDirection.LEFT)
        assert prim is not None
        n = world.get(neighbour)
        own = n.primitive(PushDirection.LEFT)
        assert own is not None
        self.chain = ChainPush(PushDirection.LEFT, prim, (Carried(neighbour, own, 0.25),))
        self.target, self.planned_carried = target, []

    def plan_segment(
        self,
        world: WorldModel,
        object_id: int,
        primitive: MovablePrimitive,
        pushed_m: float,
        target_m: float,
        carried: tuple[int, ...] = (),
        push_raise_m: float = 0.0,
    ) -> SegmentPlan:
        if object_id == self.target:
            self.planned_carried.append(carried)
            if not carried:
                raise PlanningError("engage would penetrate object2 by 50 mm")
        return super().plan_segment(world, object_id, primitive, pushed_m, target_m, carried)

    def chain_push(self, world: WorldModel, object_id: int) -> ChainPush | None:
        return self.chain if object_id == self.target else None


def test_a_push_face_pressed_against_a_neighbour_becomes_a_chain_push() -> None:
    """No foot path either way: the planner's chain push carries the neighbour; every segment is
    planned with it out of the foot's way, and the tracker hears of its push, fed the pushing face
    (foot + the pushed object's extent) while the foot is in contact."""
    w, target = world_with_box(0.05)
    _, neighbour = world_with_box(0.33, world=w, step=1)
    tr = ChainTracker(w, target)
    planner = ChainPlanner(w, target, neighbour)
    ex, _ = make(w, tr, planner)
    run(ex, tr, max_ticks=8000)
    rec = next(r for r in ex.records if r.task.object_id == target)
    assert rec.carried == (neighbour,) and rec.task.direction is PushDirection.LEFT
    assert planner.planned_carried[-1] == (neighbour,)
    assert any("chain push left" in t.reason for t in ex.transitions)
    calls = tr.carried[neighbour]
    assert calls[0][0] == "begin" and calls[-1][0] == "end"
    feet = np.array([f for what, f in calls if what == "contact"])
    assert tr.prim is not None and len(feet)
    # the pushing face: 0.25 m (the carried lead) in front of the foot, which starts 5 cm behind
    # the contact point (the fake planner's pre-contact gap) and ends past it
    ahead = (feet - tr.prim.contact_at(0.0)) @ tr.prim.direction_vec
    assert ahead.min() == pytest.approx(0.25 - 0.05) and ahead.max() > 0.25


@pytest.mark.parametrize(("end", "pushes"), [(PrimitiveEnd.COLLISION, 2), (PrimitiveEnd.EDGE, 1)])
def test_a_push_short_of_a_wall_is_topped_up(end: PrimitiveEnd, pushes: int) -> None:
    """5 cm short of a primitive stopped by a wall (which already keeps its clearance) the object is
    out of the success tolerance: one more push (a retry) closes the gap. At an open edge 5 cm
    short is within it: the task ends."""
    w, oid = world_with_box(0.05)
    prims = tuple(replace(p, end_reason=end) for p in w.get(oid).primitives)
    w.set_primitives(oid, prims)
    tr = ScriptedTracker(w, [0.92, 1.0])  # the first push ends 4.7 cm short of the primitive's end
    ex, _ = make(w, tr, Planner(), plan=f"{oid}:left")
    run(ex, tr, max_ticks=8000)
    rec = ex.records[0]
    assert rec.outcome is TaskOutcome.CLEARED and rec.pushes == pushes
    assert any("top-up push" in t.reason for t in ex.transitions) is (pushes == 2)


def test_a_tripod_tipping_during_the_approach_ends_the_task_with_the_leg_back() -> None:
    """A leg link caught on a tread nose tips the body while the foot flies: the approach stops,
    the leg goes back (no push begins) and the task ends on four legs, not in a fall."""
    w, _oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, _ = make(w, tr, Planner())
    run(ex, tr, approach_tilt_deg=5.0)
    rec = ex.records[0]
    assert rec.outcome is TaskOutcome.NOT_CLEARED and rec.pushes == 0
    assert rec.reason.startswith("approach aborted: the body tilted")
    path = [t.target for t in ex.transitions]
    i = path.index(Phase.APPROACH)
    assert path[i + 1 : i + 4] == [Phase.RETREAT, Phase.STAND_DOWN, Phase.NEXT_TASK]
    assert "begin" not in tr.calls
    # a steady tilt below the margin does not stop it
    w2, _ = world_with_box(0.05)
    tr2 = ScriptedTracker(w2, [1.0])
    ex2, _ = make(w2, tr2, Planner(), push_tilt_rate_deg_s=1e6)
    run(ex2, tr2, approach_tilt_deg=3.0)
    assert ex2.records[0].outcome is TaskOutcome.CLEARED


def test_contact_long_before_the_push_starts_ends_the_approach() -> None:
    """Contact with most of the approach path still ahead and the foot held back is a leg link caught (a shin on a tread
    nose): the approach stops before it tips the tripod. Contact near the path's end (an object a
    few cm nearer than its box) is not."""
    w, _ = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    planner = Planner()
    ex, _ = make(w, tr, planner)
    run(ex, tr, approach_contact_m=1.0)
    rec = ex.records[0]
    assert rec.outcome is TaskOutcome.NOT_CLEARED and rec.pushes == 0
    assert rec.reason.startswith("approach aborted: the leg touched something") and "before the push" in rec.reason
    # each caught approach was re-planned higher (twice), straight from the four-leg stance
    assert rec.raises == 2 and planner.raises == [0.0, pytest.approx(0.03), pytest.approx(0.06)]
    path = [t.target for t in ex.transitions]
    i = path.index(Phase.APPROACH)
    assert path[i + 1 : i + 4] == [Phase.RETREAT, Phase.STAND_DOWN, Phase.PLAN_SEGMENT]
    assert "begin" not in tr.calls
    # no raise configured: the first caught approach ends the task
    w1, _ = world_with_box(0.05)
    tr1 = ScriptedTracker(w1, [1.0])
    planner1 = Planner()
    ex1, _ = make(w1, tr1, planner1, caught_max_raises=0)
    run(ex1, tr1, approach_contact_m=1.0)
    assert ex1.records[0].outcome is TaskOutcome.NOT_CLEARED and planner1.raises == [0.0]
    w2, _ = world_with_box(0.05)
    tr2 = ScriptedTracker(w2, [1.0])
    ex2, _ = make(w2, tr2, Planner())
    run(ex2, tr2, approach_contact_m=0.04)
    assert ex2.records[0].outcome is TaskOutcome.CLEARED


class TooLowToRaise(Planner):
    """The object is too low for a raised push (the port's PlanningError)."""

    def plan_segment(self, world, object_id, primitive, pushed_m, target_m, carried=(), push_raise_m=0.0):  # type: ignore[no-untyped-def]
        if push_raise_m > 0:
            self.raises.append(push_raise_m)
            raise PlanningError("the push cannot go higher: 0.06 m above the tread is already 0.6 of its height")
        return super().plan_segment(world, object_id, primitive, pushed_m, target_m, carried, push_raise_m)


def test_a_caught_approach_on_an_object_too_low_to_push_higher_turns_to_the_other_side() -> None:
    w, _ = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    planner = TooLowToRaise()
    ex, _ = make(w, tr, planner)
    run(ex, tr, approach_contact_m=1.0)
    rec = ex.records[0]
    assert rec.switched and rec.pushes == 0
    # the first side: planned, caught, refused higher; the other side starts at the planned height
    assert planner.raises[:3] == [0.0, pytest.approx(0.03), 0.0]


def test_contact_with_the_foot_on_its_path_does_not_end_the_approach() -> None:
    """Contact read while the foot follows its path is the torque estimator's noise (a loaded
    robot computer reads a few N), not a caught link: the approach goes on and the push clears."""
    w, _ = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, _ = make(w, tr, Planner())
    run(ex, tr, approach_contact_m=1.0, caught_holds_foot=False, approach_force_n=3.0)
    rec = ex.records[0]
    assert rec.outcome is TaskOutcome.CLEARED and rec.pushes == 1, rec.reason


def test_a_pressing_contact_on_the_approach_stops_it_at_once() -> None:
    """A shin caught on a tread nose presses (13 N on its first tick in the sim) before the foot
    falls behind: the approach stops on that tick, not after the foot is held back."""
    w, _ = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, _ = make(w, tr, Planner())
    run(ex, tr, approach_contact_m=1.0, caught_holds_foot=False, approach_force_n=13.0)
    rec = ex.records[0]
    assert rec.outcome is TaskOutcome.NOT_CLEARED and rec.pushes == 0
    assert "13 N estimated at the foot" in rec.reason, rec.reason
    i = next(k for k, t in enumerate(ex.transitions) if t.target is Phase.APPROACH)
    stop = ex.transitions[i + 1]
    assert stop.target is Phase.RETREAT and stop.t_s - ex.transitions[i].t_s <= DT + 1e-9


def test_planner_failure_ends_task_in_stance_and_run_continues() -> None:
    w, _oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, _ = make(w, tr, Planner(fail=True))
    run(ex, tr)
    rec = ex.records[0]
    assert rec.outcome is TaskOutcome.NOT_CLEARED and "no foot path" in rec.reason
    assert ex.phase is Phase.DONE  # the run ends cleanly
    phases = [t.target for t in ex.transitions]
    assert Phase.STAND_DOWN in phases and Phase.TRIPOD_ENTER not in phases  # four legs first
    # the box still blocks the stairs: no corridor past it, so no climb (and the reason says so)
    assert not ex.climbed and "not climbing" in ex.transitions[-1].reason


def test_climb_uses_the_corridor_past_objects_pushed_short() -> None:
    """After the pushes the climb corridor is chosen where the objects really lie."""
    w, _oid = world_with_box(-0.25)  # 0.25 wide at y = -0.25: leaves 0.725 m free on the left
    tr = ScriptedTracker(w, [1.0])
    ex, _ = make(w, tr, Planner())
    ex.plan_factory = lambda world: TaskPlan((), 0.0, 0.7)  # nothing to push
    run(ex, tr)
    assert ex.climbed and ex.plan is not None
    assert ex.plan.corridor_center_y_m - ex.plan.corridor_width_m / 2 >= -0.125 - 1e-9
    assert ex.plan.corridor_width_m >= 0.5 + 2 * 0.03
    assert "climbing" in ex.transitions[-2].reason


def test_fallback_retreat_never_sweeps_down_across_a_tread_nose() -> None:
    foot = np.array([1.58, -0.09, 0.49])  # held back on tread 2
    rest = np.array([1.26, -0.04, 0.25])  # rest foothold on tread 1
    traj = fallback_retreat(foot, rest, np.array([0.0, -1.0, 0.0]))
    pts = traj.points
    assert np.allclose(pts[0], foot) and np.allclose(pts[-1], rest)
    high = max(foot[2], rest[2]) + 0.08
    # the foot travels back (in x) only at the safe height, and comes down vertically at the rest spot
    moving_back = np.flatnonzero(np.abs(np.diff(pts[:, 0])) > 1e-9)
    assert all(pts[k, 2] == pytest.approx(high) and pts[k + 1, 2] == pytest.approx(high) for k in moving_back)
    assert np.allclose(pts[-2, :2], rest[:2])
    assert np.all(np.diff(traj.times_s) > 0)


def test_a_stopped_approach_goes_back_the_way_it_came() -> None:
    """A caught approach retreats along the path it flew (free up to there), reversed."""
    pts = np.array([[1.2, 0.0, 0.3], [1.2, 0.0, 0.45], [1.5, 0.0, 0.45], [1.5, -0.2, 0.45]])
    approach = FootTrajectory(np.array([0.0, 0.5, 1.5, 2.5]), pts)
    foot = np.array([1.4, 0.01, 0.44])  # caught at 1.2 s, 1 cm off the path
    back = retrace(approach, 1.2, foot)
    assert np.allclose(back.points, [foot, pts[1], pts[0]])
    assert np.all(np.diff(back.times_s) > 0)
    assert np.allclose(retrace(approach, 1.2, None).points[0], approach.at(1.2))


def test_a_caught_approach_retreats_along_its_own_path() -> None:
    w, _ = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, _ = make(w, tr, Planner(), caught_max_raises=0)
    trace: list[tuple[Phase, np.ndarray | None]] = []
    run(ex, tr, approach_contact_m=1.0, trace=trace)
    assert ex.records[0].reason.startswith("approach aborted: the leg touched")
    # the fake planner's approach flies along stair x at the pre-contact point's y; its planned
    # retreat starts at the push's end, 0.4 m aside: the foot went back along the approach instead
    approach = [t for ph, t in trace if ph is Phase.APPROACH and t is not None]
    retreat = [t for ph, t in trace if ph is Phase.RETREAT and t is not None]
    assert approach and retreat
    assert all(abs(t[1] - approach[0][1]) < 1e-6 for t in retreat)  # no sideways sweep
    x = np.array([t[0] for t in retreat])
    assert np.all(np.diff(x) <= 1e-9) and x[-1] < approach[0][0] + 0.05  # back to where it began


def test_walk_failure_ends_task_with_reason() -> None:
    w, _oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, backend = make(w, tr, Planner())
    backend.handle.walk_fails = "BLOCKED by obstacle"
    run(ex, tr)
    rec = ex.records[0]
    assert rec.outcome is TaskOutcome.NOT_CLEARED and "BLOCKED" in rec.reason
    assert not ex.climbed


def test_lost_object_ends_task() -> None:
    w, oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, _ = make(w, tr, Planner())
    orig_see = tr.see

    def lose() -> None:
        w.set_status(oid, ObjectStatus.LOST, "not re-detected after the push")

    tr.see = lose  # type: ignore[method-assign]
    run(ex, tr)
    assert ex.records[0].outcome is TaskOutcome.LOST
    assert "not re-detected" in ex.records[0].reason
    tr.see = orig_see  # type: ignore[method-assign]


def test_fall_aborts_run_with_a_stop_request() -> None:
    """The executor never commands the robot: a fall asks the control task for the safe stop."""
    w, _oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, backend = make(w, tr, Planner())
    ex.tick(0.0)
    ex.feedback = ControlFeedback(0.05, fell=True)
    ex.tick(0.05)
    assert ex.phase is Phase.FAILED and ex.failure == "the robot fell"
    assert ex.request.mode is ControlMode.STOP
    assert "safe_stop" not in backend.robot.events


def test_phase_table_covers_every_phase_and_every_taken_transition() -> None:
    """Algorithm 1's table has a row per phase; a full run only takes transitions it declares."""
    assert set(PHASES) == set(Phase)
    assert not PHASES[Phase.DONE].next and not PHASES[Phase.FAILED].next
    w, _oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [0.4, 1.0])
    ex, _ = make(w, tr, Planner())
    run(ex, tr)
    assert ex.transitions and all(t.target in PHASES[t.source].next for t in ex.transitions)
    reachable = {Phase.START}
    for _ in Phase:
        reachable |= {n for p in reachable for n in PHASES[p].next}
    assert reachable == set(Phase)


def test_a_stall_without_force_is_not_a_movability_test() -> None:
    """The lead ran out at the foot's reach with 5 N on the object: it was never pressed, so it is
    not marked static; the push ends held and the task goes on."""
    w, oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, _ = make(w, tr, Planner(), stall_window_s=1.0, max_retries=0)
    run(ex, tr, foot_moves=False, foot_stops_at_m=0.03, push_force_n=5.0)
    assert w.get(oid).movability is not Movability.STATIC
    assert ex.records[0].outcome is not TaskOutcome.MARKED_STATIC
    assert any("without the force to test the object" in t.reason for t in ex.transitions)


def test_a_task_whose_primitive_is_gone_turns_to_the_other_side() -> None:
    """The plan chose a push direction; by the task's turn that primitive is gone (the object or a
    neighbour moved since): the task takes the other primitive instead of ending."""
    w, oid = world_with_box(0.05)
    tr = ScriptedTracker(w, [1.0])
    ex, _ = make(w, tr, Planner())
    ex.tick(0.0)  # START: the plan is made
    assert ex.plan is not None
    planned = ex.plan.tasks[0].direction
    other = PushDirection.LEFT if planned is PushDirection.RIGHT else PushDirection.RIGHT
    w.set_primitives(oid, tuple(p for p in w.get(oid).primitives if p.direction is not planned))
    run(ex, tr)
    rec = ex.records[0]
    assert rec.task.direction is other and rec.switched
    assert rec.outcome is TaskOutcome.CLEARED, rec.reason
    want = f"no {planned.value} primitive any more; trying push {other.value}"
    assert any(want in t.reason for t in ex.transitions), [t.reason for t in ex.transitions]
