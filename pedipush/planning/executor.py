"""Task Plan Executor (Algorithm 1) as a tick-driven state machine that never blocks."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace

import numpy as np

from hal.robot_description import robot_description
from hal.types import WalkState, WalkStatus
from pedipush.planning.executor_motion import (
    WalkRoute,
    approach_route,
    fallback_retreat,
    retrace,
    step_back_pose,
)
from pedipush.planning.executor_ports import (
    Carried,
    ControlFeedback,
    ControlMode,
    ControlRequest,
    FootTrajectory,
    PlanningError,
    SegmentPlan,
    SegmentPlanner,
    TrackerPort,
)
from pedipush.planning.executor_types import Phase, TaskOutcome, TaskRecord, Transition
from pedipush.planning.push_force import G, PushGovernor, tripod_push_limit_n
from pedipush.planning.settings_executor import ExecutorSettings
from pedipush.planning.task_plan import PushTask, TaskPlan, climb_corridor
from pedipush.world.geometry import SE2, FloatArray, OrientedBox
from pedipush.world.model import WorldModel
from pedipush.world.objects import Movability, MovablePrimitive, ObjectStatus, PrimitiveEnd, PushDirection

log = logging.getLogger(__name__)

#: the foot within this of the push path's end has pushed it to the end (m; the tripod's
#: tracking error at the end of a free push is below 1 cm)
PUSH_END_REACHED_M = 0.02
#: a foot held back in contact keeps pushing past the path's time and the stall window by this
#: much (s), so the stall test gets one full window after the path's end
PUSH_HOLD_GRACE_S = 1.0
#: the foot within this of the planned return path's start takes that path; farther (held
#: back, slipped) it takes the fallback retreat (m)
ON_PLANNED_RETREAT_M = 0.03
#: the leg counts as caught on the approach after this many executor ticks in a row of contact
#: with the foot held back from its path (the path's first tick may lead a just-lifted foot by
#: 5-6 cm; the next by 3 cm: measured on the default and walled-box-can dry runs)
APPROACH_CAUGHT_TICKS = 2
#: a primitive whose first box lies within this of the object's box was computed from where the
#: object is now (m; one perception voxel)
FRESH_PRIMITIVE_M = 0.02


class TaskPlanExecutor:
    """Runs a TaskPlan: align → select leg → plan foot path → push with contact monitoring →
    retreat → visual update → compare with the primitive's expected end → retry / next segment.

    Call ``tick(now_s)`` at the executor rate; read ``request`` for the control task (every
    command to the robot, a safe stop included, is the control task's); feed ``feedback`` from
    the control task. ``plan_factory`` builds the task plan at START (after perception has
    populated the world model). The phases and their transitions are :data:`PHASES`.
    """

    def __init__(
        self,
        world: WorldModel,
        tracker: TrackerPort,
        planner: SegmentPlanner,
        settings: ExecutorSettings,
        plan_factory: Callable[[WorldModel], TaskPlan],
        climb_goal: Callable[[WorldModel], list[SE2]] | None = None,
    ) -> None:
        self.world, self.tracker, self.planner = world, tracker, planner
        self.settings = settings
        self.plan_factory = plan_factory
        self.climb_goal = climb_goal
        self.phase = Phase.START
        self.request = ControlRequest()
        self.feedback = ControlFeedback()
        self.transitions: list[Transition] = []
        self.records: list[TaskRecord] = []
        self.plan: TaskPlan | None = None
        self.climbed = False
        self.failure = ""
        self._queue: list[PushTask] = []
        self._planned: PushTask | None = None  # the current task as the plan gave it (before a switch)
        self._deferred: set[int] = set()  # objects whose task already waited once for the others
        self._carried: tuple[Carried, ...] = ()  # chain push: the neighbours the push moves along
        self._carrying: tuple[Carried, ...] = ()  # those in the tracker's push now
        self._approach_tilt = (0.0, 0.0, 0.0)  # (time, tilt, tilt at the approach's start), deg
        self._caught_ticks = 0  # consecutive ticks the leg was caught on the approach
        self._raise_after_stand = False  # a leg caught on the approach: re-plan the push higher
        self._rec: TaskRecord | None = None
        self._prim: MovablePrimitive | None = None
        self._seg: SegmentPlan | None = None
        self._phase_t0 = 0.0
        self._now = 0.0
        self._push = PushGovernor(
            settings.stall_eps_m,
            settings.push_max_lead_m,
            settings.push_hold_lead_m,
            settings.push_ramp_m_s,
            settings.push_ramp_max_lead_m,
            settings.push_tilt_margin_deg,
            settings.push_tilt_rate_deg_s,
        )
        self._weight_n = robot_description().total_mass_kg * G
        self._visual_count0 = 0
        self._predicted_center: np.ndarray | None = None
        self._reobserved = False
        self._observe_after_s = 0.0
        self._walker = WalkRoute()
        self._retreat: FootTrajectory | None = None
        self._push_open = False
        self._missed = False  # the last push's foot met nothing (see ExecutorSettings.push_miss_force_n)
        self._box_at_push: OrientedBox | None = None
        self._task_start_xy: FloatArray | None = None  # the object's centre when its task first pushed it

    # ------------------------------------------------------------------ public
    @property
    def finished(self) -> bool:
        return self.phase in (Phase.DONE, Phase.FAILED)

    @property
    def current_object(self) -> int | None:
        return self._rec.task.object_id if self._rec else None

    @property
    def segment(self) -> SegmentPlan | None:
        """The push segment being executed (its stance and foot paths), None before the first."""
        return self._seg

    @property
    def phase_started_s(self) -> float:
        """When the current phase began (executor clock)."""
        return self._phase_t0

    def progress_line(self) -> str:
        obj = f" object #{self.current_object}" if self._rec else ""
        attempt = f" push {self._rec.pushes}" if self._rec and self._rec.pushes else ""
        return f"{self.phase.value}{obj}{attempt}"

    def tick(self, now_s: float) -> None:
        self._now = now_s
        if self.finished:
            return
        if self.feedback.fell:
            self._abort_run("the robot fell")
            return
        PHASES[self.phase].handler(self)

    # ------------------------------------------------------------------ helpers
    @property
    def _elapsed(self) -> float:
        return self._now - self._phase_t0

    def _go(self, phase: Phase, reason: str) -> None:
        if phase not in PHASES[self.phase].next:
            raise AssertionError(f"Algorithm 1 has no transition {self.phase.value} → {phase.value} ({reason})")
        tr = Transition(self._now, self.phase, phase, reason, self.current_object)
        self.transitions.append(tr)
        log.info(
            "[t=%.2f] %s → %s%s: %s",
            self._now,
            tr.source.value,
            phase.value,
            f" (object {tr.object_id})" if tr.object_id is not None else "",
            reason,
        )
        self.phase = phase
        self._phase_t0 = self._now

    def _abort_run(self, reason: str) -> None:
        self.failure = reason
        self.request = ControlRequest(ControlMode.STAND)
        if self._rec and self._rec.outcome is None:
            self._finish_task(TaskOutcome.NOT_CLEARED, reason, next_phase=None)
        self.request = ControlRequest(ControlMode.STOP)  # the control task commands the safe stop
        self._go(Phase.FAILED, reason)

    def _finish_task(self, outcome: TaskOutcome, reason: str, next_phase: Phase | None = Phase.NEXT_TASK) -> None:
        assert self._rec is not None
        self._rec.outcome, self._rec.reason = outcome, reason
        log.info("task object %d: %s (%s)", self._rec.task.object_id, outcome.value, reason)
        self._rec = None
        self.request = ControlRequest(ControlMode.STAND)
        if next_phase is not None:
            self._go(next_phase, f"task {outcome.value}: {reason}")

    def _fail_task_safely(self, reason: str) -> None:
        """End the task, with the robot brought back to four legs first."""
        assert self._rec is not None
        self._rec.reason = reason
        self._rec.outcome = TaskOutcome.NOT_CLEARED
        self.request = ControlRequest(ControlMode.STAND)
        self._go(Phase.STAND_DOWN, f"task failed: {reason}")

    def _newest_center(self) -> FloatArray:
        """The task object's centre: a prediction not yet confirmed is the newest estimate."""
        assert self._rec is not None
        obj = self.world.get(self._rec.task.object_id)
        return np.asarray((obj.predicted_box or obj.box).center)

    def _progress_m(self) -> float:
        """How far the object has moved along the task's primitive (from the world model)."""
        assert self._prim is not None
        return float(np.dot(self._newest_center() - self._prim.path[0].center, self._prim.direction_vec))

    def _moved_in_task_m(self) -> float:
        """How far the object has moved along the push since its task first pushed it (world model)."""
        assert self._prim is not None and self._task_start_xy is not None
        return float(np.dot(self._newest_center()[:2] - self._task_start_xy, self._prim.direction_vec[:2]))

    def _follow(self, traj: FootTrajectory) -> bool:
        """Send the current point of the segment's foot path ``traj``; True when it has ended."""
        assert self._seg is not None
        self.request = ControlRequest(ControlMode.TRIPOD, self._seg.leg, traj.at(self._elapsed))
        return bool(self._elapsed >= traj.duration_s)

    def _walk_to(self, pose: SE2, timeout_s: float) -> None:
        """Walk to ``pose`` by :func:`approach_route` (near the stairs: back off, sideways, step in,
        unless a straight walk is clear of the known objects). Every walk between stances and to a
        re-observation pose goes this way: a straight walk back from a push stance to a
        re-observation pose swept the fl foot into a can on tread 1 (development seeds,
        gen-100-0059)."""
        route = approach_route(
            self.world.staircase(),
            self.feedback.body_pose,
            pose,
            self.settings.approach_line_m,
            [o.box for o in self.world.objects()],
            self.world.ground_z or 0.0,
        )
        self._walk_route(route, timeout_s)

    def _walk_route(self, route: list[SE2], timeout_s: float) -> None:
        """Walk through ``route`` (each leg a straight SE2 walk of the robot's own locomotion)."""
        self.request = self._walker.start(route, timeout_s)

    def _walk_status(self) -> WalkStatus:
        """Status of the latest walk (route): RUNNING until its last leg is reported done."""
        status, next_leg = self._walker.status(self.feedback)
        if next_leg is not None:
            self.request = next_leg
            self._phase_t0 = self._now  # each leg gets the full timeout
        return status

    # ------------------------------------------------------------------ phases (see PHASES)
    def _on_terminal(self) -> None:
        """DONE and FAILED: nothing to do (``tick`` returns before dispatching them)."""

    def _on_start(self) -> None:
        self.plan = self.plan_factory(self.world)
        if not self.plan.feasible:
            self._abort_run(self.plan.blocked_reason)
            return
        self._queue = list(self.plan.tasks)
        self._go(Phase.NEXT_TASK, f"plan with {len(self._queue)} task(s)")

    def _on_next_task(self) -> None:
        if not self._queue:
            if self.plan is not None and self.climb_goal and self.settings.climb and self.world.staircase():
                # the corridor as the objects lie now (pushes end short, statics were found)
                corridor = climb_corridor(self.world, self.plan.corridor_center_y_m, self.plan.corridor_width_m)
                if corridor is None:
                    self._go(
                        Phase.DONE,
                        "plan complete; not climbing: no corridor wide enough for the robot "
                        "passes the objects left on the treads",
                    )
                    return
                self.plan = replace(self.plan, corridor_center_y_m=corridor[0], corridor_width_m=corridor[1])
            climb = self.climb_goal(self.world) if self.climb_goal and self.settings.climb else []
            if not climb:
                self._go(Phase.DONE, "plan complete")
                return
            self._walk_route(climb, self.settings.climb_timeout_s)
            route = " → ".join(f"({p.x:.2f}, {p.y:.2f})" for p in climb)
            self._go(Phase.CLIMB, f"plan complete; climbing the cleared stairs via {route}")
            return
        task = self._queue.pop(0)
        self._planned = task
        self._carried = ()
        self._rec = TaskRecord(task)
        self.records.append(self._rec)
        if task.object_id not in self.world:
            self._finish_task(TaskOutcome.LOST, "object no longer in the world model")
            return
        obj = self.world.get(task.object_id)
        if obj.status is ObjectStatus.OFF_STAIRCASE:
            self._finish_task(TaskOutcome.CLEARED, "already off the staircase (carried off by another push)")
            return
        prim = obj.primitive(task.direction)
        self._task_start_xy = None
        if prim is None and obj.movability is not Movability.STATIC:
            # the world changed since the plan (the object or a neighbour moved): the other side
            if self._switch_direction(f"no {task.direction.value} primitive any more"):
                return
        if obj.movability is Movability.STATIC or prim is None:
            self._finish_task(
                TaskOutcome.MARKED_STATIC if obj.movability is Movability.STATIC else TaskOutcome.NOT_CLEARED,
                "object is static" if obj.movability is Movability.STATIC else f"no {task.direction.value} primitive",
            )
            return
        self._prim = prim
        self._go(Phase.PLAN_SEGMENT, f"push {task.direction.value}, {prim.length_m:.2f} m primitive")

    def _on_plan_segment(self) -> None:
        assert self._rec is not None and self._prim is not None
        pushed = max(0.0, self._progress_m())
        try:
            self._seg = self.planner.plan_segment(
                self.world,
                self._rec.task.object_id,
                self._prim,
                pushed,
                self._prim.length_m,
                self._rec.carried,
                push_raise_m=self._push_raise_m(),
            )
        except PlanningError as e:
            why = str(e)
            if self._rec.at_top:  # no push at the top edge: back to the planned height
                self._rec.at_top = False
                self._go(Phase.PLAN_SEGMENT, f"no push at the object's top edge ({why}); at the planned height")
                return
            turn = f"no foot path for the push {self._rec.task.direction.value} ({why})"
            if not (self._switch_direction(turn) or self._chain(why) or self._defer(why)):
                self._fail_task_safely(f"no foot path: {e}")
            return
        pose = self._seg.body_pose
        self._walk_to(pose, self.settings.walk_timeout_s)
        self._go(
            Phase.ALIGN,
            f"leg {self._seg.leg}, segment {self._seg.push_from_m:.2f}→"
            f"{self._seg.push_to_m:.2f} m, stance ({pose.x:.2f}, {pose.y:.2f}, {pose.yaw:.2f})",
        )

    def _push_raise_m(self) -> float:
        """How much higher than planned the task's pushes go (after a leg caught on the approach;
        ``math.inf``: at the object's top edge, after a push that met nothing)."""
        assert self._rec is not None
        return math.inf if self._rec.at_top else self._rec.raises * self.settings.caught_raise_m

    def _raise_text(self) -> str:
        raised = self._push_raise_m()
        return "at the object's top edge" if math.isinf(raised) else f"{raised * 100:.0f} cm higher"

    def _switch_direction(self, why: str) -> bool:
        """Before its first push, a task whose push no stance reaches (a static object takes the
        footholds beside it) or whose primitive is gone turns to the object's other primitive;
        ``why`` says what failed. True when it did."""
        assert self._rec is not None
        rec = self._rec
        if rec.pushes or rec.switched or rec.task.explicit:
            return False
        other = PushDirection.LEFT if rec.task.direction is PushDirection.RIGHT else PushDirection.RIGHT
        prim = self.world.get(rec.task.object_id).primitive(other)
        if prim is None or prim.length_m < self.settings.min_switch_primitive_m:
            return False
        rec.task = replace(rec.task, direction=other, reason=why)
        rec.switched = True
        rec.raises = 0  # another side, another stance: its push starts at the planned height
        self._prim = prim
        self._go(Phase.PLAN_SEGMENT, f"{why}; trying push {other.value}, {prim.length_m:.2f} m primitive")
        return True

    def _chain(self, why: str) -> bool:
        """Before its first push, a task whose object has neighbours pressed against it (no room for
        the foot between them) pushes it from its free face and carries them off an open side
        (planner's ``chain_push``); True when it does."""
        assert self._rec is not None
        rec = self._rec
        if rec.pushes or rec.carried or rec.task.explicit:
            return False
        chain = self.planner.chain_push(self.world, rec.task.object_id)
        if chain is None:
            return False
        old = rec.task.direction.value
        rec.task = replace(rec.task, direction=chain.direction, reason=f"chain push: push {old} had no foot path")
        rec.carried = chain.carried_ids
        self._prim, self._carried = chain.primitive, chain.carried
        self._go(
            Phase.PLAN_SEGMENT,
            f"no foot path ({why}); chain push {chain.direction.value}, {chain.primitive.length_m:.2f} m, "
            f"carrying object(s) {', '.join(map(str, rec.carried))} off the staircase",
        )
        return True

    def _defer(self, why: str) -> bool:
        """Before its first push, a task that no foot path serves in either direction waits, once,
        behind the other tasks: their pushes may free its footholds or its push face (a neighbour
        pressed against it, an object on the tread below). True when it was put back in the queue."""
        assert self._rec is not None and self._planned is not None
        rec = self._rec
        oid = rec.task.object_id
        if rec.pushes or rec.task.explicit or not self._queue or oid in self._deferred:
            return False
        self._deferred.add(oid)
        self.records.remove(rec)  # it gets its record when its turn comes again
        self._queue.append(self._planned)
        self._rec = None
        self._go(
            Phase.NEXT_TASK,
            f"no foot path for object {oid} now ({why}); it waits behind {len(self._queue) - 1} other task(s)",
        )
        return True

    def _on_align(self) -> None:
        status = self._walk_status()
        if status.state is WalkState.DONE:
            assert self._seg is not None
            self.request = ControlRequest(ControlMode.TRIPOD, self._seg.leg, self._seg.approach.at(0.0))
            self._go(Phase.TRIPOD_ENTER, "aligned")
        elif status.state is WalkState.FAILED:
            self._fail_task_safely(f"walk failed: {status.reason}")
        elif self._elapsed > self.settings.walk_timeout_s:
            self._fail_task_safely("walk timed out")

    def _on_tripod_enter(self) -> None:
        if self.feedback.tripod_ready:
            self._approach_tilt = (self._now, self.feedback.tilt_deg, self.feedback.tilt_deg)
            self._caught_ticks = 0
            self._go(Phase.APPROACH, "tripod stance established")
        elif self._elapsed > self.settings.tripod_timeout_s:
            self._fail_task_safely("could not establish a tripod stance")

    def _approach_tipping(self) -> tuple[str, bool]:
        """Why the approach must stop, or "" when it need not, and whether a leg link is caught:
        contact well before the foot path's end that presses or holds the foot back (a leg link
        caught on a tread nose or an object: pressing on, it pushes the body over), or the tripod
        tipping (a tilt change of ``push_tilt_margin_deg`` since the approach began, or a tilt
        rate of ``push_tilt_rate_deg_s``)."""
        fb, s = self.feedback, self.settings
        assert self._seg is not None
        # caught: contact that presses (at once) or holds the foot back from its path (two ticks);
        # a weak contact estimate with the foot on its path is the torque estimator's noise
        left = self._seg.approach.remaining_m(self._elapsed) if fb.in_contact else 0.0
        if left > s.approach_contact_m:
            lag = (
                math.inf
                if fb.foot_position is None
                else float(np.linalg.norm(self._seg.approach.at(self._elapsed) - fb.foot_position))
            )
            force = 0.0 if fb.foot_force is None else float(np.linalg.norm(fb.foot_force))
            self._caught_ticks = self._caught_ticks + 1 if lag > s.approach_held_back_m else 0
            if force >= s.approach_caught_force_n or self._caught_ticks >= APPROACH_CAUGHT_TICKS:
                return (
                    f"the leg touched something {left * 100:.0f} cm before the push's contact point "
                    f"({force:.0f} N estimated at the foot, the foot {lag * 100:.0f} cm behind its path)"
                ), True
        else:
            self._caught_ticks = 0
        t_prev, tilt_prev, tilt0 = self._approach_tilt
        tilt = fb.tilt_deg
        dt = self._now - t_prev
        rate = abs(tilt - tilt_prev) / dt if dt > 0 else 0.0
        self._approach_tilt = (self._now, tilt, tilt0)
        if tilt - tilt0 > s.push_tilt_margin_deg:
            return f"the body tilted {tilt - tilt0:.1f}° during the approach", False
        if rate > s.push_tilt_rate_deg_s:
            return f"the body tilted at {rate:.0f}°/s during the approach", False
        return "", False

    def _on_approach(self) -> None:
        assert self._seg is not None and self._rec is not None
        why, caught = self._approach_tipping()
        if why:
            # the foot goes back the way it came (free up to here)
            self._retreat = retrace(self._seg.approach, self._elapsed, self.feedback.foot_position)
        if why and caught and self._rec.raises < self.settings.caught_max_raises:
            # a link caught before the foot got there (the shin on the nose of the object's tread,
            # seen in the sim; the planner's stance model puts the knee higher than it stands):
            # the next approach carries the foot higher, over the nose
            self._rec.raises += 1
            self._raise_after_stand = True
            self._go(
                Phase.RETREAT,
                f"{why}: the leg goes back; the next approach pushes {self._raise_text()}",
            )
            return
        if why:
            # the foot path is what tips it: the task ends, with the foot taken back first
            self._rec.outcome, self._rec.reason = TaskOutcome.NOT_CLEARED, f"approach aborted: {why}"
            self._go(Phase.RETREAT, f"{why}: the leg goes back before the tripod tips")
            return
        if self._follow(self._seg.approach):
            assert self._rec is not None and self._prim is not None
            self._rec.pushes += 1
            self._box_at_push = self.world.get(self._rec.task.object_id).box
            if self._task_start_xy is None:
                # where the task first pushes it: before, new views from closer move its model
                # (a rock's by 8 cm along the push on the walk in: gen-200-0048), not the object
                self._task_start_xy = np.array(self._box_at_push.center[:2])
            self.tracker.begin_push(self._rec.task.object_id, self._prim)
            self._carrying = tuple(
                c
                for c in self._carried
                if c.object_id in self.world
                and self.world.get(c.object_id).status is not ObjectStatus.OFF_STAIRCASE
                and self.world.get(c.object_id).movability is not Movability.STATIC
            )
            for c in self._carrying:
                self.tracker.begin_push(c.object_id, c.primitive)
            self._push.reset(self.feedback.tilt_deg, self._prim.direction_vec)
            self._go(Phase.PUSH, f"at the primitive start; push attempt {self._rec.pushes}")

    def _on_push(self) -> None:
        assert self._rec is not None and self._seg is not None
        fb = self.feedback
        oid = self._rec.task.object_id
        push = self._seg.push
        target = push.at(self._elapsed)
        if fb.foot_position is not None:
            target = self._push.target(target, fb.foot_position)
        self.request = ControlRequest(ControlMode.TRIPOD, self._seg.leg, target)
        if fb.in_contact and fb.foot_position is not None:
            self.tracker.contact(oid, fb.foot_position)
            for c in self._carrying:  # pushed by the face in front of it once the gaps are closed
                self.tracker.contact(c.object_id, fb.foot_position + c.primitive.direction_vec * c.lead_m)
            force, limit = self._push_force(fb)
            testing = self._moved_in_task_m() < self.settings.partial_push_thresh_m  # not given way yet
            self._push.update(self._now, fb.foot_position, force, limit, fb.tilt_deg, ramp=testing)
            tilt = self._push.tilt_change_deg(fb.tilt_deg)
            tipping = tilt > self.settings.push_tilt_margin_deg + self.settings.push_tilt_end_deg
            if tipping or self._push.stalled_for(self._now) >= self.settings.stall_window_s:
                # a tilt that goes on past the margin with the force backed off is a tripod
                # tipping over (development seeds: 8° to 40° within 0.6 s): the push ends now
                moved = self._moved_in_task_m()
                at = f"at {self._push.describe()}" + (f", the body tilted {tilt:.1f}°" if tipping else "")
                if not self._push.at_force:
                    # the lead ran out with the force far below the limit: the leg is at its reach
                    # (or touches with another link), the object was never pressed: no movability test
                    self._push_open = True
                    self._go(Phase.RETREAT, f"push held {at} without the force to test the object")
                    return
                if moved >= self.settings.partial_push_thresh_m or self._carrying:
                    # it gave way in this task, then stopped (against a wall, another object, at
                    # the foot's reach), or a chain push stalled (which of the objects resists is
                    # not known): not immovable; the visual update and evaluation decide
                    self._push_open = True
                    self._go(
                        Phase.RETREAT,
                        f"push stalled {at} after moving the object {moved:.2f} m"
                        + (" in a chain push" if self._carrying else "")
                        + ": blocked, not immovable",
                    )
                    return
                self._end_carried()
                self.tracker.end_push(oid)
                self.tracker.mark_static(
                    oid,
                    f"push tipped the tripod {at}"
                    if tipping
                    else f"push stalled in contact for {self.settings.stall_window_s:.1f} s {at}",
                )
                self._rec.outcome = TaskOutcome.MARKED_STATIC
                self._rec.reason = f"push stalled in contact {at}"
                self._go(Phase.RETREAT, "stall: object marked static, aborting the push")
                return
        else:
            self._push.lose_contact(fb.foot_position)
        if self._elapsed < push.duration_s:
            return
        reached = fb.foot_position is None or (
            float(np.linalg.norm(push.points[-1] - fb.foot_position)) < PUSH_END_REACHED_M
        )
        # a foot held back in contact keeps pushing until it reaches the end or the stall window ends
        holding = fb.in_contact and self._push.watching and not reached
        hold_s = self._push.ramp_time_s + self.settings.stall_window_s + PUSH_HOLD_GRACE_S
        if holding and self._elapsed < push.duration_s + hold_s:
            return
        # the push stays open in the tracker until the foot is back: while the leg retreats it still
        # hides the object, and partial views would corrupt the visual update (it is taken after)
        self._push_open = True
        why = "push path complete" if reached or not holding else "push held without progress"
        self._missed = self._push.peak_force_n < self.settings.push_miss_force_n
        self._go(Phase.RETREAT, f"{why} (peak push force {self._push.peak_force_n:.0f} N)")

    def _push_force(self, fb: ControlFeedback) -> tuple[float, float]:
        """(estimated push force along the primitive, the tripod's limit now) in N."""
        assert self._prim is not None
        d = np.asarray(self._prim.direction_vec, dtype=np.float64)
        force = 0.0 if fb.foot_force is None else float(np.asarray(fb.foot_force)[:2] @ d[:2])
        s = self.settings
        if fb.stance_feet is None or fb.com is None or fb.foot_position is None:
            return force, s.push_max_force_n
        limit = tripod_push_limit_n(
            fb.com,
            fb.stance_feet,
            fb.foot_position,
            d,
            self._weight_n,
            s.push_stability_margin_m,
            s.push_stance_friction,
            s.push_max_force_n,
        )
        return force, limit

    def _on_retreat(self) -> None:
        assert self._seg is not None and self._prim is not None
        if self._retreat is None:
            self._retreat = self._retreat_path()
        traj = self._retreat
        target = traj.at(self._elapsed)
        self.request = ControlRequest(ControlMode.TRIPOD, self._seg.leg, target)
        pressed = self._retreat_pressed(target)
        if self._elapsed >= traj.duration_s or pressed:
            self._retreat = None
            if self._push_open:
                self._push_open = False
                self._end_push()
            self.request = ControlRequest(ControlMode.STAND)
            self._go(Phase.STAND_DOWN, pressed or "foot back at the safe stance")

    def _retreat_pressed(self, target: FloatArray) -> str:
        """Why the retreat ends before its path does, or "": the foot held above its target while
        it presses down on something (an object's top, a tread nose the path did not expect)."""
        fb, s = self.feedback, self.settings
        if fb.foot_force is None or fb.foot_position is None:
            return ""
        down = -float(fb.foot_force[2])
        above = float(fb.foot_position[2] - target[2])
        if down < s.retreat_press_force_n or above < s.retreat_press_lag_m:
            return ""
        return (
            f"the retreating foot pressed {down:.0f} N down on something {above * 100:.0f} cm above its path; "
            "the controller's return takes it home"
        )

    def _retreat_path(self) -> FootTrajectory:
        """The planned return path, or :func:`fallback_retreat` when the foot is not where that
        path starts (held back by an immovable object, or slipped)."""
        assert self._seg is not None and self._prim is not None
        planned = self._seg.retreat
        foot = self.feedback.foot_position
        if foot is None or float(np.linalg.norm(foot - planned.points[0])) < ON_PLANNED_RETREAT_M:
            return planned
        return fallback_retreat(foot, planned.points[-1], self._prim.direction_vec)

    def _end_carried(self) -> None:
        for c in self._carrying:
            self.tracker.end_push(c.object_id)
        self._carrying = ()

    def _end_push(self) -> None:
        assert self._rec is not None
        oid = self._rec.task.object_id
        self._end_carried()
        self.tracker.end_push(oid)
        obj = self.world.get(oid)
        self._predicted_center = np.array((obj.predicted_box or obj.box).center)
        self._visual_count0 = self.tracker.visual_update_count(oid)

    def _on_stand_down(self) -> None:
        self.request = ControlRequest(ControlMode.STAND)
        if not (self.feedback.standing or self._elapsed > self.settings.stand_timeout_s):
            return
        if self._rec is not None and self._rec.outcome is not None:
            # failed or stalled task: it ends here, with four feet down
            outcome, reason = self._rec.outcome, self._rec.reason
            oid = self._rec.task.object_id
            if outcome is TaskOutcome.MARKED_STATIC and self._box_at_push is not None and oid in self.world:
                # it did not move: the box seen before the push stands (the views since were taken
                # with the leg in front of it, and the push prediction does not apply)
                self.world.update_object(oid, "static_box", box=self._box_at_push, predicted_box=None)
            self._rec.outcome = None
            self._finish_task(outcome, reason)
            return
        if self._raise_after_stand:
            self._raise_after_stand = False
            self._go(Phase.PLAN_SEGMENT, f"four-leg stance; the push re-planned {self._raise_text()}")
            return
        self._reobserved = False
        self._observe_after_s = self._now
        self._go(Phase.OBSERVE, "four-leg stance; waiting for the visual update")

    def _on_observe(self) -> None:
        assert self._rec is not None
        oid = self._rec.task.object_id
        obj = self.world.get(oid) if oid in self.world else None
        if obj is None:
            self._finish_task(TaskOutcome.LOST, "object removed from the world model")
            return
        if obj.status is ObjectStatus.OFF_STAIRCASE:
            self._finish_task(TaskOutcome.CLEARED, "pushed off the staircase")
            return
        if self.tracker.visual_update_count(oid) > self._visual_count0:
            if self._predicted_center is not None:
                self._rec.prediction_errors_m.append(float(np.linalg.norm(obj.box.center - self._predicted_center)))
                self._predicted_center = None
            self._go(Phase.EVALUATE, "visual update received")
            return
        if self._elapsed > self.settings.observe_timeout_s:
            pose = (
                None
                if self._reobserved
                else (
                    self.tracker.reobservation_pose(oid)
                    or step_back_pose(self.feedback.body_pose, self.world.staircase(), self.settings.step_back_m)
                )
            )
            if pose is not None:
                self._reobserved = True
                self._walk_to(pose, self.settings.walk_timeout_s)
                self._go(Phase.REOBSERVE, f"no visual update; moving to re-observe from ({pose.x:.2f}, {pose.y:.2f})")
            elif obj.status is ObjectStatus.LOST:
                # the leg and body hide the object right after a push; it is lost only if the
                # post-push observation (and a re-observation) cannot find it again
                self._finish_task(TaskOutcome.LOST, obj.status_reason or "not re-detected after the push")
            else:
                self._go(Phase.EVALUATE, "no visual update; evaluating on the prediction")

    def _on_reobserve(self) -> None:
        status = self._walk_status()
        if status.finished or self._elapsed > self.settings.walk_timeout_s:
            self._go(Phase.OBSERVE, f"re-observation walk {status.state.value}")

    def _on_evaluate(self) -> None:
        assert self._rec is not None and self._prim is not None and self._seg is not None
        obj = self.world.get(self._rec.task.object_id)
        if obj.movability is Movability.STATIC:
            self._finish_task(TaskOutcome.MARKED_STATIC, obj.movability_reason or "marked static")
            return
        progress = self._progress_m()
        thresh = self.settings.partial_push_thresh_m
        remaining = self._prim.length_m - progress
        fresh = obj.primitive(self._rec.task.direction)
        if fresh is not None and float(np.linalg.norm(fresh.path[0].center[:2] - obj.box.center[:2])) > (
            FRESH_PRIMITIVE_M
        ):
            fresh = None  # not (yet) computed from where the object is now
        if (
            remaining <= thresh
            and fresh is not None
            and fresh.length_m > thresh
            and (self._rec.extensions < self.settings.max_retries)
        ):
            # the newest view has more room in this direction than the view the task started
            # from (a tread end hidden behind the object then, a wall seen since): push on
            self._rec.extensions += 1
            self._prim = fresh
            self._go(
                Phase.PLAN_SEGMENT,
                f"at the primitive's end, but the newest view leaves "
                f"{fresh.length_m:.2f} m more: extension {self._rec.extensions}",
            )
        elif (
            remaining <= thresh
            and remaining > self.settings.top_up_short_m
            and self._prim.end_reason is PrimitiveEnd.COLLISION
            and self._rec.retries < self.settings.max_retries
        ):
            self._rec.retries += 1
            self._go(
                Phase.PLAN_SEGMENT,
                f"{remaining * 100:.1f} cm short of a primitive stopped by a wall or an object: "
                f"top-up push (retry {self._rec.retries})",
            )
        elif remaining <= thresh:
            self._finish_task(TaskOutcome.CLEARED, f"at the primitive's end ({remaining * 100:.1f} cm short)")
        elif progress >= self._seg.push_to_m - thresh:
            self._go(Phase.PLAN_SEGMENT, f"segment done at {progress:.2f} m; next segment")
        elif self._missed and not self._rec.top_tried:
            # the foot went through without touching (the open side of a hollow frame): the same
            # push again would too; the retry goes to the object's top edge (no retry counted)
            self._rec.at_top = self._rec.top_tried = True
            self._go(
                Phase.PLAN_SEGMENT,
                f"partial push ({progress:.2f} m) and the foot met nothing "
                f"(peak {self._push.peak_force_n:.0f} N): pushing at the object's top edge",
            )
        else:
            self._rec.retries += 1
            if self._rec.retries > self.settings.max_retries:
                self._finish_task(
                    TaskOutcome.NOT_CLEARED,
                    f"partial push: {progress:.2f} of {self._prim.length_m:.2f} m after "
                    f"{self.settings.max_retries} retries",
                )
            else:
                self._go(
                    Phase.PLAN_SEGMENT,
                    f"partial push ({progress:.2f} m, expected {self._seg.push_to_m:.2f} m): retry {self._rec.retries}",
                )

    def _on_climb(self) -> None:
        status = self._walk_status()
        if status.state is WalkState.DONE:
            self.climbed = True
            self._go(Phase.DONE, "climbed the staircase")
        elif status.state is WalkState.FAILED or self._elapsed > self.settings.climb_timeout_s:
            self._go(Phase.DONE, f"climb failed: {status.reason or 'timeout'}")


@dataclass(frozen=True)
class PhaseRow:
    """One row of Algorithm 1: the phase's tick handler and the phases it may go to (and why)."""

    handler: Callable[[TaskPlanExecutor], None]
    next: Mapping[Phase, str]


#: every non-terminal phase may also abort the run: the robot fell (or, at START, no feasible plan)
ABORT = {Phase.FAILED: "the robot fell, or the plan is infeasible (the control task stops the robot)"}
#: a task that ends goes to the next one
TASK_ENDS = "task ends: cleared, marked static, lost or not cleared"

#: Algorithm 1 as a table: phase → handler → possible next phases with their reasons.
PHASES: Mapping[Phase, PhaseRow] = {
    Phase.START: PhaseRow(TaskPlanExecutor._on_start, {
        Phase.NEXT_TASK: "task plan built from the world model", **ABORT}),
    Phase.NEXT_TASK: PhaseRow(TaskPlanExecutor._on_next_task, {
        Phase.PLAN_SEGMENT: "the next task's object has a primitive in the task's direction",
        Phase.NEXT_TASK: "the object is lost, static, already off the staircase or has no such primitive",
        Phase.CLIMB: "all tasks done; the cleared corridor leads up the stairs",
        Phase.DONE: "all tasks done; no climb (disabled, or no corridor wide enough)", **ABORT}),
    Phase.PLAN_SEGMENT: PhaseRow(TaskPlanExecutor._on_plan_segment, {
        Phase.ALIGN: "leg, stance and foot paths planned; walking to the stance",
        Phase.PLAN_SEGMENT: "no foot path before the first push: trying the other direction, or a chain "
                            "push that carries the neighbours pressed against the object; no push at "
                            "the object's top edge: at the planned height",
        Phase.NEXT_TASK: "no foot path either way before the first push: the task waits, once, behind the others",
        Phase.STAND_DOWN: "no foot path: the task fails on four legs", **ABORT}),
    Phase.ALIGN: PhaseRow(TaskPlanExecutor._on_align, {
        Phase.TRIPOD_ENTER: "at the stance",
        Phase.STAND_DOWN: "the walk failed or timed out", **ABORT}),
    Phase.TRIPOD_ENTER: PhaseRow(TaskPlanExecutor._on_tripod_enter, {
        Phase.APPROACH: "tripod stance established",
        Phase.STAND_DOWN: "no tripod stance within the timeout", **ABORT}),
    Phase.APPROACH: PhaseRow(TaskPlanExecutor._on_approach, {
        Phase.PUSH: "foot at the primitive's start; the tracker's push begins",
        Phase.RETREAT: "contact before the push's start, or the body tilts (a leg link caught): the task "
                       "ends, or (a link caught) the push is re-planned higher", **ABORT}),
    Phase.PUSH: PhaseRow(TaskPlanExecutor._on_push, {
        Phase.RETREAT: "push path complete, held without progress, or stalled (moved: blocked; "
                       "not moved: marked static)", **ABORT}),
    Phase.RETREAT: PhaseRow(TaskPlanExecutor._on_retreat, {
        Phase.STAND_DOWN: "foot back at the safe stance; the tracker's push ends", **ABORT}),
    Phase.STAND_DOWN: PhaseRow(TaskPlanExecutor._on_stand_down, {
        Phase.OBSERVE: "four-leg stance; waiting for the visual update",
        Phase.PLAN_SEGMENT: "a leg link caught on the approach: the push re-planned higher",
        Phase.NEXT_TASK: f"{TASK_ENDS} (it failed or stalled)", **ABORT}),
    Phase.OBSERVE: PhaseRow(TaskPlanExecutor._on_observe, {
        Phase.EVALUATE: "visual update received, or none and the prediction stands",
        Phase.REOBSERVE: "no visual update: walking to a pose that sees the predicted box",
        Phase.NEXT_TASK: f"{TASK_ENDS} (pushed off the staircase, or lost)", **ABORT}),
    Phase.REOBSERVE: PhaseRow(TaskPlanExecutor._on_reobserve, {
        Phase.OBSERVE: "re-observation walk finished", **ABORT}),
    Phase.EVALUATE: PhaseRow(TaskPlanExecutor._on_evaluate, {
        Phase.PLAN_SEGMENT: "next segment, a retry after a partial push (at the object's top edge when the "
                            "foot met nothing), a top-up short of a wall, or an extension past the primitive's end",
        Phase.NEXT_TASK: f"{TASK_ENDS} (at the primitive's end, static, or out of retries)", **ABORT}),
    Phase.CLIMB: PhaseRow(TaskPlanExecutor._on_climb, {
        Phase.DONE: "climbed, or the climb failed", **ABORT}),
    Phase.DONE: PhaseRow(TaskPlanExecutor._on_terminal, {}),
    Phase.FAILED: PhaseRow(TaskPlanExecutor._on_terminal, {}),
}  # fmt: skip
