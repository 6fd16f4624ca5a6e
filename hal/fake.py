"""In-memory ``fake`` backend: scripted robot state and camera frames for tests above the HAL."""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hal.errors import CommandRejectedError, NotConnectedError, SafetyStopError
from hal.lifecycle import ContextLifecycle
from hal.registry import Backend
from hal.types import (
    NUM_JOINTS,
    BodyState,
    JointCommand,
    JointState,
    PointCloudFrame,
    RobotState,
    WalkGoal,
    WalkState,
    WalkStatus,
    yaw_to_quat,
)

log = logging.getLogger(__name__)

STANDING_POSE = np.array([0.0, 1.04, -1.8] * 4)


class ManualClock:
    """A clock that only moves when told (``advance``) or asked to sleep."""

    def __init__(self, t0_s: float = 0.0) -> None:
        self._t = t0_s

    def now_s(self) -> float:
        return self._t

    def sleep_until(self, t_s: float) -> None:
        self._t = max(self._t, t_s)

    def advance(self, dt_s: float) -> None:
        self._t += dt_s


def default_state(
    stamp_s: float = 0.0, xy_yaw: tuple[float, float, float] = (0.0, 0.0, 0.0), height_m: float = 0.46
) -> RobotState:
    x, y, yaw = xy_yaw
    return RobotState(
        stamp_s=stamp_s,
        joints=JointState(STANDING_POSE, np.zeros(NUM_JOINTS), np.zeros(NUM_JOINTS)),
        body=BodyState(np.array([x, y, height_m]), yaw_to_quat(yaw), np.zeros(3), np.zeros(3)),
        foot_contacts=(True, True, True, True),
    )


@dataclass
class FakeScript:
    """What the fake robot will do; tests edit it.

    Attributes:
        states: queued states returned by ``read_state`` (the last one repeats).
        frames: queued camera frames (None entries mean "no fresh frame").
        walk_ticks: ``walk_status`` calls before a walk reports DONE.
        walk_fails: reason text; when set, walks end FAILED with it.
        reject_commands: reason text; when set, ``send_joint_command`` raises.
    """

    states: deque[RobotState] = field(default_factory=deque)
    frames: deque[PointCloudFrame | None] = field(default_factory=deque)
    walk_ticks: int = 3
    walk_fails: str = ""
    reject_commands: str = ""
    clamp_position: tuple[float, float] = (-2.793, 2.295)


class FakeRobot(ContextLifecycle):
    """Scripted ``Robot``: records every command, follows walks instantly, never moves otherwise."""

    def __init__(self, clock: ManualClock, script: FakeScript, watchdog_s: float = 0.25) -> None:
        self.clock, self.script, self.watchdog_s = clock, script, watchdog_s
        self.connected = False
        self.joint_control = False
        self.commands: list[JointCommand] = []
        self.events: list[str] = []
        self._state = default_state()
        self._walk: WalkGoal | None = None
        self._walk_ticks_left = 0
        self._last_cmd_s: float | None = None

    # lifecycle
    def connect(self) -> None:
        self.connected = True
        self.events.append("connect")

    def disconnect(self) -> None:
        if self.connected:
            self.events.append("disconnect")
        self.connected = False

    def _require(self) -> None:
        if not self.connected:
            raise NotConnectedError("fake robot is not connected")

    # Robot
    def read_state(self) -> RobotState:
        self._require()
        if self.script.states:
            self._state = self.script.states.popleft()
        if self.joint_control and self._last_cmd_s is not None:
            if self.clock.now_s() - self._last_cmd_s > self.watchdog_s:
                self.safe_stop()
                raise SafetyStopError("command watchdog expired", reason="watchdog")
        return self._state

    def send_joint_command(self, cmd: JointCommand) -> JointCommand:
        self._require()
        if self.script.reject_commands:
            raise CommandRejectedError("joint command rejected", self.script.reject_commands)
        if not self.joint_control:
            raise CommandRejectedError("not in joint control", "INACTIVE")
        if not cmd.is_finite():
            raise CommandRejectedError("non-finite joint command", "INVALID_REQUEST")
        lo, hi = self.script.clamp_position
        sent = JointCommand(
            np.clip(cmd.position, lo, hi), cmd.velocity, cmd.load, cmd.kp, cmd.kd, stamp_s=self.clock.now_s()
        )
        self.commands.append(sent)
        self._last_cmd_s = self.clock.now_s()
        return sent

    def enter_joint_control(self) -> None:
        self._require()
        self.joint_control = True
        self._last_cmd_s = self.clock.now_s()
        self.events.append("enter_joint_control")

    def exit_joint_control(self) -> None:
        self.joint_control = False
        self.events.append("exit_joint_control")

    def stand(self) -> None:
        self._require()
        self.events.append("stand")

    def start_walk(self, goal: WalkGoal) -> None:
        self._require()
        self._walk = goal
        self._walk_ticks_left = self.script.walk_ticks
        self.events.append(f"walk {goal.x:.2f},{goal.y:.2f},{goal.yaw:.2f}")

    def walk_status(self) -> WalkStatus:
        if self._walk is None:
            return WalkStatus(WalkState.IDLE)
        if self.script.walk_fails:
            self._walk = None
            return WalkStatus(WalkState.FAILED, self.script.walk_fails)
        if self._walk_ticks_left > 0:
            self._walk_ticks_left -= 1
            return WalkStatus(WalkState.RUNNING)
        g = self._walk
        self._state = default_state(self.clock.now_s(), (g.x, g.y, g.yaw))
        self._walk = None
        return WalkStatus(WalkState.DONE, distance_to_goal_m=0.0)

    def safe_stop(self) -> None:
        self.joint_control = False
        self._walk = None
        self.events.append("safe_stop")


class FakeCamera(ContextLifecycle):
    """Scripted ``DepthCamera`` returning queued frames (the last real frame repeats)."""

    def __init__(self, clock: ManualClock, script: FakeScript) -> None:
        self.clock, self.script = clock, script
        self.connected = False
        self._last: PointCloudFrame | None = None

    def connect(self) -> None:
        self.connected = True

    def disconnect(self) -> None:
        self.connected = False

    def read_latest(self, max_age_s: float) -> PointCloudFrame | None:
        if not self.connected:
            raise NotConnectedError("fake camera is not connected")
        if self.script.frames:
            self._last = self.script.frames.popleft()
        if self._last is None or self.clock.now_s() - self._last.stamp_s > max_age_s:
            return None
        return self._last


def open_fake_backend(
    config: Any = None, states: Iterable[RobotState] = (), frames: Iterable[PointCloudFrame | None] = ()
) -> Backend:
    """Build the fake backend (connected); ``handle`` is the FakeScript tests edit."""
    clock = ManualClock()
    script = FakeScript(states=deque(states), frames=deque(frames))
    watchdog = float(getattr(getattr(config, "robot", None), "watchdog_s", 0.25))
    robot = FakeRobot(clock, script, watchdog)
    camera = FakeCamera(clock, script)
    robot.connect()
    camera.connect()
    backend = Backend("fake", robot, camera, clock, handle=script)
    closers: list[Callable[[], None]] = [robot.disconnect, camera.disconnect]
    backend._closers.extend(closers)
    return backend
