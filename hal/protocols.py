"""Role protocols every backend implements: Robot, DepthCamera, Clock."""

from __future__ import annotations

from types import TracebackType
from typing import Protocol, Self, runtime_checkable

from hal.types import JointCommand, PointCloudFrame, RobotState, WalkGoal, WalkStatus


@runtime_checkable
class Lifecycle(Protocol):
    def connect(self) -> None: ...
    def disconnect(self) -> None: ...
    def __enter__(self) -> Self: ...
    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None: ...


@runtime_checkable
class Robot(Lifecycle, Protocol):
    """A legged robot with joint-level control and its own locomotion."""

    def read_state(self) -> RobotState: ...

    def send_joint_command(self, cmd: JointCommand) -> JointCommand:
        """Send one command; returns what was actually sent after clamping."""
        ...

    def enter_joint_control(self) -> None: ...
    def exit_joint_control(self) -> None: ...
    def stand(self) -> None: ...

    def start_walk(self, goal: WalkGoal) -> None:
        """Start the robot's own locomotion toward ``goal`` (non-blocking)."""
        ...

    def walk_status(self) -> WalkStatus: ...

    def safe_stop(self) -> None:
        """Bring the robot to a safe four-leg stance (or sit) and stop streaming."""
        ...


@runtime_checkable
class DepthCamera(Lifecycle, Protocol):
    def read_latest(self, max_age_s: float) -> PointCloudFrame | None:
        """Newest frame in odom, or None when none is younger than ``max_age_s``."""
        ...


@runtime_checkable
class Clock(Protocol):
    def now_s(self) -> float: ...
    def sleep_until(self, t_s: float) -> None: ...
