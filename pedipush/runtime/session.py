"""A push run: wires perception, tracking, control and the executor onto one backend and runs them."""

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
from hal.registry import Backend
from pedipush.config import PedipushConfig, RuntimeMode
from pedipush.control.contact import ResidualContactEstimator
from pedipush.control.observation import ObservationBuilder, staircase_terrain
from pedipush.control.pedipulator import JointLimits
from pedipush.control.policies import make_pedipulator
from pedipush.control.rigid_body import RigidBodyModel
from pedipush.perception.pipeline import Perception
from pedipush.planning.executor import Phase, TaskPlanExecutor
from pedipush.planning.executor_ports import SE2, ControlRequest
from pedipush.planning.foot_path_planners import ExecutorSegmentPlanner
from pedipush.planning.task_plan import TaskPlan, explicit_plan, plan_tasks
from pedipush.runtime.control_task import ControlTask
from pedipush.runtime.recorder import Recorder
from pedipush.runtime.scheduler import Mailbox, Scheduler, Task
from pedipush.scene import CameraSpec
from pedipush.tracking.detection import Detection
from pedipush.tracking.tracker import Tracker
from pedipush.tracking.visibility import CameraModel
from pedipush.world.geometry import OrientedBox
from pedipush.world.model import WorldModel

log = logging.getLogger(__name__)


@dataclass
class RunOptions:
    out_dir: Path | None = None
    plan: str | None = None  # explicit "ID:left,ID:right"
    timeout_s: float = 400.0  # clock seconds
    warmup_frames: int = 10  # perception cycles with a staircase before the plan (spurious early objects get lost)
    rerun: bool = True
    progress: Callable[[str], None] | None = None
    on_plan: Callable[[WorldModel], None] | None = None  # e.g. evaluation matching ids to truth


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


class PushSession:
    """One run of Algorithm 1 on ``backend`` (sim, fake or Spot), in lockstep or realtime."""

    def __init__(
        self,
        cfg: PedipushConfig,
        backend: Backend,
        camera_spec: CameraSpec,
        options: RunOptions | None = None,
    ) -> None:
        self.cfg, self.backend = cfg, backend
        self.opts = options or RunOptions()
        self.world = WorldModel()
        self.perception = Perception(cfg.perception)
        self.tracker = Tracker(self.world, cfg.tracking, CameraModel.from_spec(camera_spec))
        self.rigid = RigidBodyModel()
        self.policy = make_pedipulator(cfg, self.rigid)
        self.estimator = ResidualContactEstimator(cfg.control.contact, self.rigid, JointLimits(cfg.robot))
        self.builder = ObservationBuilder(cfg.control.height_scan)
        self.planner = ExecutorSegmentPlanner(cfg.planning)
        self._request: Mailbox[ControlRequest] = Mailbox()
        self._request.put(ControlRequest())
        self.executor = TaskPlanExecutor(
            backend.robot,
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
        self.control = ControlTask(backend.robot, self.policy, self.estimator, self.builder, self.rigid,
                                   request=self._request_value,
                                   policy_every=round(self.control_rate_hz / rates.control))
        self.recorder = Recorder(self.opts.out_dir, rerun=self.opts.rerun) if self.opts.out_dir else None
        self._frames_with_stairs = 0
        self.perception_errors = 0
        self._terrain_set = False
        self._n_transitions = 0
        self._initial: dict[int, OrientedBox] = {}
        self._last_progress = ""
        self._push_snapshot_done = False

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
                self.backend.clock.now_s(),
                "plan",
                tasks=[
                    {"object": t.object_id, "direction": t.direction.value, "reason": t.reason}
                    for t in plan.tasks
                ],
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
    def _perception_tick(self, now_s: float) -> None:
        cam = self.backend.camera
        if cam is None:
            return
        frame = cam.read_latest(max_age_s=2.5 / self.cfg.runtime.rates_hz.perception)
        if frame is None:
            return
        state = self.control.latest_state.get()
        robot_pts = None
        if state is not None:
            q = self.rigid.config(state.body.position, state.body.quaternion, state.joints.position)
            robot_pts = self.rigid.leg_segments(q)
        try:
            result = self.perception.process(frame, robot_points=robot_pts)
        except (ValueError, ArithmeticError, IndexError, RuntimeError) as e:
            # a bad frame must not stop the robot: drop it, say so, count it in the summary
            self.perception_errors += 1
            log.error("perception failed on the frame at t=%.2f, frame dropped: %s: %s", frame.stamp_s,
                      type(e).__name__, e, exc_info=log.isEnabledFor(logging.DEBUG))
            return
        if result.staircase is None:
            return  # no stair frame yet: boxes are stair-locked and clutter is undefined without treads
        self.world.set_staircase(result.staircase)
        if result.ground_z is not None:
            self.world.set_ground(result.ground_z)
        self._frames_with_stairs += 1
        if not self._terrain_set or self._frames_with_stairs % 10 == 0:
            self.builder.set_terrain(staircase_terrain(self.world.staircases(), result.ground_z or 0.0))
            self._terrain_set = True
        report = self.tracker.update(
            [Detection.from_cluster(c) for c in result.clusters], frame.stamp_s, frame.sensor_pose
        )
        if self.recorder is not None:
            self.recorder.log_cloud(frame)
            self.recorder.log_world(now_s, self.world)
            for oid, why in report.lost:
                self.recorder.event(now_s, "lost", object=oid, reason=why)
            for oid, why in report.off_staircase:
                self.recorder.event(now_s, "off_staircase", object=oid, reason=why)

    def _executor_tick(self, now_s: float) -> None:
        fb = self.control.feedback.get()
        if fb is not None:
            self.executor.feedback = fb
        if self.executor.phase is Phase.START and self._frames_with_stairs < self.opts.warmup_frames:
            return
        self.executor.tick(now_s)
        self._request.put(self.executor.request)
        self._after_tick(now_s)

    def _after_tick(self, now_s: float) -> None:
        new = self.executor.transitions[self._n_transitions :]
        self._n_transitions = len(self.executor.transitions)
        rec = self.recorder
        for tr in new:
            if rec is not None:
                rec.event(
                    tr.t_s,
                    "phase",
                    source=tr.source.value,
                    target=tr.target.value,
                    object=tr.object_id,
                    reason=tr.reason,
                )
                seg = getattr(self.executor, "_seg", None)
                path = None if seg is None else np.vstack([seg.approach.points, seg.push.points])
                if tr.target is Phase.PUSH:
                    rec.snapshot("before_push", self.world, self._initial, path, f"before push: {tr.reason}")
                    self._push_snapshot_done = False
                elif tr.target is Phase.EVALUATE:
                    rec.snapshot("after_visual_update", self.world, self._initial, path, tr.reason)
        if rec is not None and self.executor.phase is Phase.PUSH and not self._push_snapshot_done:
            seg = getattr(self.executor, "_seg", None)
            if seg is not None and now_s - self.executor.transitions[-1].t_s > seg.push.duration_s / 2:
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
            Task("perception", rates.perception, self._perception_tick, "perception"),
        ]
        sched = Scheduler(self.backend.clock, tasks)
        t0_wall, t0 = time.perf_counter(), self.backend.clock.now_s()
        try:
            if self.cfg.runtime.mode is RuntimeMode.REALTIME:
                sched.run_realtime(lambda: self.executor.finished, self.opts.timeout_s)
            else:
                sched.run_lockstep(lambda: self.executor.finished, self.opts.timeout_s)
        except BaseException:
            log.error("run aborted: commanding a safe stop")
            self.backend.robot.safe_stop()
            raise
        if not self.executor.finished:
            self.executor.failure = self.executor.failure or f"timed out after {self.opts.timeout_s:.0f} s"
            self.backend.robot.safe_stop()
        elif self.control.in_joint_control:
            self.backend.robot.safe_stop()  # leave joint control in a four-leg stance
        ex = self.executor
        return RunResult(
            success_run=ex.phase is Phase.DONE and not ex.failure,
            failure=ex.failure,
            climbed=ex.climbed,
            sim_time_s=self.backend.clock.now_s() - t0,
            wall_time_s=time.perf_counter() - t0_wall,
            rates=sched.rates.report(),
            perception_errors=self.perception_errors,
            records=list(ex.records),
            world=self.world,
            initial_ids=dict(self._initial),
            out_dir=self.opts.out_dir,
        )

    def close(self, summary: dict[str, Any]) -> None:
        if self.recorder is not None:
            summary = {"pedipush_version": pedipush.__version__, **summary}
            self.recorder.finish(summary)
