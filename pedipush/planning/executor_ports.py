"""What the Task Plan Executor talks to: control requests/feedback and the tracker, planner ports."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from hal.types import WalkGoal, WalkState, WalkStatus
from pedipush.world.geometry import SE2, FloatArray
from pedipush.world.model import WorldModel
from pedipush.world.objects import MovablePrimitive, PushDirection


class ControlMode(str, enum.Enum):
    STAND = "stand"  # four legs, a_L = a_R = 0
    TRIPOD = "tripod"  # one front leg manipulates, tracking ``foot_target``
    WALK = "walk"  # the robot's own locomotion moves to ``walk_goal`` (no joint commands)
    STOP = "stop"  # the run is aborted: the control task commands the robot's safe stop, then nothing


@dataclass(frozen=True)
class ControlRequest:
    """Executor → control task: what the policy should do now."""

    mode: ControlMode = ControlMode.STAND
    leg: str | None = None  # "fl" | "fr" in TRIPOD
    foot_target: FloatArray | None = None  # odom, in TRIPOD
    walk_goal: WalkGoal | None = None  # in WALK
    walk_id: int = 0  # increments with every new walk goal


@dataclass(frozen=True)
class ControlFeedback:
    """Control task → executor: the latest estimate (one value per control tick)."""

    stamp_s: float = 0.0
    in_contact: bool = False  # residual contact estimator on the pushing leg
    foot_position: FloatArray | None = None  # odom, the manipulating foot (or None)
    #: odom (N): the force the manipulating foot applies to what it touches (joint-torque
    #: estimate, f = −J⁻ᵀ τ_ext), while in contact
    foot_force: FloatArray | None = None
    stance_feet: FloatArray | None = None  # (3, 3) odom, the stance feet in a tripod
    com: FloatArray | None = None  # odom, the whole-body centre of mass (nominal model)
    tilt_deg: float = 0.0  # body tilt from the robot's attitude estimate
    tripod_ready: bool = False  # body shifted, foot lifted: targets are being tracked
    standing: bool = True  # four feet down and loaded
    fell: bool = False
    body_pose: SE2 | None = None  # odom, the measured body pose (planar)
    walk_id: int = 0  # the walk ``walk_status`` belongs to
    walk_status: WalkStatus = field(default_factory=lambda: WalkStatus(WalkState.IDLE))


@dataclass(frozen=True)
class FootTrajectory:
    """Time-parameterised foot positions (odom); ``times_s`` start at 0."""

    times_s: FloatArray
    points: FloatArray

    def at(self, t_s: float) -> FloatArray:
        t = float(np.clip(t_s, 0.0, self.times_s[-1]))
        return np.array([np.interp(t, self.times_s, self.points[:, k]) for k in range(3)])

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1])

    def remaining_m(self, t_s: float) -> float:
        """Path length (m) still ahead of the point at ``t_s``."""
        later = self.points[self.times_s > t_s]
        pts = np.vstack([self.at(t_s)[None], later])
        return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


@dataclass(frozen=True)
class SegmentPlan:
    """One push attempt from one stance: the leg, where to stand, and the three foot paths."""

    leg: str
    body_pose: SE2
    push_from_m: float  # distance along the primitive where this segment starts
    push_to_m: float  # and ends
    approach: FootTrajectory
    push: FootTrajectory
    retreat: FootTrajectory
    notes: tuple[str, ...] = field(default_factory=tuple)


@dataclass(frozen=True)
class Carried:
    """A neighbour pushed along in a chain push: its own primitive to the edge, and how far in
    front of the pushing foot the face that pushes it lies (the extents of the objects between
    them, gaps closed)."""

    object_id: int
    primitive: MovablePrimitive
    lead_m: float


@dataclass(frozen=True)
class ChainPush:
    """Push an object from its free face and carry the neighbours in front of it off an open side."""

    direction: PushDirection
    primitive: MovablePrimitive  # the pushed object's, past the carried neighbours
    carried: tuple[Carried, ...]

    @property
    def carried_ids(self) -> tuple[int, ...]:
        return tuple(c.object_id for c in self.carried)


class PlanningError(RuntimeError):
    """No feasible foot path or stance for a push segment (the message says why)."""


class SegmentPlanner(Protocol):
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
        """Plan the next push segment starting ``pushed_m`` along ``primitive`` toward ``target_m``;
        the ``carried`` objects move with the pushed one (a chain push): no obstacle to the foot.
        ``push_raise_m``: push this much above the configured push height, ``math.inf`` at the
        object's top edge (PlanningError when the object is too low for it to be higher at all)."""
        ...

    def chain_push(self, world: WorldModel, object_id: int) -> ChainPush | None:
        """A push of ``object_id`` that carries the neighbours pressed against it off an open side."""
        ...


class TrackerPort(Protocol):
    """The tracker's movability/prediction API (Algorithm 1: UpdateWorldModelContact)."""

    def begin_push(self, object_id: int, primitive: MovablePrimitive) -> None: ...
    def contact(self, object_id: int, foot_position: FloatArray) -> None: ...
    def end_push(self, object_id: int) -> None: ...
    def mark_static(self, object_id: int, reason: str) -> None: ...
    def visual_update_count(self, object_id: int) -> int: ...
    def reobservation_pose(self, object_id: int) -> SE2 | None: ...
