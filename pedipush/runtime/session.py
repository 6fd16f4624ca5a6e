"""A push run: wires perception, tracking, control and the executor onto a robot, camera and clock."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import pedipush
from hal.protocols import Clock, DepthCamera, Robot
from pedipush.config import PedipushConfig, RuntimeMode
from pedipush.control.contact import ResidualContactEstimator
from pedipush.control.observation import ObservationBuilder
from pedipush.control.pedipulator import JointLimits
from pedipush.control.policies import make_pedipulator
from pedipush.control.rigid_body import RigidBodyModel
from pedipush.perception.pipeline import Perception
from pedipush.perception.primitives import primitive_tracer
from pedipush.planning.executor import Phase, TaskPlanExecutor
from pedipush.planning.executor_ports import ControlMode, ControlRequest
from pedipush.planning.executor_types import Transition
from pedipush.planning.foot_path_planners import ExecutorSegmentPlanner
from pedipush.planning.task_plan import TaskPlan, explicit_plan, plan_tasks
from pedipush.runtime.control_task import ControlTask
from pedipush.runtime.determinism import reproducible_threads
from pedipush.runtime.perception_task import PerceptionTask
from pedipush.runtime.perception_worker import PerceptionWorker, PerceptionWorkerError
from pedipush.runtime.priority import freeze_heap, make_thread_realtime, reset_thread_scheduling, unfreeze_heap
from pedipush.runtime.rates import RateKeeper
from pedipush.runtime.recorder import Recorder
from pedipush.runtime.recorder_process import RecorderProcess
from pedipush.runtime.scheduler import Mailbox, Scheduler, Task
from pedipush.scene import CameraSpec
from pedipush.tracking.tracker import Tracker
from pedipush.tracking.visibility import CameraModel
from pedipush.world.geometry import SE2, OrientedBox
from pedipush.world.model import WorldModel

log = logging.getLogger(__name__)


@dataclass
class RunOptions:
    out_dir: Path | None = None
    plan: str | None = None  # explicit "ID:left,ID:right"
    timeout_s: float = 400.0  # clock seconds
    warmup_frames: int = 10  # perception cycles with a staircase before the plan (spurious early objects get lost)
    rerun: bool = True  # a rerun (.rrd) recording in out_dir
    snapshots: bool = True  # world-model snapshot PNGs in out_dir (plan, before / during / after each push)
    progress: Callable[[str], None] | None = None
    on_plan: Callable[[WorldModel], None] | None = None  # e.g. evaluation matching ids to truth
    #: every executor transition with the world model right after it (e.g. a judge's per-push errors)
    on_transition: Callable[[Transition, WorldModel], None] | None = None


@dataclass
class RunResult:
    success_run: bool  # the executor finished (DONE) without a run failure
    failure: str
    climbed: bool
    sim_time_s: float
    wall_time_s: float
    rates: dict[str, dict[str, float | int]]
    records: list[Any]
    world: WorldModel
    initial_ids: dict[int, OrientedBox] = field(default_factory=dict)
    out_dir: Path | None = None
    perception_errors: int = 0  # frames dropped because perception failed on them
    falls: int = 0  # times the body tilt passed the fall threshold


class PushSession:
    """One run of Algorithm 1 on a robot, its depth camera and the clock that paces them (sim, fake
    or Spot: the session never knows which), in lockstep or realtime.

    ``camera_spec`` is the depth camera's model (resolution, field of view, mount) for visibility.
    """

    def __init__(
        self,
        cfg: PedipushConfig,
        robot: Robot,
        camera: DepthCamera | None,
        clock: Clock,
        camera_spec: CameraSpec | None = None,
        options: RunOptions | None = None,
    ) -> None:
        self.cfg = cfg
        self.robot, self.camera, self.clock = robot, camera, clock
        camera_spec = camera_spec if camera_spec is not None else CameraSpec()
        self.opts = options or RunOptions()
        self.world = WorldModel()
        self.perception = Perception(cfg.perception)
        self.tracker = Tracker(
            self.world, cfg.tracking, CameraModel.from_spec(camera_spec), primitive_tracer(cfg.perception)
        )
        self.rigid = RigidBodyModel()
        self.policy = make_pedipulator(cfg, self.rigid)
        self.estimator = ResidualContactEstimator(cfg.control.contact, self.rigid, JointLimits(cfg.robot))
        self.builder = ObservationBuilder(cfg.control.height_scan)
        self.planner = ExecutorSegmentPlanner(cfg.planning, approach_line_m=cfg.executor.approach_line_m)
        self._request: Mailbox[ControlRequest] = Mailbox()
        self._request.put(ControlRequest())
        self.executor = TaskPlanExecutor(
            self.world,
            self.tracker,
            self.planner,
            cfg.executor,
            plan_factory=self._make_plan,
            climb_goal=self._climb_goal,
        )
        rates = cfg.runtime.rates_hz
        #: the control task runs at the contact estimator's rate; the policy at the control rate
        self.control_rate_hz = max(rates.control, cfg.control.contact.rate_hz)
        self.control = ControlTask(
            self.robot,
            self.policy,
            self.estimator,
            self.builder,
            self.rigid,
            request=self._request_value,
            policy_every=round(self.control_rate_hz / rates.control),
            foot_speed_m_s=cfg.control.model_based.max_foot_speed_m_s,
        )
        self.realtime = cfg.runtime.mode is RuntimeMode.REALTIME
        rt = cfg.runtime.realtime
        self.recorder: Recorder | RecorderProcess | None = None
        if self.opts.out_dir is not None:
            if self.realtime and rt.recorder_process:
                self.recorder = RecorderProcess(
                    self.opts.out_dir,
                    rerun=self.opts.rerun,
                    queue_size=rt.recorder_queue,
                    start_method=rt.start_method,
                    nice=rt.recorder_nice,
                    drain_timeout_s=rt.recorder_drain_timeout_s,
                    snapshots=self.opts.snapshots,
                )
            else:
                self.recorder = Recorder(self.opts.out_dir, rerun=self.opts.rerun, snapshots=self.opts.snapshots)
        self.rates = RateKeeper()
        #: realtime: perception (open3d holds the GIL for long stretches) runs in a child process
        self.worker: PerceptionWorker | None = None
        if self.realtime and rt.perception_worker and self.camera is not None:
            w, h = camera_spec.resolution
            self.worker = PerceptionWorker(
                cfg.perception,
                capacity_points=w * h,
                start_method=rt.start_method,
                nice=rt.worker_nice,
                reply_timeout_s=rt.worker_reply_timeout_s,
            )
            self.worker.start()  # boots (imports) while the rest is built; run() waits for it
        self.perception_task = PerceptionTask(
            self.camera,
            self.perception if self.worker is None else None,
            self.world,
            self.tracker,
            self.builder,
            self.rigid,
            self.control.latest_state,
            rates.perception,
            self.rates,
            recorder=self.recorder,
            worker=self.worker,
        )
        self._n_transitions = 0
        self._initial: dict[int, OrientedBox] = {}
        self._last_progress = ""
        self._push_snapshot_done = False

    @property
    def perception_errors(self) -> int:
        return self.perception_task.errors

    # ------------------------------------------------------------------ plan and goals
    def _request_value(self) -> ControlRequest:
        req = self._request.get()
        return req if req is not None else ControlRequest()

    def _make_plan(self, world: WorldModel) -> TaskPlan:
        plan = explicit_plan(world, self.opts.plan) if self.opts.plan else plan_tasks(world)
        self._initial = {o.id: o.box for o in world.objects()}
        if self.opts.on_plan is not None:
            self.opts.on_plan(world)
        if self.recorder is not None:
            self.recorder.event(
                self.clock.now_s(),
                "plan",
                tasks=[{"object": t.object_id, "direction": t.direction.value, "reason": t.reason} for t in plan.tasks],
                blocked=plan.blocked_reason,
            )
            self.recorder.snapshot("plan", world, title="task plan")
        return plan

    def _climb_goal(self, world: WorldModel) -> list[SE2]:
        """Line up on the cleared corridor in front of the stairs, then walk up to the landing."""
        s = world.staircase()
        if s is None:
            return []
        n = s.total_steps or s.steps_seen
        landing = 0.3 if math.isnan(s.top_landing_m) else min(s.top_landing_m / 2, 0.5)
        y = self.executor.plan.corridor_center_y_m if self.executor.plan else s.y_center_m
        start, top = s.to_odom([[-0.6, y, 0.0], [n * s.run_m + landing, y, n * s.rise_m]])
        return [SE2(float(start[0]), float(start[1]), s.yaw), SE2(float(top[0]), float(top[1]), s.yaw)]

    # ------------------------------------------------------------------ tasks
    def _executor_tick(self, now_s: float) -> None:
        fb = self.control.feedback.get()
        if fb is not None:
            self.executor.feedback = fb
        if self.executor.phase is Phase.START and self.perception_task.frames_with_stairs < self.opts.warmup_frames:
            return
        self.executor.tick(now_s)
        self._request.put(self.executor.request)
        self._after_tick(now_s)

    def _after_tick(self, now_s: float) -> None:
        new = self.executor.transitions[self._n_transitions :]
        self._n_transitions = len(self.executor.transitions)
        rec = self.recorder
        for tr in new:
            if self.opts.on_transition is not None:
                self.opts.on_transition(tr, self.world)
            if rec is not None:
                rec.event(
                    tr.t_s,
                    "phase",
                    source=tr.source.value,
                    target=tr.target.value,
                    object=tr.object_id,
                    reason=tr.reason,
                )
                seg = self.executor.segment
                path = None if seg is None else np.vstack([seg.approach.points, seg.push.points])
                if tr.target is Phase.PUSH:
                    rec.snapshot("before_push", self.world, self._initial, path, f"before push: {tr.reason}")
                    self._push_snapshot_done = False
                elif tr.target is Phase.EVALUATE:
                    rec.snapshot("after_visual_update", self.world, self._initial, path, tr.reason)
        if rec is not None and self.executor.phase is Phase.PUSH and not self._push_snapshot_done:
            seg = self.executor.segment
            if seg is not None and now_s - self.executor.phase_started_s > seg.push.duration_s / 2:
                rec.snapshot(
                    "predicted_during_push",
                    self.world,
                    self._initial,
                    seg.push.points,
                    "predicted during push",
                )
                self._push_snapshot_done = True
        line = self.executor.progress_line()
        if self.opts.progress is not None and line != self._last_progress:
            self._last_progress = line
            self.opts.progress(line)

    # ------------------------------------------------------------------ run
    def run(self) -> RunResult:
        rates = self.cfg.runtime.rates_hz
        tasks = [
            Task("control", self.control_rate_hz, self.control.tick, "control"),
            Task("executor", rates.executor, self._executor_tick, "executor"),
            Task("perception", rates.perception, self.perception_task.tick, "perception"),
        ]
        sched = Scheduler(self.clock, tasks, rates=self.rates)
        t0_wall, t0 = time.perf_counter(), self.clock.now_s()

        def should_stop() -> bool:
            # an aborted run ends once the control task has served the executor's stop request
            stopping = self.executor.request.mode is ControlMode.STOP and not self.control.stopped
            return (self.executor.finished and not stopping) or bool(self.perception_task.failure)

        try:
            if self.worker is not None:
                try:
                    self.worker.wait_ready(self.cfg.runtime.realtime.worker_start_timeout_s)
                except PerceptionWorkerError as e:
                    self.perception_task.failure = str(e)
            if self.perception_task.failure:
                pass  # nothing ran: the robot was never commanded; the run ends with the reason
            elif self.realtime:
                freeze_heap()  # no full-heap GC pause in the control thread
                raised = self._thread_init("executor")  # this (main) thread runs the executor group
                try:
                    sched.run_realtime(should_stop, self.opts.timeout_s, thread_init=self._thread_init)
                finally:
                    if raised:
                        reset_thread_scheduling()
                    unfreeze_heap()
            else:
                with reproducible_threads():  # a seed gives the same run, to the bit
                    sched.run_lockstep(should_stop, self.opts.timeout_s)
        except BaseException:
            log.error("run aborted: commanding a safe stop")
            self.robot.safe_stop()
            raise
        finally:
            self._stop_worker()
        if self.perception_task.failure and not self.executor.finished:
            self.executor.failure = self.executor.failure or self.perception_task.failure
            log.error("run ended: %s; commanding a safe stop", self.perception_task.failure)
            self.robot.safe_stop()
        elif not self.executor.finished:
            self.executor.failure = self.executor.failure or f"timed out after {self.opts.timeout_s:.0f} s"
            self.robot.safe_stop()
        elif self.control.in_joint_control or (
            self.executor.request.mode is ControlMode.STOP and not self.control.stopped
        ):
            self.robot.safe_stop()  # leave joint control in a four-leg stance (or the unserved stop)
        ex = self.executor
        return RunResult(
            success_run=ex.phase is Phase.DONE and not ex.failure,
            failure=ex.failure,
            climbed=ex.climbed,
            sim_time_s=self.clock.now_s() - t0,
            wall_time_s=time.perf_counter() - t0_wall,
            rates=sched.rates.report(),
            perception_errors=self.perception_errors,
            falls=self.control.falls,
            records=list(ex.records),
            world=self.world,
            initial_ids=dict(self._initial),
            out_dir=self.opts.out_dir,
        )

    def _thread_init(self, group: str) -> bool:
        """The calling thread's scheduling for ``group``; whether a real-time policy was applied."""
        rt = self.cfg.runtime.realtime
        if group == "control":
            return make_thread_realtime(rt.robot_sched, rt.robot_priority, group)
        return make_thread_realtime(rt.executor_sched, rt.executor_priority, group)

    def _stop_worker(self) -> None:
        w = self.worker
        if w is None:
            return
        lat = np.asarray(self.perception_task.latencies_s) * 1e3
        if lat.size:
            log.info(
                "perception worker: %d frames sent, %d replies (%d dropped on errors), latency p50 %.0f ms p99 %.0f ms",
                w.frames_sent,
                w.replies,
                w.errors,
                np.percentile(lat, 50),
                np.percentile(lat, 99),
            )
        w.close()

    def shutdown(self) -> None:
        """Stop every child process this session started (idempotent; for every exit path)."""
        self._stop_worker()
        if isinstance(self.recorder, RecorderProcess):
            self.recorder.close()

    def close(self, summary: dict[str, Any]) -> None:
        """Write the summary and finish the recording (waits for a recorder process to write all)."""
        if self.recorder is not None:
            summary = {"pedipush_version": pedipush.__version__, **summary}
            self.recorder.finish(summary)
        self.shutdown()
