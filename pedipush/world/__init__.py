"""World model: staircases, tracked objects, movability, stair-aligned geometry."""

from pedipush.world.geometry import OrientedBox, box_iou
from pedipush.world.model import WorldModel
from pedipush.world.objects import (
    Movability,
    MovablePrimitive,
    ObjectStatus,
    PrimitiveEnd,
    PushDirection,
    TrackedObject,
)
from pedipush.world.staircase import Staircase, StepEstimate

__all__ = [
    "Movability",
    "MovablePrimitive",
    "ObjectStatus",
    "OrientedBox",
    "PrimitiveEnd",
    "PushDirection",
    "Staircase",
    "StepEstimate",
    "TrackedObject",
    "WorldModel",
    "box_iou",
]  # fmt: skip
