"""The perception task: camera → perception (in process, or in the worker) → world model and tracker."""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np

from hal.protocols import DepthCamera
from hal.types import PointCloudFrame, RobotState
from pedipush.control.observation import ObservationBuilder, staircase_terrain
from pedipush.control.rigid_body import RigidBodyModel
from pedipush.perception.pipeline import Perception, PerceptionResult
from pedipush.runtime.perception_worker import FRAME_ERRORS, PerceptionWorker, PerceptionWorkerError
from pedipush.runtime.rates import RateKeeper
from pedipush.runtime.scheduler import Mailbox
from pedipush.tracking.detection import Detection
from pedipush.tracking.tracker import Tracker
from pedipush.world.geometry import FloatArray
from pedipush.world.model import WorldModel

log = logging.getLogger(__name__)

#: the terrain the policy's height scan sees is rebuilt from the staircase every this many frames
TERRAIN_EVERY = 10


class PerceptionTask:
    """One ``tick`` per perception period.

    In process (lockstep, or realtime with the worker off): read the latest frame, process it,
    apply the result. With a :class:`PerceptionWorker`: apply the worker's reply when it has
    come, then hand it the newest frame if it is idle (a frame that finds it busy is not even
    read: latest-value semantics); the tick never waits for perception. A worker that dies or
    hangs sets ``failure`` (the session ends the run with it and stops the robot safely).

    Rates: ``tracking`` (tracker.update, here) and ``perception_worker`` (process() in the
    worker) are added to ``rates`` next to the scheduler's own ``perception`` entry.
    """

    def __init__(
        self,
        camera: DepthCamera | None,
        perception: Perception | None,
        world: WorldModel,
        tracker: Tracker,
        builder: ObservationBuilder,
        rigid: RigidBodyModel,
        latest_state: Mailbox[RobotState],
        rate_hz: float,
        rates: RateKeeper,
        recorder: Any = None,
        worker: PerceptionWorker | None = None,
    ) -> None:
        if perception is None and worker is None:
            raise ValueError("perception task needs a Perception or a PerceptionWorker")
        self.camera, self.perception, self.worker = camera, perception, worker
        self.world, self.tracker, self.builder, self.rigid = world, tracker, builder, rigid
        self.latest_state, self.rate_hz, self.recorder = latest_state, rate_hz, recorder
        self.rates = rates
        self.frames_with_stairs = 0
        self.errors = 0  # frames dropped because perception failed on them
        self.failure = ""  # set when the worker is gone: the run must end
        self.latencies_s: list[float] = []  # worker: submit → reply
        self._terrain_set = False
        self._inflight: PointCloudFrame | None = None

    def tick(self, now_s: float) -> None:
        if self.failure or self.camera is None:
            return
        if self.worker is not None:
            self._tick_worker(now_s)
            return
        frame = self._read()
        if frame is None:
            return
        assert self.perception is not None
        try:
            result = self.perception.process(frame, robot_points=self._robot_points())
        except FRAME_ERRORS as e:
            # a bad frame must not stop the robot: drop it, say so, count it in the summary
            self._dropped(frame.stamp_s, f"{type(e).__name__}: {e}")
            return
        self._apply(result, frame.stamp_s, frame.sensor_pose, now_s, frame)

    def _tick_worker(self, now_s: float) -> None:
        w = self.worker
        assert w is not None
        try:
            reply = w.poll()
            if reply is not None:
                frame, self._inflight = self._inflight, None
                self.latencies_s.append(reply.latency_s)
                self.rates.stats("perception_worker", 1.0 / self.rate_hz).record(reply.compute_s)
                if reply.error:
                    self._dropped(reply.stamp_s, reply.error)
                else:
                    self._apply(reply.result, reply.stamp_s, reply.sensor_pose, now_s, frame)
            if w.busy:
                return
            frame = self._read()
            if frame is not None and w.submit(frame, self._robot_points()):
                self._inflight = frame
        except PerceptionWorkerError as e:
            self.failure = str(e)
            log.error("perception: %s; the run ends", e)

    def _read(self) -> PointCloudFrame | None:
        assert self.camera is not None
        return self.camera.read_latest(max_age_s=2.5 / self.rate_hz)

    def _robot_points(self) -> FloatArray | None:
        state = self.latest_state.get()
        if state is None:
            return None
        q = self.rigid.config(state.body.position, state.body.quaternion, state.joints.position)
        return np.asarray(self.rigid.leg_segments(q))

    def _dropped(self, stamp_s: float, why: str) -> None:
        self.errors += 1
        log.error("perception failed on the frame at t=%.2f, frame dropped: %s", stamp_s, why)

    def _apply(
        self,
        result: PerceptionResult,
        stamp_s: float,
        sensor_pose: FloatArray,
        now_s: float,
        frame: PointCloudFrame | None,
    ) -> None:
        if result.staircase is None:
            return  # no stair frame yet: boxes are stair-locked and clutter is undefined without treads
        t0 = time.perf_counter()
        report = self.tracker.observe(
            result.staircase,
            result.ground_z,
            [Detection.from_cluster(c) for c in result.clusters],
            stamp_s,
            sensor_pose,
        )
        self.rates.stats("tracking", 1.0 / self.rate_hz).record(time.perf_counter() - t0)
        self.frames_with_stairs += 1
        if not self._terrain_set or self.frames_with_stairs % TERRAIN_EVERY == 0:
            self.builder.set_terrain(staircase_terrain(self.world.staircases(), result.ground_z or 0.0))
            self._terrain_set = True
        rec = self.recorder
        if rec is not None:
            if frame is not None:
                rec.log_cloud(frame)
            rec.log_world(now_s, self.world)
            for oid, why in report.lost:
                rec.event(now_s, "lost", object=oid, reason=why)
            for oid, why in report.off_staircase:
                rec.event(now_s, "off_staircase", object=oid, reason=why)
