"""Tracked objects, their movability and the method's movable motion primitives."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from pedipush.world.geometry import FloatArray, OrientedBox


class Movability(str, enum.Enum):
    POTENTIALLY_MOVABLE = "potentially_movable"
    MOVABLE = "movable"
    STATIC = "static"


class ObjectStatus(str, enum.Enum):
    VISIBLE = "visible"  # confirmed by the latest visual update
    PREDICTED = "predicted"  # pose comes from a prediction, awaiting a visual update
    LOST = "lost"  # expected visible but not re-detected
    OFF_STAIRCASE = "off_staircase"  # pushed past an open edge


class PushDirection(str, enum.Enum):
    LEFT = "left"  # toward stair +y
    RIGHT = "right"  # toward stair -y


class PrimitiveEnd(str, enum.Enum):
    """Why a primitive's path ends."""

    COLLISION = "collision"  # would hit stair structure, a wall or another object
    EDGE = "edge"  # a bottom vertex would leave the navigable surface
    MAX_LENGTH = "max_length"


@dataclass(frozen=True)
class MovablePrimitive:
    """Push the object along the step.

    ``start`` is the push contact point: the centre of the box face farthest from the motion
    direction (odom). ``path`` holds the box poses traced by small translations; ``end_box``
    is the last feasible one. ``direction_vec`` is the unit push direction in odom.
    """

    direction: PushDirection
    direction_vec: FloatArray
    start: FloatArray
    path: tuple[OrientedBox, ...]
    end_reason: PrimitiveEnd

    @property
    def end_box(self) -> OrientedBox:
        return self.path[-1]

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(self.path[-1].center - self.path[0].center))

    def box_at(self, distance_m: float) -> OrientedBox:
        """Box after pushing ``distance_m`` along the primitive (clamped to its length)."""
        d = float(np.clip(distance_m, 0.0, self.length_m))
        return self.path[0].translated(self.direction_vec * d)

    def contact_at(self, distance_m: float) -> FloatArray:
        """Contact point after ``distance_m`` of push."""
        d = float(np.clip(distance_m, 0.0, self.length_m))
        return self.start + self.direction_vec * d

    def project(self, point: FloatArray) -> float:
        """Distance along the primitive of the closest point to ``point`` (not clamped)."""
        return float(np.dot(np.asarray(point, dtype=np.float64) - self.start, self.direction_vec))


@dataclass(frozen=True)
class TrackedObject:
    """One object of the world model (immutable snapshot; only WorldModel replaces it)."""

    id: int
    box: OrientedBox
    cloud: FloatArray  # (N, 3) odom, the merged cloud
    movability: Movability = Movability.POTENTIALLY_MOVABLE
    status: ObjectStatus = ObjectStatus.VISIBLE
    primitives: tuple[MovablePrimitive, ...] = ()
    staircase_id: int | None = None
    step_index: int | None = None
    first_seen_s: float = 0.0
    last_seen_s: float = 0.0
    predicted_box: OrientedBox | None = None
    movability_reason: str = ""
    status_reason: str = ""
    extra: dict[str, float] = field(default_factory=dict)

    def primitive(self, direction: PushDirection) -> MovablePrimitive | None:
        for p in self.primitives:
            if p.direction is direction:
                return p
        return None
